// Rotation conversions against an independent construction (Eigen's AngleAxis products).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "motion/rotations.hpp"

using namespace casg::motion;

namespace {
const EulerOrder kOrders[] = {EulerOrder::XYZ, EulerOrder::XZY, EulerOrder::YXZ,
                              EulerOrder::YZX, EulerOrder::ZXY, EulerOrder::ZYX};

Eigen::Matrix3d eigen_euler(const glm::dvec3& deg, EulerOrder order) {
  const auto ax = euler_axes(order);
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  for (int n = 0; n < 3; ++n)
    r = r *
        Eigen::AngleAxisd(deg[n] * M_PI / 180.0, Eigen::Vector3d::Unit(ax[n])).toRotationMatrix();
  return r;
}

double max_diff(const glm::dmat3& m, const Eigen::Matrix3d& e) {
  double d = 0;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) d = std::max(d, std::abs(m[c][r] - e(r, c)));
  return d;
}

double max_diff(const glm::dmat3& a, const glm::dmat3& b) {
  double d = 0;
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r) d = std::max(d, std::abs(a[c][r] - b[c][r]));
  return d;
}

glm::dquat random_quat(std::mt19937& rng) {
  std::normal_distribution<double> n;
  return glm::normalize(glm::dquat(n(rng), n(rng), n(rng), n(rng)));
}
}  // namespace

TEST(MotionRotations, EachEulerOrderMatchesAxisProducts) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> angle(-180, 180);
  for (EulerOrder order : kOrders) {
    for (int trial = 0; trial < 200; ++trial) {
      const glm::dvec3 deg(angle(rng), angle(rng) / 2, angle(rng));
      const Eigen::Matrix3d want = eigen_euler(deg, order);
      EXPECT_LT(max_diff(euler_to_matrix(deg, order), want), 1e-12) << euler_order_name(order);
      EXPECT_LT(max_diff(quat_to_matrix(euler_to_quat(deg, order)), want), 1e-12);
      // Back to angles: the middle angle is in [-90, 90] so these come back unchanged.
      const glm::dvec3 back = matrix_to_euler(euler_to_matrix(deg, order), order);
      for (int n = 0; n < 3; ++n) EXPECT_NEAR(back[n], deg[n], 1e-9) << euler_order_name(order);
    }
  }
}

TEST(MotionRotations, EulerOfAnyRotationReproducesIt) {
  std::mt19937 rng(2);
  for (EulerOrder order : kOrders) {
    for (int trial = 0; trial < 200; ++trial) {
      const glm::dquat q = random_quat(rng);
      const glm::dvec3 e = quat_to_euler(q, order);
      EXPECT_LE(std::abs(e[1]), 90.0 + 1e-9);
      EXPECT_LT(max_diff(euler_to_matrix(e, order), quat_to_matrix(q)), 1e-10);
    }
    // Gimbal lock: the middle angle at +-90 degrees.
    for (double mid : {90.0, -90.0}) {
      const glm::dvec3 deg(30, mid, -50);
      const glm::dmat3 m = euler_to_matrix(deg, order);
      EXPECT_LT(max_diff(euler_to_matrix(matrix_to_euler(m, order), order), m), 1e-7)
          << euler_order_name(order) << " " << mid;
    }
  }
}

TEST(MotionRotations, KnownBvhConvention) {
  // ZYX with Z = 90: x -> y; R = Rz * Ry * Rx means X is applied to a vector first.
  const glm::dmat3 m = euler_to_matrix({90, 0, 0}, EulerOrder::ZYX);
  const glm::dvec3 v = m * glm::dvec3(1, 0, 0);
  EXPECT_NEAR(v.y, 1.0, 1e-12);
  const glm::dmat3 m2 = euler_to_matrix({90, 0, 90}, EulerOrder::ZYX);  // Rz(90) Rx(90)
  const glm::dvec3 w = m2 * glm::dvec3(0, 1, 0);                        // Rx: y -> z, Rz keeps z
  EXPECT_NEAR(w.z, 1.0, 1e-12);
}

TEST(MotionRotations, TwoAxisRoundTripAndReorthonormalisation) {
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 0.05);
  for (int trial = 0; trial < 500; ++trial) {
    const glm::dquat q = random_quat(rng);
    double six[6];
    quat_to_two_axis(q, six);
    const glm::dquat back = two_axis_to_quat(six);
    EXPECT_GT(std::abs(glm::dot(q, back)), 1 - 1e-12);
    // Perturbed 6D still gives an orthonormal, right-handed matrix.
    for (double& s : six) s += noise(rng);
    const glm::dmat3 m = two_axis_to_matrix(six);
    EXPECT_LT(max_diff(glm::transpose(m) * m, glm::dmat3(1.0)), 1e-12);
    EXPECT_NEAR(glm::determinant(m), 1.0, 1e-12);
  }
}

TEST(MotionRotations, LogExpMaps) {
  std::mt19937 rng(4);
  for (int trial = 0; trial < 500; ++trial) {
    const glm::dquat q = random_quat(rng);
    const glm::dquat back = quat_exp(quat_log(q));
    EXPECT_GT(std::abs(glm::dot(q, back)), 1 - 1e-12);
  }
  const glm::dvec3 axis = glm::normalize(glm::dvec3(1, 2, 3));
  const glm::dvec3 l = quat_log(glm::angleAxis(2.5, axis));
  EXPECT_NEAR(glm::length(l - axis * 2.5), 0.0, 1e-12);
  // q and -q are the same rotation: the log takes the short way.
  EXPECT_NEAR(glm::length(quat_log(-glm::angleAxis(0.3, axis)) - axis * 0.3), 0.0, 1e-12);
  EXPECT_NEAR(glm::length(quat_log(glm::dquat(1, 0, 0, 0))), 0.0, 1e-15);
}

TEST(MotionRotations, YawFromDirection) {
  const glm::dquat q = yaw_from_direction({1, 5, 0});  // +X, height ignored
  const glm::dvec3 z = q * glm::dvec3(0, 0, 1);
  EXPECT_NEAR(z.x, 1.0, 1e-12);
  EXPECT_NEAR(z.y, 0.0, 1e-12);
}
