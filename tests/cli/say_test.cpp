// casg say through the binary: its WAV and TextGrid are what casg's own readers read, its BVH is
// what `generate` makes from that WAV, the stream equals the offline result, the outputs are a
// take that `data prepare --clip` reads like any transcript, and bad text is one line each.
#include <cmath>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "io/atomic_file.hpp"
#include "io/audio.hpp"
#include "io/npy.hpp"
#include "io/transcript.hpp"
#include "motion/bvh.hpp"
#include "tests/bvh_difference.hpp"
#include "tests/cli/hostile.hpp"

namespace fs = std::filesystem;
using casg::test::refused;
using casg::test::run_casg;
using casg::test::run_command;

namespace {

using casg::test::worst_difference;

const std::string kText = "Hello, and welcome. This is casg, a gesture generator.";
const std::vector<std::string> kWords = {"Hello", "and", "welcome", "This",     "is",
                                         "casg",  "a",   "gesture", "generator"};

class SayCli : public casg::test::HostileCli {
 protected:
  static std::string say(const std::string& args) {
    return "say -m " + model() + " --device cpu " + args;
  }
};

std::vector<std::string> texts(const std::vector<casg::io::Word>& words) {
  std::vector<std::string> t;
  for (const casg::io::Word& w : words) t.push_back(w.text);
  return t;
}

}  // namespace

TEST_F(SayCli, ItsWavAndTextGridAreReadBackAndGenerateMakesItsBvh) {
  const casg::test::CliRun r = run_casg(say("\"" + kText + "\" -o " + path("a")));
  ASSERT_EQ(r.status, 0) << r.output;
  const casg::io::Audio audio = casg::io::load_audio(path("a.wav"));
  EXPECT_EQ(audio.sample_rate, 22050);  // espeak-ng's own rate, unresampled
  const auto words = casg::io::load_transcript(path("a.TextGrid"));
  EXPECT_EQ(texts(words), kWords);
  EXPECT_LE(words.back().end, double(audio.samples.size()) / audio.sample_rate);
  const casg::test::CliRun g = run_casg("generate -m " + model() + " --device cpu -f " +
                                        path("a.wav") + " -o " + path("g.bvh"));
  ASSERT_EQ(g.status, 0) << g.output;
  EXPECT_EQ(casg::io::read_file(path("g.bvh")), casg::io::read_file(path("a.bvh")));
  const auto m = casg::motion::read_bvh(path("a.bvh"));
  EXPECT_NEAR(m.frames * m.frame_time, double(audio.samples.size()) / audio.sample_rate, 0.05);
}

TEST_F(SayCli, StreamEqualsOfflineAndItsAudioCanGoToStdout) {
  ASSERT_EQ(run_casg(say("\"" + kText + "\" -o " + path("off"))).status, 0);
  const casg::test::CliRun s =
      run_casg(say("\"" + kText + "\" -o " + path("on") + " --stream --chunk-ms 120"));
  ASSERT_EQ(s.status, 0) << s.output;
  EXPECT_LT(worst_difference(casg::motion::read_bvh(path("on.bvh")),
                             casg::motion::read_bvh(path("off.bvh"))),
            1e-3);
  EXPECT_TRUE(casg::io::read_file(path("on.wav")) == casg::io::read_file(path("off.wav")));
  EXPECT_EQ(casg::io::read_file(path("on.TextGrid")), casg::io::read_file(path("off.TextGrid")));
  // The speech on stdout as it is made: a WAV of unknown length that casg reads like a file's.
  // (In a subshell: run_command sends its stderr to the test, not into the WAV.)
  const casg::test::CliRun p = run_command("(" + std::string(CASG_BINARY) + " " +
                                           say("\"" + kText + "\" -o " + path("piped") +
                                               " --stream --audio-stdout > " + path("stdout.wav")) +
                                           ")");
  ASSERT_EQ(p.status, 0) << p.output;
  EXPECT_FALSE(fs::exists(path("piped.wav")));
  const std::string piped = casg::io::read_file(path("stdout.wav")),
                    file = casg::io::read_file(path("off.wav"));
  EXPECT_TRUE(piped.substr(44) == file.substr(44)) << piped.size() << " vs " << file.size();
  EXPECT_EQ(piped.substr(40, 4), std::string(4, '\xFF'));
  EXPECT_LT(worst_difference(casg::motion::read_bvh(path("piped.bvh")),
                             casg::motion::read_bvh(path("off.bvh"))),
            1e-3);
}

