// BEAT2 as published, through the binary: a folder of smplxflame_30 / wave16k / textgrid and
// train_test_split.csv (the bundled real take under several names, with synthetic speech; the
// synthetic body model of tools/make_smplx_fixtures.py standing in for SMPL-X) -> data prepare
// (the layout detected, the split file and --speakers obeyed, bad takes skipped and listed) ->
// train sem -> train gen -> generate as BVH on the SMPL-X skeleton and as BEAT2's npz.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "io/atomic_file.hpp"
#include "io/npz.hpp"
#include "motion/bvh.hpp"
#include "motion/smplx.hpp"
#include "tests/cli_run.hpp"
#include "tests/train/synthetic_data.hpp"

namespace fs = std::filesystem;
using casg::test::CliRun;
using casg::test::run_casg;

namespace {

const fs::path kTake = fs::path(CASG_SOURCE_DIR) / "data/beat2/2_scott_0_1_1.npz";
const fs::path kGrid = fs::path(CASG_SOURCE_DIR) / "data/beat2/2_scott_0_1_1.TextGrid";
const std::string kModel = std::string(CASG_SOURCE_DIR) + "/tests/data/motion/smplx_synthetic.npz";

// The first `seconds` of the bundled take (its poses and trans; betas and rate as they are), as
// BEAT2's npz: data prepare skips a take whose audio and motion lengths disagree.
void write_cut_take(const fs::path& dst, double seconds) {
  const casg::io::NpzFile take(kTake);
  const casg::io::NpyArray rate = take.array("mocap_frame_rate");
  const int64_t frames = int64_t(seconds * rate.data[0]);
  std::vector<casg::io::NpzMember> members;
  for (const char* name : {"poses", "trans", "betas", "mocap_frame_rate"}) {
    casg::io::NpyArray a = take.array(name);
    const bool per_frame = std::string(name) == "poses" || std::string(name) == "trans";
    if (per_frame) {
      a.data.resize(size_t(frames) * size_t(a.shape[1]));
      a.shape[0] = frames;
    }
    members.push_back({name, casg::io::npy_bytes(a.shape, "<f4", 4,
                                                 {reinterpret_cast<const char*>(a.data.data()),
                                                  a.data.size() * sizeof(float)})});
  }
  casg::io::write_npz(dst, members);
}

// root/{smplxflame_30,wave16k,textgrid}: the bundled take's first 6 s as each of `names`, with
// 6 s of speech-like tones each.
void write_beat2_folder(const fs::path& root, const std::vector<std::string>& names) {
  for (const char* d : {"smplxflame_30", "wave16k", "textgrid"}) fs::create_directories(root / d);
  write_cut_take(root / "take.npz", 6.0);
  double freq = 180;
  for (const std::string& n : names) {
    fs::copy_file(root / "take.npz", root / "smplxflame_30" / (n + ".npz"));
    fs::copy_file(kGrid, root / "textgrid" / (n + ".TextGrid"));
    casg::train_fixture::write_synthetic_wav(root / "wave16k" / (n + ".wav"), 6.0, freq += 20);
  }
}

}  // namespace

