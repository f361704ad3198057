// casg generate's stdin and stdout: --stream reads any rate and format libsndfile reads from a
// pipe (resampled on the way), `--out -` writes the BVH alone to stdout, and a streamed stdout
// gets a correct frame count in each case docs/CLI.md lists.
#include <gtest/gtest.h>
#include <sndfile.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include "io/atomic_file.hpp"
#include "motion/bvh.hpp"
#include "tests/bvh_difference.hpp"
#include "tests/cli_run.hpp"
#include "tests/model/casg_helpers.hpp"

namespace fs = std::filesystem;

namespace {

using casg::test::worst_difference;

using casg::test::CliRun;

// A 16-bit mono WAV at `rate`; `unknown_size`: RIFF and data sizes 0xFFFFFFFF, as a pipe writes.
void write_wav(const std::string& path, const std::vector<float>& s, uint32_t rate,
               bool unknown_size = false) {
  std::ofstream f(path, std::ios::binary);
  auto u32 = [&](uint32_t v) { f.write(reinterpret_cast<const char*>(&v), 4); };
  auto u16 = [&](uint16_t v) { f.write(reinterpret_cast<const char*>(&v), 2); };
  f.write("RIFF", 4);
  u32(unknown_size ? 0xFFFFFFFFu : uint32_t(36 + 2 * s.size()));
  f.write("WAVEfmt ", 8);
  u32(16);
  u16(1);
  u16(1);
  u32(rate);
  u32(rate * 2);
  u16(2);
  u16(16);
  f.write("data", 4);
  u32(unknown_size ? 0xFFFFFFFFu : uint32_t(2 * s.size()));
  for (float v : s) u16(uint16_t(int16_t(std::lround(std::clamp(v, -1.0f, 1.0f) * 32767))));
}

// `channels` copies of the samples (the second at half level) through libsndfile, as `format`.
void write_with_libsndfile(const std::string& path, const std::vector<float>& s, int rate,
                           int channels, int format) {
  SF_INFO info{};
  info.samplerate = rate;
  info.channels = channels;
  info.format = format;
  SNDFILE* f = sf_open(path.c_str(), SFM_WRITE, &info);
  ASSERT_NE(f, nullptr) << path << ": " << sf_strerror(nullptr);
  std::vector<float> frames;
  for (float v : s)
    for (int c = 0; c < channels; ++c) frames.push_back(c == 0 ? v : 0.5f * v);
  EXPECT_EQ(sf_writef_float(f, frames.data(), sf_count_t(s.size())), sf_count_t(s.size()));
  sf_close(f);
}

const std::string kZeggs = std::string(CASG_SOURCE_DIR) + "/data/zeggs/067_Speech_2_x_1_0";

class StreamCli : public ::testing::Test {
 protected:
  static fs::path dir_;
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("casg_stream_cli_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    const CliRun r = casg::test::run_casg("init --preset casg-small --skeleton " + kZeggs +
                                          ".bvh --seed 3 -o " + d("m"));
    ASSERT_EQ(r.status, 0) << r.output;
    for (uint32_t rate : {16000u, 44100u})
      write_wav(d(std::to_string(rate) + ".wav"), casg::test::sine_audio(3.0, int(rate), 1), rate);
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static std::string d(const std::string& name) { return (dir_ / name).string(); }
  // A shell line with the binary; stdout and stderr as the line redirects them. Returns the exit
  // status.
  static int sh(const std::string& line) {
    const std::string script = "set -o pipefail; " + line;
    std::ofstream(d("cmd.sh")) << script;
    return WEXITSTATUS(std::system(("bash " + d("cmd.sh")).c_str()));
  }
  static std::string casg(const std::string& args) {
    return std::string(CASG_BINARY) + " generate -m " + d("m") + " " + args;
  }
  // The last line run wrote `text` to err.txt.
  static void expect_stderr_has(const std::string& text) {
    const std::string err = casg::io::read_file(d("err.txt"));
    EXPECT_NE(err.find(text), std::string::npos) << err;
  }
};
fs::path StreamCli::dir_;

// stdin at the model's rate and at 44.1 kHz (resampled chunk by chunk): the frames of the file
// path, which decodes and resamples the whole file at once.
TEST_F(StreamCli, StdinAtAnyRateGivesTheFilePathsFrames) {
  for (const std::string rate : {"16000", "44100"}) {
    const std::string wav = d(rate + ".wav");
    ASSERT_EQ(sh(casg("-f " + wav + " -o " + d("file" + rate + ".bvh") + " 2>" + d("err.txt"))), 0)
        << casg::io::read_file(d("err.txt"));
    ASSERT_EQ(sh("cat " + wav + " | " +
                 casg("-f - -o " + d("pipe" + rate + ".bvh") + " --stream --chunk-ms 250 2>" +
                      d("err.txt"))),
              0)
        << casg::io::read_file(d("err.txt"));
    const auto file = casg::motion::read_bvh(d("file" + rate + ".bvh"));
    EXPECT_EQ(file.frames, 90) << rate;
    EXPECT_LT(worst_difference(casg::motion::read_bvh(d("pipe" + rate + ".bvh")), file), 1e-3)
        << rate;
    // The reporter's figures (not a TTY here: plain lines), on stderr.
    for (const char* figure : {"stream 90/90 frames", "RTF", "latency mean"})
      expect_stderr_has(figure);
  }
}

// Other formats: a stereo 44.1 kHz FLAC file streamed, a 22.05 kHz OGG/Vorbis from a pipe; FLAC
// cannot come through a pipe (libsndfile seeks to open it), and the error says so.
TEST_F(StreamCli, FlacFilesAndOggPipesStream) {
  const auto a = casg::test::sine_audio(3.0, 44100, 2);
  write_with_libsndfile(d("a.flac"), a, 44100, 2, SF_FORMAT_FLAC | SF_FORMAT_PCM_16);
  const auto o = casg::test::sine_audio(3.0, 22050, 3);
  write_with_libsndfile(d("a.ogg"), o, 22050, 1, SF_FORMAT_OGG | SF_FORMAT_VORBIS);
  for (const std::string& name : {"a.flac", "a.ogg"}) {
    ASSERT_EQ(sh(casg("-f " + d(name) + " -o " + d(name + ".file.bvh") + " 2>/dev/null")), 0)
        << name;
    const std::string source = name == "a.flac" ? "-f " + d(name) : "-f -";
    const std::string feed = name == "a.flac" ? "" : "cat " + d(name) + " | ";
    ASSERT_EQ(sh(feed + casg(source + " -o " + d(name + ".stream.bvh") +
                             " --stream --chunk-ms 300 2>" + d("err.txt"))),
              0)
        << name << ": " << casg::io::read_file(d("err.txt"));
    const auto file = casg::motion::read_bvh(d(name + ".file.bvh"));
    EXPECT_EQ(file.frames, 90) << name;
    EXPECT_LT(worst_difference(casg::motion::read_bvh(d(name + ".stream.bvh")), file), 1e-3)
        << name;
  }
  EXPECT_NE(sh("cat " + d("a.flac") + " | " +
               casg("-f - -o " + d("x.bvh") + " --stream 2>" + d("err.txt"))),
            0);
  expect_stderr_has("libsndfile cannot read FLAC from a pipe: give the file's path");
  EXPECT_FALSE(fs::exists(d("x.bvh")));
}

// --out -: the BVH alone on stdout (every message on stderr), the same bytes as a file.
TEST_F(StreamCli, OutDashWritesOnlyTheBvhToStdout) {
  const std::string wav = d("16000.wav");
  ASSERT_EQ(sh(casg("-f " + wav + " -o " + d("f.bvh") + " 2>/dev/null")), 0);
  ASSERT_EQ(sh(casg("-f " + wav + " -o - >" + d("o.bvh") + " 2>" + d("err.txt"))), 0)
      << casg::io::read_file(d("err.txt"));
  EXPECT_EQ(casg::io::read_file(d("o.bvh")), casg::io::read_file(d("f.bvh")));
  expect_stderr_has("untrained");  // the warning went to stderr
  // Streamed into a pipe: the count comes from the file's declared length.
  ASSERT_EQ(sh(casg("-f " + wav + " -o - --stream | cat >" + d("p.bvh") + " 2>/dev/null")), 0);
  EXPECT_LT(
      worst_difference(casg::motion::read_bvh(d("p.bvh")), casg::motion::read_bvh(d("f.bvh"))),
      1e-3);
  // Streamed into a file (`> x.bvh`): the count is patched in at the end, as for --out x.bvh.
  write_wav(d("unknown.wav"), casg::test::sine_audio(3.0, 16000, 1), 16000, true);
  ASSERT_EQ(sh("cat " + d("unknown.wav") + " | " +
               casg("-f - -o - --stream >" + d("r.bvh") + " 2>/dev/null")),
            0);
  EXPECT_LT(
      worst_difference(casg::motion::read_bvh(d("r.bvh")), casg::motion::read_bvh(d("f.bvh"))),
      1e-3);
  // Unknown length into a pipe: no correct count can come first, so nothing is generated.
  EXPECT_NE(sh("cat " + d("unknown.wav") + " | " +
               casg("-f - -o - --stream 2>" + d("err.txt") + " | cat >" + d("q.bvh"))),
            0);
  expect_stderr_has("casg: error: --out -: stdout is a pipe and the audio's length is unknown");
  EXPECT_EQ(casg::io::read_file(d("q.bvh")), "");
  // One BVH fits on stdout.
  EXPECT_NE(sh(casg("-f " + wav + " -o - -f " + wav + " -o - 2>" + d("err.txt") + " >/dev/null")),
            0);
  expect_stderr_has("given twice (stdout holds one BVH)");
}

// The stream reader's errors: not audio, cut short, not finite, a rate outside speech rates.
TEST_F(StreamCli, BadStreamsFailNamingTheInput) {
  auto fails_with = [&](const std::string& input, const std::string& needle) {
    const int rc =
        sh("cat " + input + " | " + casg("-f - -o " + d("x.bvh") + " --stream 2>" + d("err.txt")));
    const std::string err = casg::io::read_file(d("err.txt"));
    EXPECT_NE(rc, 0) << input;
    EXPECT_NE(err.find(needle), std::string::npos) << input << ": " << err;
    // One error line, the last.
    const size_t at = err.find("casg: error: ");
    EXPECT_NE(at, std::string::npos) << err;
    EXPECT_EQ(err.find('\n', at), err.size() - 1) << err;
    EXPECT_EQ(err.find("casg: error: ", at + 1), std::string::npos) << err;
    EXPECT_FALSE(fs::exists(d("x.bvh")));
  };
  std::ofstream(d("text.wav")) << "this is not audio at all, just some text in a file";
  fails_with(d("text.wav"), "casg: error: stdin: cannot decode audio");
  std::string wav = casg::io::read_file(d("16000.wav"));
  casg::io::write_file_atomic(d("cut.wav"), wav.substr(0, wav.size() / 2));
  fails_with(d("cut.wav"), "casg: error: stdin: truncated: ");
  expect_stderr_has("samples but its header declares 48000");
  write_wav(d("slow.wav"), std::vector<float>(4000, 0.1f), 1000);
  fails_with(d("slow.wav"), "stdin: sample rate 1000 Hz is outside 4000-768000 Hz");
  // float32 with a NaN at sample 1234.
  std::string f32 = std::string(
                        "RIFF\xff\xff\xff\xffWAVEfmt "
                        "\x10\0\0\0\x03\0\x01\0\x80\x3e\0\0\0\xfa\0\0\x04\0\x20\0data",
                        40) +
                    std::string("\xff\xff\xff\xff", 4) + std::string(16000 * 4, '\0');
  const float nan = std::nanf("");
  std::memcpy(f32.data() + 44 + 4 * 1234, &nan, 4);
  casg::io::write_file_atomic(d("nan.wav"), f32);
  fails_with(d("nan.wav"), "stdin: sample 1234 is not finite");
}

}  // namespace
