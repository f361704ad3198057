// Hostile input, round two: the dataset walk (data prepare), training logs (plot), transcripts
// and audio headers. Each case is one from the second hostile corpus (docs/RELIABILITY.md).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "io/atomic_file.hpp"
#include "tests/cli/hostile.hpp"

namespace fs = std::filesystem;

namespace {

using casg::test::CliRun;
using casg::test::refused;
using casg::test::run_casg;

// A 16-bit mono WAV of `seconds` of a 220 Hz tone at `rate` Hz, the header declaring `rate`.
void write_wav(const fs::path& path, double seconds, uint32_t rate, uint32_t declared_rate) {
  const size_t n = size_t(seconds * rate);
  std::ofstream f(path, std::ios::binary);
  const auto u32 = [&](uint32_t v) { f.write(reinterpret_cast<const char*>(&v), 4); };
  const auto u16 = [&](uint16_t v) { f.write(reinterpret_cast<const char*>(&v), 2); };
  f.write("RIFF", 4);
  u32(uint32_t(36 + 2 * n));
  f.write("WAVEfmt ", 8);
  u32(16);
  u16(1);
  u16(1);
  u32(declared_rate);
  u32(declared_rate * 2);
  u16(2);
  u16(16);
  f.write("data", 4);
  u32(uint32_t(2 * n));
  for (size_t i = 0; i < n; ++i)
    u16(uint16_t(int16_t(8000 * std::sin(2 * M_PI * 220 * double(i) / rate))));
}

// The first `seconds` of the bundled ZEGGS take's BVH (30 fps).
void write_bvh(const fs::path& path, double seconds) {
  std::istringstream in(casg::io::read_file(casg::test::kZeggsTake + ".bvh"));
  std::ofstream out(path);
  std::string line;
  while (std::getline(in, line) && line != "MOTION") out << line << "\n";
  std::getline(in, line);  // Frames: N
  const int frames = int(seconds * 30);
  out << "MOTION\nFrames: " << frames << "\n";
  std::getline(in, line);  // Frame Time
  out << line << "\n";
  for (int i = 0; i < frames && std::getline(in, line); ++i) out << line << "\n";
}

class HostileData : public casg::test::HostileCli {
 protected:
  // A dataset folder with one good 3 s take, for cases to add a bad one to.
  static fs::path dataset(const std::string& name) {
    const fs::path d = dir() / name;
    fs::remove_all(d);
    fs::create_directories(d);
    write_wav(d / "good.wav", 3, 16000, 16000);
    write_bvh(d / "good.bvh", 3);
    return d;
  }
  static CliRun prepare(const fs::path& data, const std::string& out) {
    return run_casg("data prepare --device cpu --no-mirror --data " + data.string() + " -o " +
                    path(out));
  }
};

// A 60 s WAV beside a 3 s BVH, and the reverse, are not one recording: skipped and listed.
TEST_F(HostileData, TakesWhoseLengthsDisagreeAreSkipped) {
  const fs::path d = dataset("lengths");
  write_wav(d / "long_audio.wav", 60, 16000, 16000);
  write_bvh(d / "long_audio.bvh", 3);
  write_wav(d / "short_audio.wav", 1, 16000, 16000);
  write_bvh(d / "short_audio.bvh", 10);
  const CliRun r = prepare(d, "lengths_cache");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("long_audio.wav: 60.0 s of audio for 3.0 s of motion"), std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("short_audio.wav: 1.0 s of audio for 10.0 s of motion"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("1 take(s)"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("2 file(s) skipped"), std::string::npos) << r.output;
}

// A symlink loop is one bad take, not the end of the walk.
TEST_F(HostileData, ASymlinkLoopIsSkipped) {
  const fs::path d = dataset("loop");
  fs::create_symlink("loop.bvh", d / "loop.bvh");
  fs::create_symlink("wav_loop.wav", d / "wav_loop.wav");
  write_bvh(d / "wav_loop.bvh", 3);
  const CliRun r = prepare(d, "loop_cache");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("loop.bvh: Too many levels of symbolic links (skipped)"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("wav_loop.bvh: no matching .wav (skipped)"), std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("1 take(s)"), std::string::npos) << r.output;
}

// A take whose file name is not UTF-8 cannot go into the cache's JSON index: skipped, and the
// index (which lists the skipped files) is still written.
TEST_F(HostileData, AFileNameThatIsNotUtf8IsSkipped) {
  const fs::path d = dataset("names");
  write_wav(d / "bad\xff.wav", 3, 16000, 16000);
  write_bvh(d / "bad\xff.bvh", 3);
  const CliRun r = prepare(d, "names_cache");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find(": the file name is not UTF-8 (skipped)"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(path("names_cache") + "/index.json"));
}

// A transcript with a byte that is not UTF-8: the take is skipped naming the file, line and
// byte, for each transcript type (the JSON parser alone gave a bare type_error.316).
TEST_F(HostileData, ATranscriptThatIsNotUtf8IsNamed) {
  for (const char* ext : {"json", "txt", "TextGrid"}) {
    const fs::path d = dataset(std::string("utf8_") + ext);
    write_wav(d / "words.wav", 3, 16000, 16000);
    write_bvh(d / "words.bvh", 3);
    const std::string text = std::string(ext) == "json"
                                 ? "[{\"word\": \"he\xffllo\", \"start\": 0.1, \"end\": 0.5}]"
                             : std::string(ext) == "txt"
                                 ? "hello\nw\xfforld\n"
                                 : "File type = \"ooTextFile\"\nObject class = \"Te\xffxtGrid\"\n";
    std::ofstream(d / (std::string("words.") + ext)) << text;
    const CliRun r = prepare(d, std::string("utf8_cache_") + ext);
    ASSERT_EQ(r.status, 0) << r.output;
    const std::string line = std::string(ext) == "json" ? ":1:" : ":2:";
    EXPECT_NE(r.output.find("words." + std::string(ext) + line + " not UTF-8 text (byte 0xFF"),
              std::string::npos)
        << r.output;
  }
}

// A training log whose loss is a string names the file and line.
TEST_F(HostileData, ALogWithAStringLossNamesItsLine) {
  const fs::path log = dir() / "string_loss.jsonl";
  std::ofstream(log) << "{\"iter\": 0, \"loss\": 1.5, \"split\": \"train\"}\n"
                     << "{\"iter\": 1, \"loss\": \"x\", \"split\": \"train\"}\n";
  EXPECT_TRUE(refused(run_casg("plot --log " + log.string() + " -o " + path("p.png")),
                      "string_loss.jsonl:2: \"loss\" is string, expected a number"));
  EXPECT_FALSE(fs::exists(path("p.png")));
  // A damaged line before the last is refused too; only a torn last line is skipped.
  std::ofstream(log) << "{\"iter\": 0, \"lo\n{\"iter\": 1, \"loss\": 1.5}\n";
  EXPECT_TRUE(refused(run_casg("plot --log " + log.string() + " -o " + path("p.png")),
                      "string_loss.jsonl:1: not a JSON line"));
  std::ofstream(log) << "{\"iter\": 0, \"loss\": 1.5}\n{\"iter\": 1, \"lo";
  const CliRun torn = run_casg("plot --log " + log.string() + " -o " + path("p.png"));
  EXPECT_EQ(torn.status, 0) << torn.output;
}

// A WAV header declaring 4,000,000,000 Hz (or 0 Hz), which libsndfile refuses with only "SF_INFO
// struct incomplete": the rate is named, for a file and for the stream.
TEST_F(HostileData, AWavDeclaringAnAbsurdRateNamesIt) {
  for (uint32_t rate : {4000000000u, 0u}) {
    const fs::path wav = dir() / "rate.wav";
    write_wav(wav, 1, 16000, rate);
    const std::string declared = "declares " + std::to_string(rate) + " Hz";
    EXPECT_TRUE(
        refused(run_casg("features mel --device cpu -f " + wav.string() + " -o " + path("mel.npy")),
                declared));
    EXPECT_TRUE(refused(run_casg("generate --device cpu --stream -m " + model() + " -f " +
                                 wav.string() + " -o " + path("g.bvh")),
                        declared));
    // From a pipe the header cannot be read twice: libsndfile's reason, explained.
    EXPECT_TRUE(refused(run_casg("generate --device cpu --stream -m " + model() + " -f - -o " +
                                 path("g.bvh") + " < " + wav.string()),
                        "sample rate or channel count is out of range"));
  }
}

}  // namespace
