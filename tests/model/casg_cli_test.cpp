// casg init / generate end to end through the binary, and its errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include "io/atomic_file.hpp"
#include "motion/bvh.hpp"
#include "tests/cli_run.hpp"
#include "tests/model/casg_helpers.hpp"

namespace fs = std::filesystem;

namespace {

using casg::test::CliRun;
CliRun run(const std::string& args) { return casg::test::run_casg(args); }

// A 16-bit mono 16 kHz WAV written by hand.
void write_wav(const std::string& path, const std::vector<float>& s) {
  std::ofstream f(path, std::ios::binary);
  auto u32 = [&](uint32_t v) { f.write(reinterpret_cast<const char*>(&v), 4); };
  auto u16 = [&](uint16_t v) { f.write(reinterpret_cast<const char*>(&v), 2); };
  f.write("RIFF", 4);
  u32(36 + 2 * s.size());
  f.write("WAVEfmt ", 8);
  u32(16);
  u16(1);
  u16(1);
  u32(16000);
  u32(32000);
  u16(2);
  u16(16);
  f.write("data", 4);
  u32(2 * s.size());
  for (float v : s) u16(uint16_t(int16_t(std::lround(std::clamp(v, -1.0f, 1.0f) * 32767))));
}

const std::string kZeggs = std::string(CASG_SOURCE_DIR) + "/data/zeggs/067_Speech_2_x_1_0";

class CasgCli : public ::testing::Test {
 protected:
  static fs::path dir_;
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("casg_cli_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    const CliRun r = run("init --preset casg-small --skeleton " + kZeggs + ".bvh --seed 3 --out " +
                         (dir_ / "m").string());
    ASSERT_EQ(r.status, 0) << r.output;
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static std::string d(const std::string& name) { return (dir_ / name).string(); }
};
fs::path CasgCli::dir_;

TEST_F(CasgCli, GeneratesTheSampleClip) {
  ASSERT_TRUE(fs::exists(kZeggs + ".wav")) << "no sample data at " << kZeggs;
  const CliRun r =
      run("generate --model " + d("m") + " --audio " + kZeggs + ".wav --out " + d("g.bvh"));
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("untrained"), std::string::npos) << r.output;
  const casg::motion::Motion m = casg::motion::read_bvh(d("g.bvh"));
  EXPECT_NEAR(m.frames, 2065, 1);
  EXPECT_EQ(m.skeleton.size(), 75);
  EXPECT_DOUBLE_EQ(m.fps(), 30.0);
  const CliRun info = run("motion info " + d("g.bvh"));
  EXPECT_EQ(info.status, 0) << info.output;
  EXPECT_NE(info.output.find("2065"), std::string::npos) << info.output;
}

TEST_F(CasgCli, BatchStyleAndStream) {
  // 4 s of the sample, as a batch of two with a style clip, and streamed.
  const auto a = casg::test::sine_audio(4.0, 16000, 1);
  write_wav(d("a.wav"), a);
  const std::string style = fs::exists(kZeggs + ".bvh") ? " --style " + kZeggs + ".bvh" : "";
  CliRun r = run("generate --model " + d("m") + " --audio " + d("a.wav") + " --audio " +
                 d("a.wav") + " --out " + d("b1.bvh") + " --out " + d("b2.bvh") + style);
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(casg::io::read_file(d("b1.bvh")), casg::io::read_file(d("b2.bvh")));
  EXPECT_EQ(casg::motion::read_bvh(d("b1.bvh")).frames, 120);
  r = run("generate --model " + d("m") + " --audio " + d("a.wav") + " --out " + d("s.bvh") + style +
          " --stream --chunk-ms 300");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("latency"), std::string::npos) << r.output;
  const auto s = casg::motion::read_bvh(d("s.bvh")), b = casg::motion::read_bvh(d("b1.bvh"));
  ASSERT_EQ(s.frames, b.frames);
  double worst = 0;
  for (size_t i = 0; i < s.values.size(); ++i)
    worst = std::max(worst, std::abs(s.values[i] - b.values[i]));
  EXPECT_LT(worst, 1e-3);  // the same frames, both printed with 6 decimals
  r = run("generate --model " + d("m") + " --audio " + d("a.wav") + " --out " + d("c.bvh") + style +
          " --device cpu");
  ASSERT_EQ(r.status, 0) << r.output;
  // The SEM is off in a new model; --sem-weight turns it on for one run and changes the motion.
  r = run("generate --model " + d("m") + " --audio " + d("a.wav") + " --out " + d("sem.bvh") +
          style + " --sem-weight 1");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(casg::io::read_file(d("sem.bvh")), casg::io::read_file(d("b1.bvh")));
  r = run("generate --model " + d("m") + " --audio " + d("a.wav") + " --out " + d("nosem.bvh") +
          style + " --no-sem");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(casg::io::read_file(d("nosem.bvh")), casg::io::read_file(d("b1.bvh")));
}

