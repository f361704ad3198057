// Issue 31, options and environment: every numeric option of every command has a declared range
// (apps/casg/option_range.hpp), shown in --help and checked while the command line is parsed;
// CASG_* values follow core/env.hpp's rule; --list files go through io/list_file.hpp.
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <future>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "tests/cli/hostile.hpp"
#include "tests/train/synthetic_data.hpp"

namespace casg::test {
namespace {

namespace fs = std::filesystem;

// ---- The option walk ----

// The subcommand names a --help output lists under "Subcommands:".
std::vector<std::string> subcommands(const std::string& help) {
  std::vector<std::string> out;
  std::istringstream in(help);
  bool inside = false;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("Subcommands:", 0) == 0) {
      inside = true;
    } else if (inside) {
      std::istringstream words(line);
      std::string name;
      if (!(words >> name)) break;
      out.push_back(name);
    }
  }
  return out;
}

// A numeric option as its --help line shows it: "--fps FLOAT:[1, 1000]=30".
struct NumericOption {
  std::string name;   // "--fps"
  std::string range;  // "[1, 1000]" or "(0, 1]"; empty when the line shows none
  double lo = 0, hi = 0;
  bool lo_open = false;
  bool admits(double v) const {
    return std::isfinite(v) && (lo_open ? v > lo : v >= lo) && v <= hi;
  }
};

std::vector<NumericOption> numeric_options(const std::string& help) {
  static const std::regex line(
      R"(^\s+(?:-\w,)?(--[\w-]+) (?:INT|UINT|FLOAT)\b(:([\[(])([^,\]]+), ([^\]]+)\])?)");
  std::vector<NumericOption> out;
  std::istringstream in(help);
  for (std::string text; std::getline(in, text);) {
    std::smatch m;
    if (!std::regex_search(text, m, line)) continue;
    NumericOption o{m[1]};
    if (m[2].matched) {
      o.range = m[2].str().substr(1);
      o.lo_open = m[3] == "(";
      o.lo = std::strtod(m[4].str().c_str(), nullptr);
      o.hi = std::strtod(m[5].str().c_str(), nullptr);
    }
    out.push_back(o);
  }
  return out;
}

// Every command path ("generate", "train sem", ...) with its --help text, found by walking the
// help tree from the top, so that a command added later is walked too.
std::vector<std::pair<std::string, std::string>> command_helps() {
  std::vector<std::pair<std::string, std::string>> out;
  std::vector<std::string> todo = subcommands(run_casg("--help").output);
  while (!todo.empty()) {
    const std::string cmd = todo.back();
    todo.pop_back();
    const std::string help = run_casg(cmd + " --help").output;
    out.emplace_back(cmd, help);
    for (const std::string& sub : subcommands(help)) todo.push_back(cmd + " " + sub);
  }
  return out;
}

// Each numeric option of each command gets NaN, -1, 0 and 1e30. An option given alone, followed
// by an option no command has, never starts the work: a value outside the range must be refused
// by name ("--fps: must be in [1, 1000], got 'nan'"); one inside it gets past the option and ends
// on the missing or unknown arguments instead, never on an error about the option itself.
TEST(OptionWalk, EveryNumericOptionShowsItsRangeAndRefusesValuesOutsideIt) {
  const auto helps = command_helps();
  ASSERT_GT(helps.size(), 20u) << "the help tree was not walked";
  size_t checked = 0;
  for (const auto& [cmd, help] : helps)
    for (const NumericOption& o : numeric_options(help)) {
      EXPECT_FALSE(o.range.empty()) << "casg " << cmd << " " << o.name << ": no range in --help";
      if (o.range.empty()) continue;
      // The four runs of an option at once: the walk is hundreds of process starts.
      const std::vector<std::string> values{"nan", "-1", "0", "1e30"};
      std::vector<std::future<CliRun>> runs;
      for (const std::string& value : values)
        runs.push_back(std::async(std::launch::async, run_casg,
                                  cmd + " " + o.name + " " + value + " --not-an-option", ""));
      for (size_t i = 0; i < values.size(); ++i) {
        const std::string& value = values[i];
        const std::string line = cmd + " " + o.name + " " + value + " --not-an-option";
        const CliRun r = runs[i].get();
        ASSERT_TRUE(r.status > 0 && r.status < 128) << "casg " << line << ":\n" << r.output;
        if (o.admits(std::strtod(value.c_str(), nullptr))) {
          EXPECT_EQ(r.output.find(o.name + ":"), std::string::npos) << "casg " << line << ":\n"
                                                                    << r.output;
          EXPECT_EQ(r.output.find(o.name + " ="), std::string::npos) << "casg " << line << ":\n"
                                                                     << r.output;
        } else {
          EXPECT_TRUE(refused(r, o.name + ": must be in " + o.range)) << "casg " << line;
        }
        ++checked;
      }
    }
  EXPECT_GT(checked, 400u) << "fewer numeric options than casg has";
}

