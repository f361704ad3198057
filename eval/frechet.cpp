#include "eval/frechet.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "core/error.hpp"

namespace casg::eval {

Gaussian fit_gaussian(const Eigen::MatrixXd& samples, const std::string& what) {
  check(samples.rows() >= 2,
        what + ": need at least 2 feature rows, got " + std::to_string(samples.rows()));
  check(samples.cols() <= kMaxFrechetDims, [&] {
    return what + ": " + std::to_string(samples.cols()) +
           " feature dimensions; the Fréchet distance takes at most " +
           std::to_string(kMaxFrechetDims) +
           " (its cost grows as d^3: embed the features first, e.g. with eval's extractor)";
  });
  check(samples.allFinite(), what + ": features are not finite (NaN or inf)");
  Gaussian g;
  g.mean = samples.colwise().mean().transpose();
  const Eigen::MatrixXd centred = samples.rowwise() - g.mean.transpose();
  g.cov = centred.transpose() * centred / double(samples.rows() - 1);
  return g;
}

namespace {

Eigen::MatrixXd psd_sqrt(const Eigen::MatrixXd& s) {
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(s);
  const Eigen::VectorXd root = eig.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  return eig.eigenvectors() * root.asDiagonal() * eig.eigenvectors().transpose();
}

}  // namespace

double frechet_distance(const Gaussian& a, const Gaussian& b) {
  check(a.mean.size() == b.mean.size(), "Fréchet distance: feature widths differ (" +
                                            std::to_string(a.mean.size()) + " vs " +
                                            std::to_string(b.mean.size()) + ")");
  const Eigen::MatrixXd ra = psd_sqrt(a.cov);
  Eigen::MatrixXd m = ra * b.cov * ra;
  m = 0.5 * (m + m.transpose());
  const Eigen::VectorXd lambda =
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(m, Eigen::EigenvaluesOnly).eigenvalues();
  const double tr_covmean = lambda.cwiseMax(0.0).cwiseSqrt().sum();
  const double d = (a.mean - b.mean).squaredNorm() + a.cov.trace() + b.cov.trace() - 2 * tr_covmean;
  return std::max(0.0, d);
}

double frechet_distance(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return frechet_distance(fit_gaussian(a, "first set"), fit_gaussian(b, "second set"));
}

}  // namespace casg::eval