// A --list file written on Windows (CRLF line endings, a blank line among them): the outputs
// are named as its lines say, with no carriage return at the end of the name.
TEST_F(CasgCli, ListWithCrlfLineEndings) {
  write_wav(d("crlf.wav"), casg::test::sine_audio(1.0, 16000, 2));
  casg::io::write_file_atomic(
      d("crlf.txt"), "# audio output\r\n" + d("crlf.wav") + " " + d("crlf.bvh") + "\r\n\r\n");
  const CliRun r = run("generate --model " + d("m") + " --device cpu --list " + d("crlf.txt"));
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_TRUE(fs::exists(d("crlf.bvh"))) << r.output;
  EXPECT_FALSE(fs::exists(d("crlf.bvh") + "\r")) << r.output;
  EXPECT_EQ(casg::motion::read_bvh(d("crlf.bvh")).frames, 30);
}

// CASG_TIMING is a 0/1 switch (core/env.hpp): 0 prints no phase times (it used to turn them on),
// 1 prints them, any other value is refused, naming the variable.
TEST_F(CasgCli, TimingIsAZeroOrOneSwitch) {
  write_wav(d("timing.wav"), casg::test::sine_audio(1.0, 16000, 3));
  const std::string args =
      "generate --model " + d("m") + " --device cpu --audio " + d("timing.wav") + " --out ";
  const std::string phase = "generate: front end";
  CliRun r = casg::test::run_casg(args + d("timing0.bvh"), "CASG_TIMING=0");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(r.output.find(phase), std::string::npos) << r.output;
  r = casg::test::run_casg(args + d("timing1.bvh"), "CASG_TIMING=1");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find(phase), std::string::npos) << r.output;
  r = casg::test::run_casg(args + d("timing_yes.bvh"), "CASG_TIMING=yes");
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find("casg: error: CASG_TIMING=yes: expected 0 or 1"), std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(d("timing_yes.bvh")));
}

// init --out writes a new or empty folder, or a model with --overwrite; never into a folder of
// the user's, nothing written there.
TEST_F(CasgCli, InitOutNeverWritesIntoAUsersFolder) {
  const std::string init = "init --preset casg-small --skeleton " + kZeggs + ".bvh --seed 3 --out ";
  fs::create_directories(dir_ / "mine");
  std::ofstream(dir_ / "mine" / "notes.txt") << "mine";
  CliRun r = run(init + d("mine") + " --overwrite");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.output.find(d("mine") + ": exists and is not a casg model"), std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(dir_ / "mine" / "config.json"));
  r = run(init + d("m"));  // SetUp's model
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.output.find("holds a casg model already: pass --overwrite"), std::string::npos)
      << r.output;
  EXPECT_EQ(run(init + d("m") + " --overwrite").status, 0);
  fs::create_directories(dir_ / "empty");
  EXPECT_EQ(run(init + d("empty")).status, 0);
  EXPECT_TRUE(fs::exists(dir_ / "empty" / "config.json"));
}

// casg quantize writes a q8 model beside the f32 one, reports the errors it costs, and casg
// generate reads it; --weights quantises at load, to the same motion. A quantised model does not
// convert again, and --out never takes the input model.
TEST_F(CasgCli, QuantizeWritesAModelGenerateReads) {
  const auto a = casg::test::sine_audio(2.0, 16000, 4);
  write_wav(d("q.wav"), a);
  CliRun r = run("quantize --model " + d("m") + " --to q8 --out " + d("m-q8") + " --check " +
                 d("q.wav") + " --check-frames 20");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("q8 weights in 18 matrices"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("weight error"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("over 20 frames of " + d("q.wav")), std::string::npos) << r.output;
  EXPECT_LT(fs::file_size(dir_ / "m-q8" / "model.safetensors"),
            fs::file_size(dir_ / "m" / "model.safetensors") / 2);
  r = run("generate --model " + d("m-q8") + " --audio " + d("q.wav") + " --out " + d("q8.bvh"));
  ASSERT_EQ(r.status, 0) << r.output;
  r = run("generate --model " + d("m") + " --weights q8 --audio " + d("q.wav") + " --out " +
          d("q8-load.bvh"));
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(casg::io::read_file(d("q8.bvh")), casg::io::read_file(d("q8-load.bvh")));
  r = run("generate --model " + d("m") + " --audio " + d("q.wav") + " --out " + d("f32.bvh"));
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(casg::io::read_file(d("q8.bvh")), casg::io::read_file(d("f32.bvh")));

  r = run("generate --model " + d("m-q8") + " --weights f16 --audio " + d("q.wav") + " --out " +
          d("x.bvh"));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.output.find(d("m-q8") + ": its weights are q8; f16 weights come from the f32 model"),
            std::string::npos)
      << r.output;
  r = run("quantize --model " + d("m-q8") + " --to f16 --out " + d("m-f16"));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.output.find("its weights are q8"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir_ / "m-f16"));
  r = run("quantize --model " + d("m") + " --to f16 --out " + d("m"));
  EXPECT_EQ(r.status, 1) << r.output;
  // A --check input that cannot be read fails before anything is written.
  r = run("quantize --model " + d("m") + " --to f16 --out " + d("m-f16") + " --check " +
          d("nowhere.wav"));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.output.find(d("nowhere.wav")), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir_ / "m-f16"));
  EXPECT_EQ(run("motion info " + d("q8.bvh")).status, 0);
  EXPECT_TRUE(fs::exists(dir_ / "m" / "model.safetensors"));
}