// --frames-stdout: a JSON line a frame, as it is made, with the values the streamed BVH holds.
TEST_F(SayCli, StreamedFramesOnStdoutAreTheBvhsFrames) {
  const casg::test::CliRun r =
      run_command("(" + std::string(CASG_BINARY) + " " +
                  say("\"" + kText + "\" -o " + path("lines") +
                      " --stream --chunk-ms 200 --frames-stdout > " + path("frames.jsonl")) +
                  ")");
  ASSERT_EQ(r.status, 0) << r.output;
  const casg::motion::Motion bvh = casg::motion::read_bvh(path("lines.bvh"));
  std::istringstream in(casg::io::read_file(path("frames.jsonl")));
  int frame = 0;
  for (std::string line; std::getline(in, line); ++frame) {
    const nlohmann::json j = nlohmann::json::parse(line);
    ASSERT_EQ(j.at("frame").get<int>(), frame);
    const auto values = j.at("values").get<std::vector<double>>();
    ASSERT_EQ(int(values.size()), bvh.skeleton.channel_count);
    ASSERT_LT(frame, bvh.frames);
    for (int c = 0; c < bvh.skeleton.channel_count; ++c)
      EXPECT_NEAR(values[size_t(c)], bvh.row(frame)[c], 1e-6) << frame << " " << c;
  }
  EXPECT_EQ(frame, bvh.frames);
  EXPECT_TRUE(
      refused(run_casg(say("hi -o " + path("both") + " --stream --frames-stdout --audio-stdout")),
              "choose one"));
}

TEST_F(SayCli, TextFromAFileStdinOrAListOneUtteranceALine) {
  std::ofstream(path("lines.txt")) << "The first line.\n\nAnd the second one.\n";
  ASSERT_EQ(run_casg(say("--text-file " + path("lines.txt") + " -o " + path("lines"))).status, 0);
  EXPECT_EQ(texts(casg::io::load_transcript(path("lines-2.TextGrid"))),
            (std::vector<std::string>{"And", "the", "second", "one"}));
  EXPECT_TRUE(fs::exists(path("lines-1.bvh")));
  ASSERT_EQ(run_command("echo 'From stdin.' | " + std::string(CASG_BINARY) + " " +
                        say("-o " + path("stdin")))
                .status,
            0);
  EXPECT_EQ(texts(casg::io::load_transcript(path("stdin.TextGrid"))),
            (std::vector<std::string>{"From", "stdin"}));
  std::ofstream(path("list.txt")) << path("x") << " One batch,\n" << path("y") << " two takes.\n";
  const casg::test::CliRun l = run_casg(say("--list " + path("list.txt")));
  ASSERT_EQ(l.status, 0) << l.output;
  EXPECT_EQ(texts(casg::io::load_transcript(path("y.TextGrid"))),
            (std::vector<std::string>{"two", "takes"}));
  EXPECT_TRUE(fs::exists(path("x.wav")));
}