// ---- The cases of the issue ----

struct Case {
  std::string args;    // a command line
  std::string needle;  // what its one-line error must name
};

class HostileOptions : public HostileCli {};

// Values the option parser refuses before any work: NaN, values outside the range, and the
// absurd sizes that used to exhaust memory instead of being refused.
TEST_F(HostileOptions, OutOfRangeValuesAreRefusedByName) {
  const std::string wav = kSpeechWav, bvh = kZeggsTake + ".bvh", m = model();
  const std::string gen = "generate -m " + m + " -f " + wav + " -o " + path("g.bvh");
  const std::string sem = "train sem --cache " + path("c") + " -o " + path("sem");
  const std::string tgen = "train gen --cache " + path("c") + " -m " + m;
  const std::string mel = "features mel -f " + wav + " -o " + path("mel.npy");
  const std::string dec =
      "motion decode --features " + path("e.npy") + " --skeleton " + bvh + " -o " + path("d.bvh");
  const std::string data = "data prepare --data " + path("d") + " -o " + path("c");
  const Case cases[] = {
      {gen + " --temperature nan", "--temperature"},
      {gen + " --sem-weight nan", "--sem-weight"},
      {gen + " --stream --chunk-ms 2e9", "--chunk-ms: must be in [1, 60000]"},
      {tgen + " --w-lpos nan", "--w-lpos"},
      {tgen + " --w-lpos -100", "--w-lpos"},
      {tgen + " --window 1", "--window"},
      {tgen + " --kl-rate nan", "--kl-rate"},
      {sem + " --stride -5", "--stride"},
      {sem + " --lr-decay 0", "--lr-decay"},
      {sem + " --clip-norm nan", "--clip-norm"},
      {sem + " --lr nan", "--lr"},
      {sem + " --beta nan", "--beta"},
      {sem + " --lr 1e30", "--lr"},
      {sem + " --batch 0", "--batch"},
      {sem + " --batch -1", "--batch"},
      {data + " --val-seconds -5", "--val-seconds"},
      {data + " --val-every -1", "--val-every"},
      {data + " --text-window 0", "--text-window"},
      {data + " --text-stride 0", "--text-stride"},
      {data + " --fps 100000", "--fps"},
      {"motion encode --bvh " + bvh + " -o " + path("e.npy") + " --fps -30", "--fps"},
      {"motion encode --bvh " + bvh + " -o " + path("e.npy") + " --fps nan", "--fps"},
      {"motion encode --bvh " + bvh + " -o " + path("e.npy") + " --fps 1e9", "--fps"},
      {"motion encode --bvh " + bvh + " -o " + path("e.npy") + " --fps 1e-300", "--fps"},
      {dec + " --decimals 500", "--decimals: must be in [0, 17]"},
      {dec + " --decimals 2147483647", "--decimals"},
      {mel + " --sr 1", "--sr"},
      {mel + " --sr nan", "--sr"},
      {mel + " --sr 1e10", "--sr: must be in [1000, 192000]"},
      {mel + " --fmax 1e9", "--fmax"},
      {mel + " --fmin 5000 --fmax -1", "--fmax"},
      {mel + " --lufs 1000", "--lufs"},
      {"render --bvh " + bvh + " -o " + path("r.png") + " --sheet-frames 0", "--sheet-frames"},
      {"render --bvh " + bvh + " -o " + path("r.png") + " --sheet-columns 0", "--sheet-columns"},
      {"render --bvh " + bvh + " -o " + path("r.png") + " --height 2147483647", "--height"},
      {"plot --log " + path("l.jsonl") + " -o " + path("p.png") + " --height -5", "--height"},
      {"plot --log " + path("l.jsonl") + " -o " + path("p.png") + " --width 0", "--width"},
      {"bench generate --backends bogus", "--backends"},
      {"bench generate --batch ''", "--batch"},
      {"eval --audio " + wav + " --baseline reference-delayed --reference " + bvh + " --delay -5",
       "--delay"},
      {"eval --audio " + wav + " --baseline reference-delayed --reference " + bvh +
           " --delay 1e308",
       "--delay"},
      {"eval --audio " + wav + " --motion " + bvh + " --joints ,", "--joints"},
      {"eval train-extractor --cache " + path("c") + " -o " + path("x") + " --window 10000",
       "--window"},
  };
  for (const Case& c : cases) EXPECT_TRUE(refused(run_casg(c.args), c.needle)) << "casg " << c.args;
  // A refused option leaves no model folder behind.
  EXPECT_FALSE(fs::exists(path("sem")));
}

