// io/output_dir.hpp: what an output directory may replace, and that a failed run leaves only
// what was there before.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <csignal>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "io/atomic_file.hpp"
#include "io/output_dir.hpp"
#include "tests/io/scratch_dir_test.hpp"

namespace fs = std::filesystem;
using casg::io::OutputDir;
using casg::io::OutputDirRule;

namespace {

const OutputDirRule kRule{"cache", "index.json", "casg-cache"};

class OutputDirTest : public casg::test::ScratchDirTest {
 protected:
  OutputDirTest() : ScratchDirTest("output_dir") {}
  fs::path p(const std::string& name) const { return dir_ / name; }
  void write(const fs::path& f, const std::string& text) const {
    fs::create_directories(f.parent_path());
    std::ofstream(f) << text;
  }
  // The entries of the test folder, so leftovers show.
  std::vector<std::string> entries() const {
    std::vector<std::string> v;
    for (const auto& e : fs::directory_iterator(dir_)) v.push_back(e.path().filename().string());
    std::sort(v.begin(), v.end());
    return v;
  }
  std::string refusal(const fs::path& target, bool overwrite,
                      const std::vector<fs::path>& inputs = {}) const {
    try {
      OutputDir o(target, kRule, overwrite, inputs);
    } catch (const casg::Error& e) {
      return e.what();
    }
    return "(accepted)";
  }
};

}  // namespace

TEST_F(OutputDirTest, NewDirectoryAppearsOnlyAtCommit) {
  {
    OutputDir o(p("cache"), kRule, false);
    write(o.temp() / "index.json", R"({"format": "casg-cache"})");
    EXPECT_FALSE(fs::exists(p("cache")));
    o.commit();
  }
  EXPECT_TRUE(casg::io::holds_marker(p("cache"), kRule));
  EXPECT_EQ(entries(), std::vector<std::string>{"cache"});
}

TEST_F(OutputDirTest, AFailedRunLeavesTheOldDirectoryAndNoTemp) {
  write(p("cache/index.json"), R"({"format": "casg-cache"})");
  write(p("cache/old"), "x");
  {
    OutputDir o(p("cache"), kRule, true);
    write(o.temp() / "half", "written");
  }  // no commit: an error went past
  EXPECT_TRUE(fs::exists(p("cache/old")));
  EXPECT_EQ(entries(), std::vector<std::string>{"cache"});
  // With commit the old one is replaced whole and nothing else is left.
  {
    OutputDir o(p("cache"), kRule, true);
    write(o.temp() / "index.json", R"({"format": "casg-cache"})");
    o.commit();
  }
  EXPECT_FALSE(fs::exists(p("cache/old")));
  EXPECT_EQ(entries(), std::vector<std::string>{"cache"});
}

TEST_F(OutputDirTest, RefusesWhatCasgDidNotWrite) {
  // A file.
  write(p("notes.txt"), "mine");
  EXPECT_NE(refusal(p("notes.txt"), true).find("notes.txt: exists and is not a directory"),
            std::string::npos);
  // A user's directory, also with --overwrite; a directory whose marker is of another kind or
  // damaged.
  write(p("home/thesis.tex"), "mine");
  EXPECT_NE(refusal(p("home"), true).find("home: exists and is not a casg cache"),
            std::string::npos);
  write(p("model/index.json"), R"({"format": "casg-model"})");
  EXPECT_NE(refusal(p("model"), true).find("is not a casg cache"), std::string::npos);
  write(p("broken/index.json"), "{not json");
  EXPECT_NE(refusal(p("broken"), true).find("is not a casg cache"), std::string::npos);
  // A symlink to a cache is not replaced through.
  write(p("real/index.json"), R"({"format": "casg-cache"})");
  fs::create_directory_symlink(p("real"), p("link"));
  EXPECT_NE(refusal(p("link"), true).find("is not a directory"), std::string::npos);
  // A cache without --overwrite.
  EXPECT_NE(refusal(p("real"), false).find("real: holds a casg cache already: pass --overwrite"),
            std::string::npos);
  EXPECT_EQ(refusal(p("real"), true), "(accepted)");
  // An input of the run, or a directory holding one (the dataset itself, its parent).
  write(p("data/a.bvh"), "HIERARCHY");
  EXPECT_NE(refusal(p("data"), true, {p("data")}).find("an input of this run"), std::string::npos);
  EXPECT_NE(refusal(dir_, true, {p("data/")}).find("an input of this run"), std::string::npos);
  EXPECT_EQ(refusal(p("data/cache"), false, {p("data")}), "(accepted)");
  // Everything is still there, and no temp directory was left.
  EXPECT_EQ(casg::io::read_file(p("notes.txt")), "mine");
  EXPECT_EQ(casg::io::read_file(p("home/thesis.tex")), "mine");
  EXPECT_TRUE(fs::exists(p("data/a.bvh")));
  EXPECT_EQ(entries(), (std::vector<std::string>{"broken", "data", "home", "link", "model",
                                                 "notes.txt", "real"}));
}

TEST_F(OutputDirTest, AnUnwritablePlaceFailsBeforeTheWork) {
  EXPECT_NE(refusal(p("missing/parent/cache"), false).find("missing/parent/cache.tmp."),
            std::string::npos);
  EXPECT_NE(refusal(p("missing/parent/cache"), false).find("cannot create the cache directory"),
            std::string::npos);
}

// A signal while the temp directory fills (data prepare, train sem) removes it with everything
// in it, subfolders included, and the process still ends by that signal; what was at the
// target stays. (Interrupted runs used to leave <target>.tmp.<pid>/.)
TEST_F(OutputDirTest, SignalRemovesTheTempDirectoryAndItsContents) {
  write(p("cache/index.json"), R"({"format": "casg-cache"})");
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      OutputDir out(p("cache"), kRule, /*overwrite=*/true);
      std::ofstream(out.temp() / "index.json") << "{}";
      fs::create_directories(out.temp() / "windows" / "deeper");
      for (int i = 0; i < 300; ++i)  // more entries than one getdents batch holds
        std::ofstream(out.temp() / "windows" / ("take_" + std::to_string(i) + ".npy")) << i;
      std::ofstream(out.temp() / "windows" / "deeper" / "x") << "x";
      ::raise(sig);
      ::_exit(0);  // not reached
    }
    int status = 0;
    ASSERT_EQ(::waitpid(child, &status, 0), child);
    ASSERT_TRUE(WIFSIGNALED(status)) << sig;
    EXPECT_EQ(WTERMSIG(status), sig);
    EXPECT_EQ(entries(), std::vector<std::string>{"cache"}) << sig;
    EXPECT_TRUE(fs::exists(p("cache/index.json")));
  }
}
