// The mixture-density head through the binary: train gen --head mdn rewrites the model's head,
// generate samples it by --seed and --temperature, quantize keeps it, and the options' bad values
// are refused with one line naming them.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>

#include "motion/bvh.hpp"
#include "tests/cli_run.hpp"
#include "tests/train/synthetic_data.hpp"

namespace fs = std::filesystem;
using casg::test::CliRun;
using casg::test::run_casg;

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

}  // namespace

TEST(MdnCli, TrainGenerateQuantizeAndRefusals) {
  const fs::path d = fs::temp_directory_path() / ("casg_mdn_cli_" + std::to_string(::getpid()));
  fs::remove_all(d);
  casg::train_fixture::write_synthetic_dataset(d / "data");
  auto p = [&](const std::string& name) { return (d / name).string(); };
  CliRun r = run_casg("data prepare --data " + p("data") + " --out " + p("cache") +
                      " --val-seconds 0.8 --quiet");
  ASSERT_EQ(r.status, 0) << r.output;
  const std::string common =
      " --cache " + p("cache") + " --device cpu --iterations 3 --batch 4 --quiet";
  r = run_casg("train sem --out " + p("model") + common);
  ASSERT_EQ(r.status, 0) << r.output;

  r = run_casg("train gen --model " + p("model") + common + " --window 16 --head gan");
  EXPECT_NE(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("--head"), std::string::npos) << r.output;
  r = run_casg("train gen --model " + p("model") + common + " --window 16 --mixtures 0");
  EXPECT_NE(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("--mixtures"), std::string::npos) << r.output;

  r = run_casg("train gen --model " + p("model") + common + " --window 16 --head mdn --mixtures 2");
  ASSERT_EQ(r.status, 0) << r.output;
  const auto cfg = nlohmann::json::parse(std::ifstream(d / "model/config.json"));
  EXPECT_EQ(cfg["generator"]["head"], "mdn");
  EXPECT_EQ(cfg["generator"]["mixtures"], 2);

  const std::string gen =
      "generate --model " + p("model") + " --audio " + p("data/spk1/a.wav") + " --device cpu";
  for (const auto& [out, flags] :
       std::vector<std::pair<std::string, std::string>>{{"s1.bvh", " --seed 1 --temperature 1"},
                                                        {"s1b.bvh", " --seed 1 --temperature 1"},
                                                        {"s2.bvh", " --seed 2 --temperature 1"},
                                                        {"t0.bvh", " --seed 1"},
                                                        {"t0b.bvh", " --seed 2"}}) {
    r = run_casg(gen + " --out " + p(out) + flags);
    ASSERT_EQ(r.status, 0) << out << ": " << r.output;
    EXPECT_EQ(casg::motion::read_bvh(d / out).frames, 90);
  }
  EXPECT_EQ(slurp(d / "s1.bvh"), slurp(d / "s1b.bvh"));
  EXPECT_NE(slurp(d / "s1.bvh"), slurp(d / "s2.bvh"));
  EXPECT_EQ(slurp(d / "t0.bvh"), slurp(d / "t0b.bvh")) << "temperature 0 draws nothing";

  r = run_casg(gen + " --out " + p("bad.bvh") + " --temperature 11");
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.output.find("--temperature"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(d / "bad.bvh"));

  // A quantised mdn model reports its one-step error and generates.
  r = run_casg("quantize --model " + p("model") + " --to q8 --out " + p("model-q8"));
  ASSERT_EQ(r.status, 0) << r.output;
  r = run_casg("generate --model " + p("model-q8") + " --audio " + p("data/spk1/a.wav") +
               " --out " + p("q.bvh") + " --device cpu --seed 1 --temperature 1");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(casg::motion::read_bvh(d / "q.bvh").frames, 90);
  fs::remove_all(d);
}
