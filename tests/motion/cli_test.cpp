// The casg binary: motion info / encode / decode through files, and one-line errors.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "io/atomic_file.hpp"
#include "io/npy.hpp"
#include "motion/kinematics.hpp"
#include "tests/cli_run.hpp"

using namespace casg::motion;
namespace fs = std::filesystem;

namespace {
const std::string kSample = std::string(CASG_SOURCE_DIR) + "/data/zeggs/067_Speech_2_x_1_0.bvh";

using casg::test::CliRun;
CliRun run(const std::string& args) { return casg::test::run_casg(args); }

class MotionCli : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(CASG_BINARY)) FAIL() << "casg binary not built: " << CASG_BINARY;
    if (!fs::exists(kSample)) FAIL() << "sample not found";
    dir_ = fs::temp_directory_path() / ("casg_cli_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (!dir_.empty()) fs::remove_all(dir_);
  }
  fs::path dir_;
};
}  // namespace

TEST_F(MotionCli, Info) {
  const CliRun r = run("motion info " + kSample);
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("joints    75"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("channels  228"), std::string::npos);
  EXPECT_NE(r.output.find("frames    2065"), std::string::npos);
  EXPECT_NE(r.output.find("fps       30"), std::string::npos);
  EXPECT_NE(r.output.find("duration  68.833 s"), std::string::npos);
}

TEST_F(MotionCli, EncodeDecodeRoundTripThroughFiles) {
  const fs::path npy = dir_ / "f.npy", out = dir_ / "back.bvh";
  CliRun r = run("motion encode --bvh " + kSample + " --fps 30 --out " + npy.string());
  ASSERT_EQ(r.status, 0) << r.output;
  const auto a = casg::io::read_npy(npy);
  EXPECT_EQ(a.shape, (std::vector<int64_t>{2065, 1131}));
  EXPECT_TRUE(fs::exists(dir_ / "f.json"));
  r = run("motion decode --features " + npy.string() + " --skeleton " + kSample + " --out " +
          out.string());
  ASSERT_EQ(r.status, 0) << r.output;
  const Motion m = read_bvh(kSample), back = read_bvh(out);
  ASSERT_EQ(back.frames, m.frames);
  EXPECT_EQ(back.skeleton.joints[5].channels, m.skeleton.joints[5].channels);
  const auto pa = world_positions(m), pb = world_positions(back);
  double worst = 0;
  for (size_t i = 0; i < pa.size(); ++i) worst = std::max(worst, glm::length(pa[i] - pb[i]));
  EXPECT_LT(worst, 0.05);  // float32 features on disk, 6-decimal BVH
  // A sidecar with fewer joint names than joints is one line (it used to read past the list).
  const std::string side = casg::io::read_file(dir_ / "f.json");
  nlohmann::json j = nlohmann::json::parse(side);
  j["joint_names"].erase(j["joint_names"].size() - 1);
  casg::io::write_file_atomic(dir_ / "f.json", j.dump());
  r = run("motion decode --features " + npy.string() + " --skeleton " + kSample + " --out " +
          (dir_ / "x.bvh").string());
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find("f.json: 74 joint names for 75 joints"), std::string::npos) << r.output;
  // A float where the joint count belongs: refused by type (nlohmann's cast of 1e90 to int is
  // undefined behaviour).
  j = nlohmann::json::parse(side);
  j["joints"] = 1e90;
  casg::io::write_file_atomic(dir_ / "f.json", j.dump());
  r = run("motion decode --features " + npy.string() + " --skeleton " + kSample + " --out " +
          (dir_ / "x.bvh").string());
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find("f.json: joints must be an integer, got 1e+90"), std::string::npos)
      << r.output;
}

TEST_F(MotionCli, EncodeResamplesAndPredictionLayout) {
  const fs::path npy = dir_ / "p.npy";
  const CliRun r =
      run("motion encode --bvh " + kSample + " --fps 20 --layout prediction --out " + npy.string());
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(casg::io::read_npy(npy).shape, (std::vector<int64_t>{1377, 1140}));
}

TEST_F(MotionCli, ErrorsAreOneLineWithFileAndLine) {
  const std::string bad = std::string(CASG_TEST_DATA) + "/bvh/non_numeric.bvh";
  CliRun r = run("motion info " + bad);
  EXPECT_NE(r.status, 0);
  EXPECT_EQ(r.output, "casg: error: " + bad + ":20: frame 1: 'abc' is not a number\n");
  // Features for another skeleton.
  const fs::path npy = dir_ / "f.npy";
  ASSERT_EQ(run("motion encode --bvh " + kSample + " --out " + npy.string()).status, 0);
  r = run("motion decode --features " + npy.string() + " --skeleton " +
          std::string(CASG_TEST_DATA) + "/bvh/good.bvh --out " + (dir_ / "x.bvh").string());
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.output.find("features are for 75 joints, the skeleton has 2"), std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(dir_ / "x.bvh"));
}

TEST_F(MotionCli, RenderContactSheet) {
  const fs::path png = dir_ / "sheet.png";
  const CliRun r =
      run("render --bvh " + kSample + " --out " + png.string() + " --width 640 --height 360");
  ASSERT_EQ(r.status, 0) << r.output;
  std::ifstream in(png, std::ios::binary);
  char magic[4] = {};
  in.read(magic, 4);
  EXPECT_EQ(std::string(magic + 1, 3), "PNG");
}

TEST_F(MotionCli, ConvertWritesAGlbAndRefusesOtherFormats) {
  const fs::path out = dir_ / "take.glb";
  const CliRun r = run("convert --bvh " + kSample + " --to glb --out " + out.string());
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("75 joints"), std::string::npos) << r.output;
  std::ifstream f(out, std::ios::binary);
  char magic[4] = {};
  f.read(magic, 4);
  EXPECT_EQ(std::string(magic, 4), "glTF");  // the glTF 2 binary header

  const CliRun fbx =
      run("convert --bvh " + kSample + " --to fbx --out " + (dir_ / "x.fbx").string());
  EXPECT_NE(fbx.status, 0);
  EXPECT_NE(fbx.output.find("--to 'fbx'"), std::string::npos) << fbx.output;
  EXPECT_FALSE(fs::exists(dir_ / "x.fbx"));
  const CliRun unit =
      run("convert --bvh " + kSample + " --unit inch --out " + (dir_ / "y.glb").string());
  EXPECT_NE(unit.status, 0);
  EXPECT_NE(unit.output.find("--unit 'inch'"), std::string::npos) << unit.output;
}
