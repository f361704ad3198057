// motion/smplx: the shaped SMPL-X skeleton and a BEAT2 take against smplx's own lbs.py
// (tools/make_smplx_fixtures.py: a synthetic body model of the real key names, the real BEAT2
// take bundled in data/beat2), the BVH the take becomes, and the errors of bad files.
#include "motion/smplx.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "core/error.hpp"
#include "io/atomic_file.hpp"
#include "io/npz.hpp"
#include "motion/kinematics.hpp"
#include "tests/error_of.hpp"

using casg::test::error_of;

namespace casg::motion {
namespace {

namespace fs = std::filesystem;
const fs::path kTake = fs::path(CASG_SOURCE_DIR) / "data/beat2/2_scott_0_1_1.npz";
const fs::path kModel = fs::path(CASG_SOURCE_DIR) / "tests/data/motion/smplx_synthetic.npz";

nlohmann::json golden() {
  return nlohmann::json::parse(
      io::read_file(fs::path(CASG_SOURCE_DIR) / "tests/data/motion/smplx_golden.json"));
}

TEST(Smplx, TakeMatchesSmplxLbs) {
  const SmplxModel model(kModel);
  const nlohmann::json g = golden();
  const Motion m = read_beat2_take(kTake, model);
  EXPECT_EQ(m.frames, 1906);
  EXPECT_DOUBLE_EQ(m.fps(), 30.0);
  ASSERT_EQ(m.skeleton.size(), kSmplxJoints);
  std::vector<int> at(kSmplxJoints);  // model joint -> skeleton joint, by name
  for (int j = 0; j < kSmplxJoints; ++j)
    at[size_t(j)] = m.skeleton.find(kSmplxJointNames[size_t(j)]);
  // The rest pose: the root's offset is the shaped pelvis, every other the bone to its parent.
  for (int j = 0; j < kSmplxJoints; ++j) {
    const Joint& joint = m.skeleton.joints[size_t(at[size_t(j)])];
    const auto& r = g["rest_joints"][size_t(j)];
    glm::dvec3 want(r[0].get<double>(), r[1].get<double>(), r[2].get<double>());
    if (joint.parent >= 0) {
      const int p = model.parents()[size_t(j)];
      const auto& rp = g["rest_joints"][size_t(p)];
      want -= glm::dvec3(rp[0].get<double>(), rp[1].get<double>(), rp[2].get<double>());
      EXPECT_EQ(joint.parent, at[size_t(p)]) << joint.name;
    }
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(joint.offset[c], 100 * want[c], 1e-4) << joint.name;
  }
  // Posed: every joint of the first frames, in centimetres, against lbs.py's metres x 100.
  const std::vector<glm::dvec3> world = world_positions(m);
  const int frames = g["frames"].get<int>();
  double worst = 0;
  for (int f = 0; f < frames; ++f)
    for (int j = 0; j < kSmplxJoints; ++j) {
      const auto& w = g["world_joints"][size_t(f)][size_t(j)];
      const glm::dvec3 got = world[size_t(f) * kSmplxJoints + size_t(at[size_t(j)])];
      for (int c = 0; c < 3; ++c)
        worst = std::max(worst, std::abs(got[c] - 100 * w[c].get<double>()));
    }
  EXPECT_LT(worst, 1e-4) << "cm";
}

TEST(Smplx, SkeletonIsDepthFirstAndSurvivesItsBvh) {
  const SmplxModel model(kModel);
  Motion m = read_beat2_take(kTake, model);
  for (int j = 1; j < m.skeleton.size(); ++j) EXPECT_LT(m.skeleton.joints[size_t(j)].parent, j);
  EXPECT_EQ(m.skeleton.joints[0].name, "pelvis");
  EXPECT_TRUE(m.skeleton.joints[0].has_position());
  EXPECT_FALSE(m.skeleton.joints[1].has_position());
  EXPECT_EQ(m.skeleton.channel_count, 3 + 3 * kSmplxJoints);
  m.frames = 30;
  m.values.resize(size_t(30 * m.skeleton.channel_count));
  const Motion back = parse_bvh(format_bvh(m), "smplx.bvh");
  ASSERT_EQ(back.skeleton.size(), kSmplxJoints);
  for (int j = 0; j < kSmplxJoints; ++j) {
    EXPECT_EQ(back.skeleton.joints[size_t(j)].name, m.skeleton.joints[size_t(j)].name);
    EXPECT_EQ(back.skeleton.joints[size_t(j)].parent, m.skeleton.joints[size_t(j)].parent);
  }
  EXPECT_EQ(back.values, m.values);
}

TEST(Smplx, BadFilesNameTheFileAndWhatIsWrong) {
  EXPECT_EQ(error_of([] { SmplxModel{kTake}; }),
            kTake.string() + ": array 'v_template' is missing");
  const SmplxModel model(kModel);
  EXPECT_EQ(error_of([&] { read_beat2_take(kModel, model); }),
            kModel.string() + ": array 'poses' is missing");
}

}  // namespace
}  // namespace casg::motion

namespace casg::motion {
namespace {

// The take -> BEAT2's npz -> the take again: the same rotations (axis-angle the short way round,
// so compared as rotations), root path and body shape, and the members EMAGE's loader reads.
TEST(Smplx, Beat2NpzRoundTrip) {
  const SmplxModel model(kModel);
  const Motion m = read_beat2_take(kTake, model);
  const fs::path out =
      fs::temp_directory_path() / ("smplx_rt_" + std::to_string(::getpid()) + ".npz");
  write_beat2_npz(out, m, read_betas(kTake));
  const io::NpzFile back(out), orig(kTake);
  for (const char* n :
       {"poses", "trans", "betas", "expressions", "mocap_frame_rate", "model", "gender"})
    EXPECT_TRUE(back.has(n)) << n;
  EXPECT_EQ(back.array("mocap_frame_rate").data, std::vector<float>{30.0f});
  EXPECT_EQ(back.array("expressions").shape, (std::vector<int64_t>{1906, 100}));
  EXPECT_EQ(back.array("betas").data, orig.array("betas").data);
  const auto p0 = orig.array("poses").data, p1 = back.array("poses").data;
  ASSERT_EQ(p0.size(), p1.size());
  double worst = 0;
  for (size_t i = 0; i < p0.size(); i += 3) {
    const glm::dquat a = quat_exp(glm::dvec3(p0[i], p0[i + 1], p0[i + 2]));
    const glm::dquat b = quat_exp(glm::dvec3(p1[i], p1[i + 1], p1[i + 2]));
    worst = std::max(worst, 1.0 - std::abs(glm::dot(a, b)));
  }
  EXPECT_LT(worst, 1e-10);
  const auto t0 = orig.array("trans").data, t1 = back.array("trans").data;
  ASSERT_EQ(t0.size(), t1.size());
  for (size_t i = 0; i < t0.size(); ++i) ASSERT_NEAR(t0[i], t1[i], 1e-6) << i;
  const Motion again = read_beat2_take(out, model);
  const auto w0 = world_positions(m), w1 = world_positions(again);
  for (size_t i = 0; i < w0.size(); ++i) ASSERT_LT(glm::length(w0[i] - w1[i]), 1e-3) << i;  // cm
  std::error_code ec;
  fs::remove(out, ec);
}

}  // namespace
}  // namespace casg::motion