// Band edges are checked against each other and the sample rate once the audio is read.
TEST_F(HostileOptions, MelBandEdgesOutOfOrderAreRefused) {
  const std::string mel = "features mel --device cpu -f " + kSpeechWav + " -o " + path("mel.npy");
  EXPECT_TRUE(refused(run_casg(mel + " --fmin 5000 --fmax 100"), "--fmin"));
  EXPECT_TRUE(refused(run_casg(mel + " --fmax 9000"), "--fmax"));  // 16 kHz: Nyquist is 8 kHz
  EXPECT_FALSE(fs::exists(path("mel.npy")));
}

// A sidecar whose recorded width is not the array's is refused, not ignored.
TEST_F(HostileOptions, DecodeRefusesASidecarWhoseDimsDisagree) {
  const std::string e = path("dims.npy"), side = path("dims.json");
  const CliRun enc = run_casg("motion encode --bvh " + kZeggsTake + ".bvh -o " + e);
  ASSERT_EQ(enc.status, 0) << enc.output;
  std::ifstream in(side);
  std::stringstream text;
  text << in.rdbuf();
  const std::string json =
      std::regex_replace(text.str(), std::regex(R"("dims":\s*\d+)"), "\"dims\": 999");
  ASSERT_NE(json, text.str()) << "the sidecar records no dims";
  std::ofstream(side) << json;
  const CliRun r = run_casg("motion decode --features " + e + " --skeleton " + kZeggsTake +
                            ".bvh -o " + path("dims.bvh"));
  EXPECT_TRUE(refused(r, side + ": says dims 999"));
  EXPECT_FALSE(fs::exists(path("dims.bvh")));
}

// A new model that fails after its folder was written (here: the cache's audio settings are
// not its config's) and before its first checkpoint leaves no untrained model behind.
TEST_F(HostileOptions, ANewModelThatFailsLeavesNoFolder) {
  casg::train_fixture::write_synthetic_dataset(dir() / "data");
  CliRun r = run_casg("data prepare --data " + path("data") + " --out " + path("cache") +
                      " --val-seconds 0.8 --quiet");
  ASSERT_EQ(r.status, 0) << r.output;
  std::ifstream in(model() + "/config.json");
  std::stringstream text;
  text << in.rdbuf();
  const std::string config =
      std::regex_replace(text.str(), std::regex(R"("fmax":\s*[0-9.]+)"), "\"fmax\": 7000.0");
  ASSERT_NE(config, text.str());
  std::ofstream(path("other.json")) << config;
  r = run_casg("train sem --device cpu --iterations 1 --quiet --cache " + path("cache") +
               " --config " + path("other.json") + " -o " + path("new_model"));
  EXPECT_TRUE(refused(r, "audio settings differ"));
  EXPECT_FALSE(fs::exists(path("new_model")));
}

