#pragma once
// The record of a `data prepare` in progress, <cache>.partial/journal.jsonl, so that an
// interrupted one continues where it stopped (`--resume`): a header saying what is being
// prepared (options and takes), then one line for each take as it enters the cache (its clips'
// index entries, or why it was skipped), appended and synced after that take's files are. A
// torn last line (a kill during its write) is a take not finished: it is done again.
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace casg::train {

class PrepareJournal {
 public:
  struct Entry {
    size_t take = 0;       // position in the sorted take list
    std::string motion;    // its motion file, to check the list is the same
    nlohmann::json clips;  // the index entries of its clips (an array), or null when skipped
    std::string error;     // why it was skipped
    int64_t frames = 0;
    int64_t words = 0;
  };

  // A new journal in `dir` holding `header`, or (`resumed`) the one there, which must have been
  // started with the same header: else an error naming it, as for a missing or damaged one.
  PrepareJournal(const std::filesystem::path& dir, const nlohmann::json& header, bool resumed);
  const std::vector<Entry>& entries() const { return entries_; }
  void append(const Entry& e);
  void remove();  // once the cache is whole: it is not part of it

 private:
  std::filesystem::path path_;
  std::vector<Entry> entries_;
  std::ofstream out_;
};

}  // namespace casg::train
