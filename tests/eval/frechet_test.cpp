// The Fréchet distance on closed-form cases and on rank-deficient sets.
#include <gtest/gtest.h>

#include <random>

#include "core/error.hpp"
#include "eval/frechet.hpp"

using namespace casg::eval;

namespace {

Eigen::MatrixXd gaussian_samples(int n, int d, double scale, double shift, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g;
  Eigen::MatrixXd x(n, d);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < d; ++j) x(i, j) = shift + scale * g(rng);
  return x;
}

}  // namespace

TEST(Frechet, OneDimensionalClosedForm) {
  // Two points +-s around mu: sample mean mu, variance (n - 1) 2 s^2 / 1.
  Eigen::MatrixXd a(2, 1), b(2, 1);
  a << 1 - 1, 1 + 1;  // mu 1, var 2
  b << 4 - 3, 4 + 3;  // mu 4, var 18
  // (mu1 - mu2)^2 + (sigma1 - sigma2)^2 = 9 + (sqrt 2 - sqrt 18)^2 = 9 + 8
  EXPECT_NEAR(frechet_distance(a, b), 17.0, 1e-12);
}

TEST(Frechet, DiagonalCovariancesAndSymmetry) {
  const Eigen::MatrixXd a = gaussian_samples(400, 5, 1.0, 0.0, 1),
                        b = gaussian_samples(300, 5, 2.0, 0.5, 2);
  const Gaussian ga = fit_gaussian(a, "a"), gb = fit_gaussian(b, "b");
  EXPECT_NEAR(frechet_distance(ga, gb), frechet_distance(gb, ga), 1e-9);
  Gaussian da{Eigen::VectorXd::Zero(3), Eigen::Vector3d(1, 4, 9).asDiagonal()};
  Gaussian db{Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(4, 4, 1).asDiagonal()};
  // 1 + (1-2)^2 + 0 + (3-1)^2
  EXPECT_NEAR(frechet_distance(da, db), 6.0, 1e-12);
  EXPECT_NEAR(frechet_distance(a, a), 0.0, 1e-9);
}

TEST(Frechet, RankDeficientSetsStayFiniteAndNonNegative) {
  for (int n : {2, 3, 5}) {
    const Eigen::MatrixXd a = gaussian_samples(n, 16, 1.0, 0.0, uint64_t(n)),
                          b = gaussian_samples(n + 2, 16, 1.0, 0.1, 9);
    const double d = frechet_distance(a, b);
    EXPECT_TRUE(std::isfinite(d));
    EXPECT_GE(d, 0.0);
    EXPECT_NEAR(frechet_distance(a, a), 0.0, 1e-9);
  }
}

TEST(Frechet, RefusesBadSets) {
  EXPECT_THROW(fit_gaussian(Eigen::MatrixXd::Zero(1, 3), "one row"), casg::Error);
  Eigen::MatrixXd nan = Eigen::MatrixXd::Zero(3, 2);
  nan(1, 1) = std::nan("");
  EXPECT_THROW(fit_gaussian(nan, "nan"), casg::Error);
  EXPECT_THROW(frechet_distance(Eigen::MatrixXd::Zero(3, 2), Eigen::MatrixXd::Zero(3, 3)),
               casg::Error);
}

// [3, 5000] used to run for minutes and grow past 600 MB (O(d^3)): refused at once, naming the
// set and the bound; the bound itself is accepted.
TEST(Frechet, RefusesMoreDimensionsThanTheBound) {
  const std::string msg = [] {
    try {
      fit_gaussian(Eigen::MatrixXd::Zero(3, kMaxFrechetDims + 1), "wide.npy");
    } catch (const casg::Error& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  }();
  EXPECT_EQ(msg.rfind("wide.npy: " + std::to_string(kMaxFrechetDims + 1) +
                          " feature dimensions; the Fréchet distance takes at most " +
                          std::to_string(kMaxFrechetDims),
                      0),
            0u)
      << msg;
  EXPECT_EQ(fit_gaussian(Eigen::MatrixXd::Zero(2, kMaxFrechetDims), "w").mean.size(),
            kMaxFrechetDims);
}
