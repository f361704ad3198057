// Kinetic features and motion statistics on motions whose values are known by construction.
#include <gtest/gtest.h>

#include "core/error.hpp"
#include "eval/kinetic.hpp"
#include "eval/motion_stats.hpp"

using namespace casg::eval;

namespace {

// Joint 0 (the root) still at the origin; joint 1 at (x0 + vx t, y, 0) metres... in cm.
Track two_joints(int frames, double vx_cm_per_frame, double y_cm) {
  Track t;
  t.fps = 30;
  t.frames = frames;
  t.joints = 2;
  for (int f = 0; f < frames; ++f) {
    t.xyz.push_back({0, 0, 0});
    t.xyz.push_back({vx_cm_per_frame * f, y_cm, 0});
  }
  return t;
}

}  // namespace

TEST(Kinetic, ConstantHorizontalVelocity) {
  // 1 cm a frame at 30 fps = 0.3 m/s: horizontal energy 0.09, vertical 0.
  const Track t = two_joints(40, 1.0, 0.0);
  const std::vector<double> f = kinetic_features(t, {1}, 0, 40, 0.01);
  EXPECT_NEAR(f[0], 0.09, 1e-12);
  EXPECT_NEAR(f[1], 0.0, 1e-15);
}

TEST(Kinetic, ExpenditureKeepsBailandosPrecedenceSlip) {
  // A still joint 0.1 m above the root: upstream's v1 = p[t] - p[t-1] / ft is
  // 0.1 - 0.1 * 30, so the "acceleration" is (0 - v1) / ft = 0.1 * 29 * 30 = 87 at every frame.
  const Track t = two_joints(20, 0.0, 10.0);
  const std::vector<double> f = kinetic_features(t, {1}, 0, 20, 0.01);
  EXPECT_NEAR(f[0], 0.0, 1e-15);
  EXPECT_NEAR(f[2], 87.0, 1e-9);
  // The same joint at the root: nothing moves and nothing is counted.
  EXPECT_NEAR(kinetic_features(t, {0}, 0, 20, 0.01)[2], 0.0, 1e-15);
}

TEST(Kinetic, WindowsAndNormalisation) {
  const Track t = two_joints(100, 1.0, 0.0);
  const Eigen::MatrixXd w = kinetic_windows(t, {0, 1}, 30, 10, 0.01);
  EXPECT_EQ(w.rows(), 8);  // starts 0, 10, ..., 70
  EXPECT_EQ(w.cols(), 6);
  Eigen::MatrixXd ref(3, 1), gen(2, 1);
  ref << 1, 2, 3;
  gen << 2, 4;
  normalize_by_reference(ref, gen);
  const double sd = std::sqrt(2.0 / 3.0);  // population std of the reference
  EXPECT_NEAR(ref(0, 0), -1 / (sd + 1e-10), 1e-9);
  EXPECT_NEAR(gen(1, 0), 2 / (sd + 1e-10), 1e-9);
  Eigen::MatrixXd pts(3, 1);
  pts << 0, 1, 3;
  EXPECT_NEAR(mean_pairwise_distance(pts), (1 + 3 + 2) / 3.0, 1e-15);
  EXPECT_THROW(kinetic_windows(t, {1}, 101, 10, 0.01), casg::Error);
}

TEST(MotionStats, SpeedJerkDriftFrozen) {
  Track t = two_joints(31, 2.0, 0.0);
  MotionStats s = motion_stats(t, {1}, 1.0);
  EXPECT_NEAR(s.speed, 60.0, 1e-9);  // 2 cm a frame at 30 fps
  EXPECT_NEAR(s.jerk, 0.0, 1e-6);
  EXPECT_NEAR(s.root_drift, 0.0, 1e-15);
  EXPECT_EQ(s.frozen, 0.0);
  // The root walks 3 m along z; the joint rests (0.5 cm steps count as frozen).
  for (int f = 0; f < t.frames; ++f) {
    t.xyz[size_t(2 * f)] = {0, 0, 10.0 * f};
    t.xyz[size_t(2 * f + 1)] = {0.5 * f, 0, 10.0 * f};
  }
  s = motion_stats(t, {1}, 1.0);
  EXPECT_NEAR(s.root_drift, 3.0, 1e-12);
  EXPECT_EQ(s.frozen, 0.0);  // the joint itself moves 10 cm a frame
  for (int f = 0; f < t.frames; ++f) t.xyz[size_t(2 * f + 1)] = {0.5 * f, 0, 0};
  EXPECT_EQ(motion_stats(t, {1}, 1.0).frozen, 1.0);
  EXPECT_NEAR(motion_stats(t, {1}, 1.0).frozen_longest, 1.0, 1e-12);  // 30 frozen steps at 30 fps
  // Frozen stretches of 4 and 9 steps: the longest is 9 / 30 s.
  for (int f = 0; f < t.frames; ++f) {
    const bool moving = f < 5 || (f >= 9 && f < 15) || f >= 24;
    t.xyz[size_t(2 * f + 1)] = {moving ? 10.0 * f : t.xyz[size_t(2 * f - 1)].x, 0, 0};
  }
  s = motion_stats(t, {1}, 1.0);
  EXPECT_NEAR(s.frozen_longest, 9.0 / 30.0, 1e-12);
  // Jerk of a cubic x = t^3 cm (frames): the third difference is 6 cm, so 6 * 30^3 cm/s^3.
  for (int f = 0; f < t.frames; ++f) t.xyz[size_t(2 * f + 1)] = {double(f) * f * f, 0, 0};
  EXPECT_NEAR(motion_stats(t, {1}, 1.0).jerk, 6.0 * 27000, 1e-6);
}

// A smooth sine whose every 8th frame restarts a canned piece jumps at the boundaries; the plain
// sine has no trace of them (ratio 1 up to the sine's own curvature). The phase follows `first`.
TEST(MotionStats, BoundaryAccelerationRatio) {
  Track smooth = two_joints(96, 0.0, 0.0), canned = smooth;
  for (int f = 0; f < 96; ++f) {
    smooth.xyz[size_t(2 * f + 1)] = {10.0 * std::sin(0.05 * f), 0, 0};
    canned.xyz[size_t(2 * f + 1)] = {10.0 * std::sin(0.05 * (f % 8)), 0, 0};
  }
  EXPECT_NEAR(boundary_acceleration_ratio(smooth, {1}, 8, 0), 1.0, 0.1);
  const double jumps = boundary_acceleration_ratio(canned, {1}, 8, 0);
  EXPECT_GT(jumps, 10.0);
  EXPECT_LT(boundary_acceleration_ratio(canned, {1}, 8, 4), 0.5);  // the jumps now fall elsewhere
  EXPECT_THROW(boundary_acceleration_ratio(smooth, {1}, 64, 0), casg::Error);
}