// The outputs are a take (X.bvh beside X.wav and X.TextGrid): `data prepare --clip` embeds its
// words exactly as it embeds the same words given as a JSON transcript.
TEST_F(SayCli, ItsWordsTakeTheTranscriptPathLikeAnyTranscript) {
  fs::create_directories(dir() / "take_tg");
  ASSERT_EQ(run_casg(say("\"" + kText + " " + kText + "\" -o " + path("take_tg/t"))).status, 0);
  fs::create_directories(dir() / "take_json");
  for (const char* ext : {".wav", ".bvh"})
    fs::copy_file(path("take_tg/t") + ext, path("take_json/t") + ext);
  std::string json = "[";
  for (const casg::io::Word& w : casg::io::load_transcript(path("take_tg/t.TextGrid"))) {
    char b[160];
    std::snprintf(b, sizeof b, "%s{\"word\": \"%s\", \"start\": %.17g, \"end\": %.17g}",
                  json.size() > 1 ? ", " : "", w.text.c_str(), w.start, w.end);
    json += b;
  }
  std::ofstream(path("take_json/t.json")) << json << "]";
  for (const char* take : {"take_tg", "take_json"}) {
    const casg::test::CliRun p = run_casg(
        std::string("data prepare --data ") + path(take) + " -o " + path(take) + "_cache --clip " +
        CASG_TEST_DATA + "/model/clip --clip-tokenizer " + CASG_SOURCE_DIR +
        "/data/clip/bpe_simple_vocab_16e6.txt.gz --text-window 32 --text-stride 16");
    ASSERT_EQ(p.status, 0) << p.output;
  }
  const auto tg = casg::io::read_npy(path("take_tg_cache") + "/clips/0.text.npy"),
             js = casg::io::read_npy(path("take_json_cache") + "/clips/0.text.npy");
  ASSERT_GT(tg.data.size(), 0u);
  EXPECT_EQ(tg.data, js.data);
  double norm = 0;
  for (float v : tg.data) norm += double(v) * v;
  EXPECT_GT(norm, 0);  // the windows hold words
}

TEST_F(SayCli, BadTextAndVoicesAreOneLineEach) {
  EXPECT_TRUE(refused(run_casg(say("\"\" -o " + path("e"))), "the text: no text to speak"));
  EXPECT_TRUE(refused(run_casg(say("\"... ,!? --\" -o " + path("p"))), "no words to speak"));
  std::string many;
  for (int i = 0; i < 10000; ++i) many += "word ";
  std::ofstream(path("many.txt")) << many << "\n";
  EXPECT_TRUE(refused(run_casg(say("--text-file " + path("many.txt") + " -o " + path("n"))),
                      "many.txt:1: 10000 words"));
  std::ofstream(path("many_list.txt")) << path("n") << " " << many << "\n";
  EXPECT_TRUE(
      refused(run_casg(say("--list " + path("many_list.txt"))), "many_list.txt:1: 10000 words"));
  EXPECT_TRUE(refused(run_casg(say("hello --voice no-such-voice -o " + path("v"))),
                      "--voice 'no-such-voice'"));
  std::ofstream(path("latin1.txt")) << "caf\xE9 au lait\n";
  EXPECT_TRUE(refused(run_casg(say("--text-file " + path("latin1.txt") + " -o " + path("u"))),
                      "latin1.txt:1:1: not UTF-8"));
  EXPECT_TRUE(refused(run_casg(say("hello --rate 5000 -o " + path("r"))), "--rate"));
  EXPECT_TRUE(refused(run_casg(say("hello --audio-stdout -o " + path("s"))), "--audio-stdout"));
  EXPECT_TRUE(refused(run_casg(say("hello --stream --render -o " + path("s"))), "--render"));
  std::ofstream(path("one.txt")) << path("s") << " hello\n";
  EXPECT_TRUE(refused(run_casg(say("--list " + path("one.txt") + " -o " + path("s"))),
                      "-o does not apply"));
  // An output over an input of the run: the text file itself.
  std::ofstream(path("own.wav")) << "hello\n";
  EXPECT_TRUE(
      refused(run_casg(say("--text-file " + path("own.wav") + " -o " + path("own"))), "own.wav"));
  EXPECT_EQ(casg::io::read_file(path("own.wav")), "hello\n");
  for (const char* stem : {"e", "p", "n", "v", "u", "r", "s"})
    for (const char* ext : {".wav", ".bvh", ".TextGrid"})
      EXPECT_FALSE(fs::exists(path(stem) + ext)) << stem << ext;
}
