#pragma once
// Shared by the hostile-input regression tests (tests/cli/hostile_*_test.cpp): each case is a
// command line a careless or hostile user might type, run through the built binary, and what
// casg must answer: a one-line error naming the file or option, a non-zero exit, and no output
// left behind; or success with only finite values written.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "tests/cli_run.hpp"

namespace casg::test {

// The bundled ZEGGS take (BVH + WAV), for cases that need a real skeleton or real speech.
inline const std::string kZeggsTake =
    std::string(CASG_SOURCE_DIR) + "/data/zeggs/067_Speech_2_x_1_0";
// A 16 kHz mono speech WAV of a few seconds.
inline const std::string kSpeechWav = std::string(CASG_TEST_DATA) + "/audio/speech_16k.wav";

// What a refusal must look like: a non-zero exit that is not a signal (the shell reports a
// killed child as 128 + signal), and a last line "casg: error: ..." that mentions `needle`
// (the option or file at fault); a command line CLI11 refuses ends the same way.
inline ::testing::AssertionResult refused(const CliRun& r, const std::string& needle) {
  if (r.status == 0) return ::testing::AssertionFailure() << "exit 0:\n" << r.output;
  if (r.status >= 128)
    return ::testing::AssertionFailure() << "killed (" << r.status << "):\n" << r.output;
  std::string out = r.output;
  while (!out.empty() && out.back() == '\n') out.pop_back();
  const std::string last =
      out.substr(out.rfind('\n') == std::string::npos ? 0 : out.rfind('\n') + 1);
  if (last.rfind("casg: error: ", 0) != 0)
    return ::testing::AssertionFailure() << "no one-line error:\n" << r.output;
  if (out.find(needle) == std::string::npos)
    return ::testing::AssertionFailure() << "the error does not mention \"" << needle << "\":\n"
                                         << r.output;
  return ::testing::AssertionSuccess();
}

// A suite with one scratch folder and, made once, a seeded casg-small model on the ZEGGS
// skeleton (`model()`), which cases copy before they try to damage it.
class HostileCli : public ::testing::Test {
 protected:
  static std::filesystem::path& dir() {
    static std::filesystem::path d;
    return d;
  }
  static void SetUpTestSuite() {
    dir() = std::filesystem::temp_directory_path() / ("casg_hostile_" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir());
    std::filesystem::create_directories(dir());
    const CliRun r = run_casg("init --preset casg-small --skeleton " + kZeggsTake +
                              ".bvh --seed 3 --out " + path("m"));
    ASSERT_EQ(r.status, 0) << r.output;
  }
  static void TearDownTestSuite() { std::filesystem::remove_all(dir()); }
  static std::string path(const std::string& name) { return (dir() / name).string(); }
  static std::string model() { return path("m"); }
  // A fresh copy of the model under `name`, to damage.
  static std::string model_copy(const std::string& name) {
    std::filesystem::remove_all(dir() / name);
    std::filesystem::copy(dir() / "m", dir() / name, std::filesystem::copy_options::recursive);
    return path(name);
  }
};

}  // namespace casg::test
