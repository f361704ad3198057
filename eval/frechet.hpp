#pragma once
// The Fréchet distance between the Gaussian fits of two feature sets, the FID/FGD formula:
//   ||mu1 - mu2||^2 + tr S1 + tr S2 - 2 tr sqrt(S1 S2)
// with np.cov's n - 1 covariances. tr sqrt(S1 S2) is taken as the sum of the square roots of the
// eigenvalues of sqrt(S1) S2 sqrt(S1), which has the same spectrum as S1 S2 but is symmetric
// positive semi-definite: it agrees with scipy's sqrtm on well-conditioned sets and stays real
// and finite on rank-deficient ones (fewer samples than dimensions), where sqrtm needs an epsilon
// on the diagonal. Rounding can leave a distance of -1e-15; it is returned as 0.
#include <Eigen/Core>
#include <cstdint>
#include <string>

namespace casg::eval {

struct Gaussian {
  Eigen::VectorXd mean;
  Eigen::MatrixXd cov;
};
// The widest feature set fitted: twice the raw motion features of a 75-joint body (1140 a frame),
// seconds of O(d^3) eigen-solving; [3, 5000] would take minutes and gigabytes.
inline constexpr int64_t kMaxFrechetDims = 2304;
// Rows are samples. Needs 2 rows, at most kMaxFrechetDims columns and finite values; `what` names
// the set in errors.
Gaussian fit_gaussian(const Eigen::MatrixXd& samples, const std::string& what);

double frechet_distance(const Gaussian& a, const Gaussian& b);
double frechet_distance(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b);

}  // namespace casg::eval