// A model with the WavLM branch (the small random WavLM of the WavLM tests): generation runs the
// windowed WavLM, agrees across backends, and fails clearly when the WavLM directory is gone.
TEST_F(CasgCli, WavLMBranch) {
  const std::string wavlm = std::string(CASG_TEST_DATA) + "/model/wavlm_base";
  CliRun r = run("init --preset casg-small --skeleton " + kZeggs + ".bvh --seed 4 --wavlm " +
                 wavlm + " --out " + d("w"));
  ASSERT_EQ(r.status, 0) << r.output;
  write_wav(d("w.wav"), casg::test::sine_audio(1.0, 16000, 2));
  r = run("generate --model " + d("w") + " --audio " + d("w.wav") + " --out " + d("wv.bvh"));
  ASSERT_EQ(r.status, 0) << r.output;
  r = run("generate --model " + d("w") + " --audio " + d("w.wav") + " --out " + d("wc.bvh") +
          " --device cpu");
  ASSERT_EQ(r.status, 0) << r.output;
  const auto v = casg::motion::read_bvh(d("wv.bvh")), c = casg::motion::read_bvh(d("wc.bvh"));
  EXPECT_EQ(v.frames, 30);
  ASSERT_EQ(v.values.size(), c.values.size());
  double num = 0, den = 0;
  for (size_t i = 0; i < v.values.size(); ++i) {
    num += (v.values[i] - c.values[i]) * (v.values[i] - c.values[i]);
    den += c.values[i] * c.values[i];
  }
  EXPECT_LT(std::sqrt(num / den), 1e-3);
  r = run("generate --model " + d("w") + " --audio " + d("w.wav") + " --out " + d("wx.bvh") +
          " --wavlm " + d("no-such-dir"));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.output.find("no-such-dir"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(d("wx.bvh")));
}

// SIGINT or SIGTERM while --stream writes: the temp file beside the output is removed and the
// process ends by the signal (it used to leave out.bvh.tmp.PID).
TEST_F(CasgCli, InterruptedStreamLeavesNothing) {
  const std::vector<float> second(16000, 0.0f);
  write_wav(d("head.wav"), second);
  std::string wav = casg::io::read_file(d("head.wav"));
  std::memset(wav.data() + 4, 0xff, 4);   // RIFF size unknown, as a pipe writes it
  std::memset(wav.data() + 40, 0xff, 4);  // data size unknown
  casg::io::write_file_atomic(d("head.wav"), wav);
  for (const char* sig : {"INT", "TERM"}) {
    // set -m: a background job of a script would otherwise start with SIGINT ignored; %1 is the
    // whole pipeline, so the feeder goes too.
    const std::string script =
        "set -m; (cat " + d("head.wav") + "; sleep 8) | " + std::string(CASG_BINARY) +
        " generate --model " + d("m") + " --audio - --out " + d("live.bvh") +
        " --stream --chunk-ms 100 --device cpu 2>/dev/null & sleep 3; kill -" + sig +
        " %1; wait %1; echo $? > " + d("rc.txt");
    ASSERT_EQ(std::system(("bash -c '" + script + "'").c_str()), 0);
    EXPECT_EQ(casg::io::read_file(d("rc.txt")), std::string(sig) == "INT" ? "130\n" : "143\n")
        << sig;
    EXPECT_FALSE(fs::exists(d("live.bvh"))) << sig;
    fs::remove(d("live.bvh"));
    for (const auto& e : fs::directory_iterator(dir_))
      EXPECT_EQ(e.path().string().find("live.bvh.tmp"), std::string::npos)
          << sig << ": " << e.path();
  }
}

