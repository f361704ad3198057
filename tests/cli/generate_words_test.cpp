// casg generate --words: each take's word timings written beside its output as OUT.TextGrid (the
// motion does not change), and the refusals: one line naming the file, a non-zero exit, no
// output left behind.
#include <filesystem>
#include <fstream>
#include <string>

#include "io/atomic_file.hpp"
#include "io/transcript.hpp"
#include "tests/cli/hostile.hpp"

namespace casg::test {
namespace {

namespace fs = std::filesystem;

// Azure-style word boundaries (100 ns ticks) inside kSpeechWav's 3.1 s.
const char* kWords = R"([{"Text": "Hello", "AudioOffset": 2000000, "Duration": 4000000},
  {"Text": "there", "AudioOffset": 7000000, "Duration": 5000000}])";

class GenerateWords : public HostileCli {
 protected:
  static std::string write(const std::string& name, const std::string& text) {
    std::ofstream(dir() / name, std::ios::binary) << text;
    return path(name);
  }
  static std::string generate(const std::string& args) {
    return "generate --device cpu -m " + model() + " " + args;
  }
};

TEST_F(GenerateWords, WritesTheWordsBesideTheOutputAndKeepsTheMotion) {
  const std::string words = write("w.json", kWords);
  const CliRun plain = run_casg(generate("-f " + kSpeechWav + " -o " + path("plain.bvh")));
  ASSERT_EQ(plain.status, 0) << plain.output;
  const CliRun r =
      run_casg(generate("-f " + kSpeechWav + " -o " + path("take.bvh") + " --words " + words));
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(io::read_file(path("take.bvh")), io::read_file(path("plain.bvh")));
  const std::vector<io::Word> got = io::load_transcript(path("take.TextGrid"));
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0].text, "Hello");
  EXPECT_DOUBLE_EQ(got[0].start, 0.2);
  EXPECT_DOUBLE_EQ(got[0].end, 0.6);
  EXPECT_EQ(got[1].text, "there");
  EXPECT_DOUBLE_EQ(got[1].end, 1.2);
}

TEST_F(GenerateWords, ListThirdColumnAndStreamWriteTheTextGrid) {
  const std::string words = write("l.json", kWords);
  const std::string list = write("l.txt", kSpeechWav + " " + path("l1.bvh") + " " + words + "\n" +
                                              kSpeechWav + " " + path("l2.bvh") + "\n");
  const CliRun r = run_casg(generate("--list " + list));
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(io::load_transcript(path("l1.TextGrid")).size(), 2u);
  EXPECT_FALSE(fs::exists(path("l2.TextGrid")));
  const CliRun s = run_casg(
      generate("--stream -f " + kSpeechWav + " -o " + path("s.bvh") + " --words " + words));
  ASSERT_EQ(s.status, 0) << s.output;
  EXPECT_EQ(io::load_transcript(path("s.TextGrid")).size(), 2u);
}

TEST_F(GenerateWords, RefusalsAreOneLineAndLeaveNoOutput) {
  const std::string words = write("r.json", kWords);
  const std::string out = path("r.bvh");
  const std::string one = "-f " + kSpeechWav + " -o " + out;
  EXPECT_TRUE(refused(run_casg(generate(one + " --words " + words + " --words " + words)),
                      "1 --audio but 2 --words"));
  EXPECT_TRUE(refused(run_casg(generate(one + " --words " + write("r.txt", "hello there"))),
                      "r.txt: the words have no timings"));
  const std::string sentence =
      write("sentence.jsonl", "{\"time\": 0, \"type\": \"sentence\", \"value\": \"Hi.\"}\n");
  EXPECT_TRUE(
      refused(run_casg(generate(one + " --words " + sentence)), "sentence.jsonl: no words"));
  const std::string late = write("late.json", R"([{"word": "late", "start": 2.9, "end": 3.5}])");
  EXPECT_TRUE(refused(run_casg(generate(one + " --words " + late)), "word 0 'late' ends at"));
  for (bool stream : {false, true})
    EXPECT_TRUE(refused(run_casg(generate((stream ? "--stream " : "") + one + " --words " + late)),
                        "late.json"));
  EXPECT_TRUE(refused(run_casg(generate(one + " --words " +
                                        write("bad.json", "[{\"word\": \"\xff\", \"start\": 0}]"))),
                      "bad.json"));
  EXPECT_TRUE(refused(run_casg(generate("-f " + kSpeechWav + " -o - --words " + words)),
                      "with -o - (stdout) there is none"));
  EXPECT_FALSE(fs::exists(out));
  EXPECT_FALSE(fs::exists(path("r.TextGrid")));
  // The TextGrid beside in.bvh would replace the words it reads.
  const std::string tg = path("in.TextGrid");
  io::write_textgrid(tg, {{"hi", 0.1, 0.5}}, 3.1);
  const std::string before = io::read_file(tg);
  EXPECT_TRUE(refused(
      run_casg(generate("-f " + kSpeechWav + " -o " + path("in.bvh") + " --words " + tg)), tg));
  EXPECT_EQ(io::read_file(tg), before);
  EXPECT_FALSE(fs::exists(path("in.bvh")));
}

}  // namespace
}  // namespace casg::test
