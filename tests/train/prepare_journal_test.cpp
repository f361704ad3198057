// train/prepare_journal: entries come back in order, a torn last line is dropped (and
// overwritten by the next entry), another header or a missing journal is refused.
#include "train/prepare_journal.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>

#include "core/error.hpp"
#include "io/atomic_file.hpp"

namespace casg::train {
namespace {

namespace fs = std::filesystem;

TEST(PrepareJournal, ResumesUpToATornLine) {
  const fs::path d = fs::temp_directory_path() / ("casg_journal_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  const nlohmann::json header = {{"casg_prepare_journal", 1},
                                 {"takes", {"a.bvh", "b.bvh", "c.bvh"}}};
  {
    PrepareJournal j(d, header, false);
    j.append({0, "a.bvh", nlohmann::json::array({{{"name", "0"}, {"frames", 10}}}), "", 10, 2});
    j.append({1, "b.bvh", nullptr, "b.bvh: broken", 0, 0});
  }
  std::ofstream(d / "journal.jsonl", std::ios::app) << "{\"take\": 2, \"moti";  // killed mid-write
  {
    PrepareJournal j(d, header, true);
    ASSERT_EQ(j.entries().size(), 2u);
    EXPECT_EQ(j.entries()[0].clips[0]["name"], "0");
    EXPECT_EQ(j.entries()[0].words, 2);
    EXPECT_EQ(j.entries()[1].error, "b.bvh: broken");
    j.append({2, "c.bvh", nlohmann::json::array(), "", 5, 0});
  }
  PrepareJournal again(d, header, true);
  ASSERT_EQ(again.entries().size(), 3u);
  EXPECT_EQ(again.entries()[2].motion, "c.bvh");

  nlohmann::json other = header;
  other["takes"].push_back("d.bvh");
  try {
    PrepareJournal j(d, other, true);
    ADD_FAILURE() << "another header accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("started with other options or takes"), std::string::npos)
        << e.what();
  }
  again.remove();
  EXPECT_THROW(PrepareJournal(d, header, true), Error);  // nothing to resume
  fs::remove_all(d);
}

}  // namespace
}  // namespace casg::train
