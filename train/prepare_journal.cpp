#include "train/prepare_journal.hpp"

#include <sstream>

#include "core/error.hpp"
#include "io/atomic_file.hpp"

namespace casg::train {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

json to_json(const PrepareJournal::Entry& e) {
  json j = {{"take", e.take}, {"motion", e.motion}};
  if (e.error.empty())
    j.update({{"clips", e.clips}, {"frames", e.frames}, {"words", e.words}});
  else
    j["error"] = e.error;
  return j;
}

}  // namespace

PrepareJournal::PrepareJournal(const fs::path& dir, const json& header, bool resumed)
    : path_(dir / "journal.jsonl") {
  if (resumed) {
    const std::string name = path_.string();
    check(fs::exists(path_),
          name + ": missing, so the run cannot be resumed: remove " + dir.string());
    std::istringstream in(io::read_file(path_));
    std::string line;
    json first;
    try {
      std::getline(in, line);
      first = json::parse(line);
    } catch (const json::exception&) {
      fail(name + ": no header, so the run cannot be resumed: remove " + dir.string());
    }
    check(
        first == header,
        name +
            ": started with other options or takes: rerun that command with --resume, or remove " +
            dir.string());
    // Whole lines; the first that is not (a torn write) and everything after it is redone.
    size_t kept = line.size() + 1;
    while (std::getline(in, line) && !in.eof()) {
      try {
        const json j = json::parse(line);
        Entry e;
        e.take = j.at("take").get<size_t>();
        e.motion = j.at("motion").get<std::string>();
        if (j.contains("error")) {
          e.error = j.at("error").get<std::string>();
        } else {
          e.clips = j.at("clips");
          e.frames = j.at("frames").get<int64_t>();
          e.words = j.at("words").get<int64_t>();
        }
        entries_.push_back(std::move(e));
        kept += line.size() + 1;
      } catch (const json::exception&) {
        break;
      }
    }
    fs::resize_file(path_, kept);  // drop a torn tail before appending after it
    out_.open(path_, std::ios::app);
  } else {
    out_.open(path_, std::ios::trunc);
    out_ << header.dump() << '\n';
  }
  out_.flush();
  check(bool(out_), path_.string() + ": cannot write");
  io::sync_file(path_);
}

void PrepareJournal::append(const Entry& e) {
  // A take's error may quote the bytes of a damaged file: replaced, since JSON holds UTF-8 only.
  out_ << to_json(e).dump(-1, ' ', false, json::error_handler_t::replace) << '\n';
  out_.flush();
  check(bool(out_), path_.string() + ": cannot write (disk full?)");
  io::sync_file(path_);
  entries_.push_back(e);
}

void PrepareJournal::remove() {
  out_.close();
  std::error_code ec;
  fs::remove(path_, ec);
}

}  // namespace casg::train
