// io/run_files.hpp: no output replaces a directory, a device or an input of the run, and a bad
// --out fails before the work, through the library and through the binary.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "core/error.hpp"
#include "io/atomic_file.hpp"
#include "io/run_files.hpp"
#include "tests/cli_run.hpp"
#include "tests/io/scratch_dir_test.hpp"
#include "tests/leftovers.hpp"

namespace fs = std::filesystem;

namespace {

class RunFilesTest : public casg::test::ScratchDirTest {
 protected:
  RunFilesTest() : ScratchDirTest("run_files") { casg::io::open_run(); }
  std::string p(const std::string& name) const { return (dir_ / name).string(); }
  static std::string refusal(const fs::path& out) {
    try {
      casg::io::check_output_file(out);
    } catch (const casg::Error& e) {
      return e.what();
    }
    return "(accepted)";
  }
};

const std::string kBvh = std::string(CASG_TEST_DATA) + "/../../data/zeggs/067_Speech_2_x_1_0.bvh";

}  // namespace

TEST_F(RunFilesTest, OutputsAreNewPathsOrRegularFiles) {
  EXPECT_EQ(refusal(p("new.bvh")), "(accepted)");
  std::ofstream(p("old.bvh")) << "x";
  EXPECT_EQ(refusal(p("old.bvh")), "(accepted)");
  fs::create_symlink(p("old.bvh"), p("link.bvh"));
  EXPECT_EQ(refusal(p("link.bvh")), "(accepted)");
  fs::create_directory(p("folder.bvh"));
  EXPECT_NE(refusal(p("folder.bvh")).find("folder.bvh: exists and is not a regular file"),
            std::string::npos);
  EXPECT_NE(refusal("/dev/null").find("/dev/null: exists and is not a regular file"),
            std::string::npos);
  EXPECT_NE(refusal(p("missing/out.bvh")).find("missing does not exist"), std::string::npos);
  // AtomicFile applies the same policy, and leaves the directory as it was.
  EXPECT_THROW(casg::io::write_file_atomic(p("folder.bvh"), "data"), casg::Error);
  EXPECT_TRUE(fs::is_directory(p("folder.bvh")));
  EXPECT_FALSE(casg::test::has_leftovers(p("folder.bvh")));
}

TEST_F(RunFilesTest, AnInputOfTheRunIsNeverAnOutput) {
  std::ofstream(p("in.txt")) << "precious";
  casg::io::check_run_files({p("in.txt")}, {p("out.txt")});
  fs::create_symlink(p("in.txt"), p("alias.txt"));
  for (const std::string& out : {p("in.txt"), p("alias.txt"), (dir_ / "." / "in.txt").string()}) {
    EXPECT_NE(refusal(out).find(": is an input of this run"), std::string::npos) << out;
    EXPECT_THROW(casg::io::write_file_atomic(out, "overwritten"), casg::Error) << out;
  }
  EXPECT_EQ(casg::io::read_file(p("in.txt")), "precious");
}

TEST_F(RunFilesTest, AFolderTheRunReadsKeepsItsFiles) {
  fs::create_directories(p("wavlm/sub"));
  std::ofstream(p("wavlm/config.json")) << "{}";
  std::ofstream(p("wavlm/sub/weights.bin")) << "w";
  casg::io::check_run_files({p("wavlm")}, {p("out.npy")});
  for (const std::string& f : {p("wavlm/config.json"), p("wavlm/sub/weights.bin")})
    EXPECT_NE(refusal(f).find(": is a file of " + fs::absolute(p("wavlm")).string() +
                              ", a folder this run reads"),
              std::string::npos)
        << f << ": " << refusal(f);
  EXPECT_EQ(refusal(p("wavlm/new.npy")), "(accepted)");  // nothing reads a file that is not there
}

TEST_F(RunFilesTest, ACasgFolderIsReplacedOnlyByTheRunThatUpdatesIt) {
  fs::create_directories(p("model"));
  std::ofstream(p("model/config.json")) << R"({"format": "casg-model"})";
  std::ofstream(p("model/skeleton.bvh")) << "HIERARCHY";
  for (const char* f : {"model/config.json", "model/skeleton.bvh"})
    EXPECT_NE(refusal(p(f)).find("is a file of the casg folder"), std::string::npos) << f;
  EXPECT_EQ(refusal(p("model/new.bvh")), "(accepted)");
  // The run that updates the folder (train, init --overwrite) replaces its files, and may
  // create the folder it names.
  casg::io::declare_input(p("model"));
  casg::io::declare_output_folder(p("model"));
  casg::io::declare_output_folder(p("new_model"));
  EXPECT_EQ(refusal(p("model/config.json")), "(accepted)");
  EXPECT_EQ(refusal(p("new_model/config.json")), "(accepted)");
  EXPECT_NE(refusal(p("elsewhere/config.json")).find("does not exist"), std::string::npos);
}