TEST_F(CasgCli, BadInputsFailCleanly) {
  auto expect_fail = [&](const std::string& args, const std::string& needle,
                         const std::string& out) {
    const CliRun r = run(args);
    EXPECT_NE(r.status, 0) << args << "\n" << r.output;
    EXPECT_NE(r.output.find(needle), std::string::npos) << args << "\n" << r.output;
    EXPECT_FALSE(fs::exists(out)) << out << " left behind";
    for (const auto& e : fs::directory_iterator(dir_))
      EXPECT_EQ(e.path().string().find(".tmp."), std::string::npos) << e.path();
  };
  const auto a = casg::test::sine_audio(1.0, 16000, 1);
  // Inputs.
  casg::io::write_file_atomic(d("empty.wav"), "");
  expect_fail("generate --model " + d("m") + " --audio " + d("empty.wav") + " --out " + d("x.bvh"),
              "empty.wav", d("x.bvh"));
  {
    std::ofstream f(d("short.wav"), std::ios::binary);
    const uint32_t n = 100;
    f.write("RIFF", 4);
    uint32_t v = 36 + 2 * n;
    f.write(reinterpret_cast<const char*>(&v), 4);
    f.write("WAVEfmt ", 8);
    const uint32_t fmt[4] = {16, 0x00010001u, 16000, 32000};
    f.write(reinterpret_cast<const char*>(fmt), 16);
    const uint32_t tail = 0x00100002u;
    f.write(reinterpret_cast<const char*>(&tail), 4);
    f.write("data", 4);
    v = 2 * n;
    f.write(reinterpret_cast<const char*>(&v), 4);
    std::vector<int16_t> z(n, 100);
    f.write(reinterpret_cast<const char*>(z.data()), 2 * n);
  }
  expect_fail("generate --model " + d("m") + " --audio " + d("short.wav") + " --out " + d("x.bvh"),
              "too short", d("x.bvh"));
  // --stream's reader (libsndfile): hostile chunk sizes are refused as undecodable, naming the
  // file.
  auto stream_wav = [&](const std::string& name, const std::string& chunks) {
    std::ofstream(d(name), std::ios::binary)
        << "RIFF" << std::string(4, '\xff') << "WAVE" << chunks;
    return "generate --model " + d("m") + " --audio " + d(name) + " --out " + d("x.bvh") +
           " --stream";
  };
  const std::string fmt16("fmt \x10\0\0\0\x03\0\x01\0\x80\x3e\0\0\0\xfa\0\0\x04\0\x20\0",
                          24);  // float32 16 kHz mono
  expect_fail(stream_wav("fmt_huge.wav", "fmt \xff\xff\xff\xff"),
              d("fmt_huge.wav") + ": cannot decode audio", d("x.bvh"));
  expect_fail(stream_wav("junk_huge.wav", fmt16 + "JUNK\xf0\xff\xff\xff" + std::string(100, 'j')),
              d("junk_huge.wav") + ": cannot decode audio", d("x.bvh"));
  expect_fail("generate --model " + d("m") + " --audio " + d("nope.wav") + " --out " + d("x.bvh"),
              "nope.wav", d("x.bvh"));
  // Model files.
  fs::copy(dir_ / "m", dir_ / "m_nocfg", fs::copy_options::recursive);
  fs::remove(dir_ / "m_nocfg" / "config.json");
  expect_fail(
      "generate --model " + d("m_nocfg") + " --audio " + d("short.wav") + " --out " + d("x.bvh"),
      "config.json", d("x.bvh"));
  fs::copy(dir_ / "m", dir_ / "m_bad", fs::copy_options::recursive);
  casg::io::write_file_atomic(dir_ / "m_bad" / "model.safetensors", std::string(64, 'x'));
  expect_fail(
      "generate --model " + d("m_bad") + " --audio " + d("short.wav") + " --out " + d("x.bvh"),
      "model.safetensors", d("x.bvh"));
  // Style on another skeleton.
  casg::motion::write_bvh(d("other.bvh"), casg::test::tiny_skeleton(4, 10, 1));
  if (fs::exists(kZeggs + ".wav"))
    expect_fail("generate --model " + d("m") + " --audio " + kZeggs + ".wav --style " +
                    d("other.bvh") + " --out " + d("x.bvh"),
                "other skeleton", d("x.bvh"));
  // Unknown device; mismatched pairs.
  expect_fail("generate --model " + d("m") + " --audio " + d("short.wav") + " --out " + d("x.bvh") +
                  " --device tpu",
              "device", d("x.bvh"));
  expect_fail("generate --model " + d("m") + " --audio " + d("short.wav") + " --out " + d("x.bvh") +
                  " --sem-weight 2",
              "sem-weight", d("x.bvh"));
  expect_fail("generate --model " + d("m") + " --audio " + d("short.wav") + " --out " + d("x.bvh") +
                  " --out " + d("y.bvh"),
              "--out", d("x.bvh"));
}

}  // namespace
