#include "eval/kinetic.hpp"

#include <cmath>

#include "core/error.hpp"

namespace casg::eval {

namespace {

constexpr int kSlidingWindow = 2;

// The three features of one joint over positions p[0..n) (metres, relative to the root).
void joint_features(const std::vector<glm::dvec3>& p, double ft, double out[3]) {
  const int n = int(p.size());
  double horizontal = 0, vertical = 0, expenditure = 0;
  for (int i = 1; i < n; ++i) {
    glm::dvec3 v(0.0), a(0.0);
    int vn = 0, an = 0;
    for (int j = -kSlidingWindow; j <= kSlidingWindow; ++j) {
      const int k = i + j;
      if (k - 1 >= 0 && k < n) {  // calc_average_velocity_*
        v += p[size_t(k)] - p[size_t(k - 1)];
        ++vn;
      }
      if (k - 1 >= 0 && k + 1 < n) {  // calc_average_acceleration, precedence slip as written
        const glm::dvec3 v2 = (p[size_t(k + 1)] - p[size_t(k)]) / ft;
        const glm::dvec3 v1 = p[size_t(k)] - p[size_t(k - 1)] / ft;
        a += (v2 - v1) / ft;
        ++an;
      }
    }
    v /= vn * ft;
    horizontal += v.x * v.x + v.z * v.z;
    vertical += v.y * v.y;
    expenditure += glm::length(a / double(an));  // an == 0 divides by zero upstream too
  }
  out[0] = horizontal / (n - 1.0);
  out[1] = vertical / (n - 1.0);
  out[2] = expenditure / (n - 1.0);
}

}  // namespace

std::vector<double> kinetic_features(const Track& track, const std::vector<int>& joints, int first,
                                     int end, double to_metres) {
  check(0 <= first && end <= track.frames && end - first >= 3,
        "kinetic features need a window of at least 3 frames inside the motion");
  const glm::dvec3 root = track.at(first, 0);
  std::vector<double> out(3 * joints.size());
  std::vector<glm::dvec3> p(size_t(end - first));
  for (size_t k = 0; k < joints.size(); ++k) {
    for (int t = first; t < end; ++t)
      p[size_t(t - first)] = (track.at(t, joints[k]) - root) * to_metres;
    joint_features(p, 1.0 / track.fps, &out[3 * k]);
  }
  return out;
}

Eigen::MatrixXd kinetic_windows(const Track& track, const std::vector<int>& joints, int window,
                                int stride, double to_metres) {
  check(window >= 3 && stride >= 1,
        "kinetic windows: need a window of 3+ frames and a stride of 1+");
  check(track.frames >= window, "kinetic windows: the motion has " + std::to_string(track.frames) +
                                    " frames, fewer than one " + std::to_string(window) +
                                    "-frame window");
  const int count = (track.frames - window) / stride + 1;
  Eigen::MatrixXd out(count, 3 * Eigen::Index(joints.size()));
  for (int w = 0; w < count; ++w) {
    const std::vector<double> f =
        kinetic_features(track, joints, w * stride, w * stride + window, to_metres);
    for (size_t c = 0; c < f.size(); ++c) out(w, Eigen::Index(c)) = f[c];
  }
  return out;
}

void normalize_by_reference(Eigen::MatrixXd& reference, Eigen::MatrixXd& generated) {
  check(reference.cols() == generated.cols(), "normalize: feature widths differ");
  const Eigen::RowVectorXd mean = reference.colwise().mean();
  const Eigen::RowVectorXd std =
      ((reference.rowwise() - mean).array().square().colwise().sum() / double(reference.rows()))
          .sqrt();
  const Eigen::RowVectorXd inv = (std.array() + 1e-10).inverse();
  reference = ((reference.rowwise() - mean).array().rowwise() * inv.array()).matrix();
  generated = ((generated.rowwise() - mean).array().rowwise() * inv.array()).matrix();
}

double mean_pairwise_distance(const Eigen::MatrixXd& f) {
  const Eigen::Index n = f.rows();
  check(n >= 2, "diversity needs at least 2 feature rows");
  double sum = 0;
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = i + 1; j < n; ++j) sum += (f.row(i) - f.row(j)).norm();
  return sum / (double(n * n - n) / 2);
}

}  // namespace casg::eval