TEST_F(RunFilesTest, ARunStartsWithNothingDeclared) {
  std::ofstream(p("in.txt")) << "x";
  casg::io::declare_input(p("in.txt"));
  EXPECT_NE(refusal(p("in.txt")).find("is an input of this run"), std::string::npos);
  casg::io::open_run();  // the next case's run: the last one's inputs are not its own
  EXPECT_EQ(refusal(p("in.txt")), "(accepted)");
}

TEST_F(RunFilesTest, NoTwoOutputsAreTheSameFile) {
  std::ofstream(p("log.jsonl")) << "";
  fs::create_symlink(p("log.jsonl"), p("alias.jsonl"));
  for (const std::string& second : {p("log.jsonl"), p("alias.jsonl"), p("new.jsonl")}) {
    std::string error = "(accepted)";
    try {
      casg::io::check_run_files({}, {p("log.jsonl"), second});
    } catch (const casg::Error& e) {
      error = e.what();
    }
    if (second == p("new.jsonl"))
      EXPECT_EQ(error, "(accepted)");
    else
      EXPECT_NE(error.find(second + ": this run writes it twice"), std::string::npos) << error;
  }
  EXPECT_THROW(casg::io::check_output_file(""), casg::Error);
}

TEST_F(RunFilesTest, AnOutputIsInAFormatItsCommandWrites) {
  EXPECT_NO_THROW(casg::io::check_output_extension("a.BVH", {".bvh", ".npz"}, "generate"));
  EXPECT_NO_THROW(casg::io::check_output_extension("-", {".bvh"}, "generate"));
  try {
    casg::io::check_output_extension("dir/g.glb", {".bvh", ".npz"}, "generate");
    ADD_FAILURE() << "g.glb accepted";
  } catch (const casg::Error& e) {
    EXPECT_STREQ(e.what(),
                 "dir/g.glb: generate writes .bvh, .npz, not '.glb': choose an output name with "
                 "one of those extensions");
  }
}

// Each writer through the binary: the input given as the output is refused in one line, before
// the work, and left as it was.
TEST_F(RunFilesTest, CommandsRefuseTheirInputAsOutput) {
  fs::copy_file(kBvh, p("take.bvh"));
  const std::string before = casg::io::read_file(p("take.bvh"));
  const std::string wav = std::string(CASG_TEST_DATA) + "/audio/speech_16k.wav";
  fs::copy_file(wav, p("speech.wav"));
  std::ofstream(p("clips.txt")) << std::string(CASG_TEST_DATA) +
                                       "/../../data/zeggs/067_Speech_2_x_1_0.wav "
                                << p("take.bvh") << "\n";
  for (const std::string& args :
       {"render --bvh " + p("take.bvh") + " --out " + p("take.bvh"),
        "motion decode --features " + p("take.bvh") + " --skeleton " + p("take.bvh") + " --out " +
            p("take.bvh"),
        "motion encode --bvh " + p("take.bvh") + " --out " + p("take.bvh"),
        "features mel --audio " + p("speech.wav") + " --out " + p("speech.wav"),
        "generate --model " + p("nowhere") + " --audio " + p("speech.wav") + " --out " +
            p("speech.wav"),
        "eval --audio " + p("speech.wav") + " --motion " + p("take.bvh") + " --json " +
            p("take.bvh"),
        "eval --list " + p("clips.txt") + " --json " + p("take.bvh")}) {  // a motion the list names
    const casg::test::CliRun r = casg::test::run_casg(args);
    EXPECT_EQ(r.status, 1) << args << "\n" << r.output;
    EXPECT_NE(r.output.find("is an input of this run"), std::string::npos) << args << "\n"
                                                                           << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  }
  EXPECT_EQ(casg::io::read_file(p("take.bvh")), before);
  EXPECT_EQ(casg::io::read_file(p("speech.wav")), casg::io::read_file(wav));
  // An output in a folder that does not exist fails before the work.
  const casg::test::CliRun r = casg::test::run_casg("motion encode --bvh " + p("take.bvh") +
                                                    " --out " + p("missing/take.npy"));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.output.find("missing does not exist"), std::string::npos) << r.output;
}