// ---- The environment ----

TEST_F(HostileOptions, EnvironmentValuesOutsideTheRuleAreRefusedByName) {
  const std::string info = "motion info " + kZeggsTake + ".bvh";
  EXPECT_TRUE(refused(run_casg(info, "CASG_MAX_INPUT_BYTES=-1"), "CASG_MAX_INPUT_BYTES=-1"));
  EXPECT_TRUE(refused(run_casg(info, "CASG_MAX_INPUT_BYTES=1e9"), "CASG_MAX_INPUT_BYTES=1e9"));
  const std::string mel =
      "features mel --device cpu -f " + kSpeechWav + " -o " + path("env_mel.npy");
  EXPECT_TRUE(refused(run_casg(mel, "CASG_THREADS=two"), "CASG_THREADS=two"));
  EXPECT_TRUE(refused(run_casg(mel, "CASG_THREADS=-1"), "CASG_THREADS=-1"));
  EXPECT_TRUE(refused(run_casg("features mel -f " + kSpeechWav + " -o " + path("env_mel.npy"),
                               "CASG_VALIDATE=bogus"),
                      "CASG_VALIDATE=bogus"));
  EXPECT_FALSE(fs::exists(path("env_mel.npy")));
  // CASG_TIMING=0 is off, =1 on: the phase times of generate ("generate: decode 12.3 ms").
  const std::regex phase_time(R"(generate: \S+ +[0-9.]+ ms)");
  const std::string gen =
      "generate --device cpu -m " + model() + " -f " + kSpeechWav + " -o " + path("timed.bvh");
  const CliRun off = run_casg(gen, "CASG_TIMING=0"), on = run_casg(gen, "CASG_TIMING=1");
  ASSERT_EQ(off.status, 0) << off.output;
  ASSERT_EQ(on.status, 0) << on.output;
  EXPECT_FALSE(std::regex_search(off.output, phase_time)) << off.output;
  EXPECT_TRUE(std::regex_search(on.output, phase_time)) << on.output;
}

// ---- --list files ----

TEST_F(HostileOptions, GenerateListLinesAreReadByTheOneListReader) {
  const std::string list = path("list.txt");
  std::ofstream(list, std::ios::binary) << "# a comment\n"
                                        << "\t  # an indented comment\n"
                                        << "\n"
                                        << "\t" << kSpeechWav << " " << path("a.bvh") << "\r\n"
                                        << kSpeechWav << "\t" << path("b.bvh") << "   \n";
  const CliRun r = run_casg("generate --device cpu -m " + model() + " --list " + list);
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_TRUE(fs::exists(path("a.bvh")));
  EXPECT_TRUE(fs::exists(path("b.bvh")));
  for (const fs::directory_entry& f : fs::directory_iterator(dir()))
    EXPECT_EQ(f.path().filename().string().find_first_of("\r\t "), std::string::npos)
        << "'" << f.path().string() << "'";
}

TEST_F(HostileOptions, ListErrorsNameTheListAndTheLine) {
  const std::string list = path("bad_list.txt");
  std::ofstream(list) << "# header\n\n" << path("missing.wav") << " " << path("m.bvh") << "\n";
  EXPECT_TRUE(refused(run_casg("generate --device cpu -m " + model() + " --list " + list),
                      list + ":3: no such file: " + path("missing.wav")));
  EXPECT_TRUE(refused(run_casg("eval --list " + list), list + ":3: no such file: "));
  std::ofstream(list) << kSpeechWav << "\n";
  EXPECT_TRUE(refused(run_casg("generate --device cpu -m " + model() + " --list " + list),
                      list + ":1: expected '<audio> <out.bvh>'"));
  EXPECT_FALSE(fs::exists(path("m.bvh")));
}

}  // namespace
}  // namespace casg::test