TEST(Beat2Cli, PrepareTrainGenerate) {
  const fs::path d = fs::temp_directory_path() / ("casg_beat2_cli_" + std::to_string(::getpid()));
  fs::remove_all(d);
  const fs::path data = d / "beat2";
  write_beat2_folder(data, {"2_scott_0_1_1", "2_scott_0_2_2", "2_scott_0_3_3", "4_lawrence_0_1_1",
                            "2_scott_0_9_9"});
  fs::remove(data / "wave16k" / "2_scott_0_9_9.wav");  // a take without its audio
  casg::io::write_file_atomic(
      data / "train_test_split.csv",
      "id,type\n2_scott_0_1_1,train\n2_scott_0_2_2,val\n2_scott_0_3_3,test\n"
      "4_lawrence_0_1_1,train\n2_scott_0_9_9,train\n");
  const auto p = [&](const std::string& rel) { return (d / rel).string(); };

  // Without the body model: one line saying what to give.
  CliRun r = run_casg("data prepare --data " + data.string() + " --out " + p("cache") + " --quiet");
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.output.find("the BEAT2 layout needs --smplx-model"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(d / "cache"));

  r = run_casg("data prepare --data " + data.string() + " --out " + p("cache") + " --smplx-model " +
               kModel + " --speakers 2 --quiet");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("2 take(s)"), std::string::npos) << r.output;  // 1_1 train, 2_2 val
  EXPECT_NE(r.output.find("train_test_split.csv (1 test/additional take(s) left out)"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("2_scott_0_9_9.npz: no "), std::string::npos) << r.output;
  const nlohmann::json idx = nlohmann::json::parse(casg::io::read_file(d / "cache/index.json"));
  int val_takes = 0, train_takes = 0;
  for (const auto& c : idx["clips"]) {
    const std::string src = c["source"];
    EXPECT_EQ(src.find("lawrence"), std::string::npos) << src;  // --speakers 2
    if (c["mirrored"].get<bool>()) continue;
    const bool val = src.find("2_scott_0_2_2") != std::string::npos;
    EXPECT_EQ(c["val_from"].get<int64_t>(), val ? 0 : c["frames"].get<int64_t>()) << src;
    (val ? val_takes : train_takes)++;
  }
  EXPECT_EQ(val_takes, 1);
  EXPECT_EQ(train_takes, 1);
  const casg::motion::Motion sk = casg::motion::read_bvh(d / "cache/skeleton.bvh");
  EXPECT_EQ(sk.skeleton.size(), casg::motion::kSmplxJoints);
  EXPECT_EQ(sk.skeleton.joints[0].name, "pelvis");

  const std::string common =
      " --cache " + p("cache") + " --device cpu --iterations 2 --batch 2 --quiet";
  r = run_casg("train sem --out " + p("model") + common);
  ASSERT_EQ(r.status, 0) << r.output;
  r = run_casg("train gen --model " + p("model") + common + " --window 16 --stride 16");
  ASSERT_EQ(r.status, 0) << r.output;
  const std::string wav = (data / "wave16k" / "2_scott_0_1_1.wav").string();
  r = run_casg("generate --model " + p("model") + " --audio " + wav + " --out " + p("g.bvh") +
               " --audio " + wav + " --out " + p("g.npz") + " --betas-from " + kTake.string() +
               " --device cpu");
  ASSERT_EQ(r.status, 0) << r.output;
  const casg::motion::Motion g = casg::motion::read_bvh(d / "g.bvh");
  EXPECT_EQ(g.frames, 180);
  const casg::io::NpzFile npz(d / "g.npz");
  EXPECT_EQ(npz.array("poses").shape, (std::vector<int64_t>{180, 165}));
  EXPECT_EQ(npz.array("betas").data, casg::motion::read_betas(kTake));
  // The npz is the BVH's motion (whose angles are rounded to 1e-6 degrees).
  const casg::motion::Beat2Arrays a = casg::motion::beat2_arrays(g, "g.bvh");
  const auto poses = npz.array("poses").data;
  for (size_t i = 0; i < poses.size(); ++i) ASSERT_NEAR(poses[i], a.poses[i], 1e-5) << i;

  // Without the body shape, or from a model not on SMPL-X: refused before any work.
  r = run_casg("generate --model " + p("model") + " --audio " + wav + " --out " + p("h.npz") +
               " --device cpu");
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.output.find("an .npz output needs --betas-from"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(d / "h.npz"));
  // --speakers names BEAT's and BEAT2's speakers; the pairs layout has none.
  casg::train_fixture::write_synthetic_dataset(d / "pairs");
  r = run_casg("data prepare --data " + p("pairs") + " --out " + p("c2") + " --speakers 2 --quiet");
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.output.find("--speakers: only the beat and beat2 layouts"), std::string::npos)
      << r.output;
  fs::remove_all(d);
}
