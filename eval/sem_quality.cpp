#include "eval/sem_quality.hpp"

#include <cmath>
#include <map>

#include "core/error.hpp"
#include "model/sem.hpp"
#include "motion/features.hpp"
#include "motion/kinematics.hpp"

namespace casg::eval {
namespace {

// Raw encoder-layout rows of one window -> world positions [frames][joints], from the origin.
std::vector<glm::dvec3> positions(const std::vector<float>& rows, int frames, const model::CasgModel& m) {
  const motion::FeatureLayout L = motion::FeatureLayout::encoder(m.config.joints);
  return motion::world_positions(motion::decode_features(rows.data(), frames, L, m.skeleton, 1.0 / m.config.fps));
}

double mean_error(const std::vector<glm::dvec3>& a, const std::vector<glm::dvec3>& b, int J,
                  const std::vector<int>& joints, double to_cm) {
  double sum = 0;
  const size_t frames = a.size() / size_t(J);
  for (size_t f = 0; f < frames; ++f)
    for (int j : joints) sum += glm::length(a[f * size_t(J) + size_t(j)] - b[f * size_t(J) + size_t(j)]);
  return sum * to_cm / double(frames * joints.size());
}

}  // namespace

SemQuality sem_quality(Context& ctx, const model::CasgModel& m, const train::Cache& cache, bool validation,
                       const std::vector<int>& joints, double to_cm) {
  const model::ModelConfig& c = m.config;
  check(cache.Dp == c.pose_dims(), cache.dir.string() + ": the cache's poses are " + std::to_string(cache.Dp) +
                                        " wide, the model's " + std::to_string(c.pose_dims()));
  const int64_t W = c.sem_window, Dp = c.pose_dims();
  const std::vector<train::Window> ws = train::make_windows(cache, W, W, validation);
  check(!ws.empty(), cache.dir.string() + ": no " + (validation ? "validation" : "training") + " window of " +
                         std::to_string(W) + " frames");
  const int64_t B = int64_t(ws.size());
  const std::vector<float>& mean = m.params.at("norm.input.mean").data;
  const std::vector<float>& sd = m.params.at("norm.input.std").data;
  const auto window_rows = [&](int64_t b) {  // the window's raw rows [W, Dp]
    return cache.clips[size_t(ws[size_t(b)].clip)].pose.data() + ws[size_t(b)].start * Dp;
  };
  std::vector<float> x(size_t(W * B * Dp));
  for (int64_t b = 0; b < B; ++b)
    for (int64_t t = 0; t < W; ++t)
      for (int64_t d = 0; d < Dp; ++d)
        x[size_t((t * B + b) * Dp + d)] = (window_rows(b)[t * Dp + d] - mean[size_t(d)]) / sd[size_t(d)];
  const model::SemWeights w = model::pack_sem(ctx, m.params, c);
  model::SemScratch s = model::sem_scratch(ctx, w, W, B);
  Tensor window = ctx.from({W, B, Dp}, x), decoded = ctx.zeros({W, B, Dp});
  model::sem_forward(ctx, w, window, s, decoded);
  ctx.run();
  const std::vector<float> y = ctx.read(decoded), idx = ctx.read(s.indices);

  SemQuality q;
  q.windows = int(B);
  q.codes = int(c.sem_codes);
  std::map<int, int> used;
  for (int64_t b = 0; b < B; ++b) {
    const std::vector<float> orig(window_rows(b), window_rows(b) + W * Dp);
    std::vector<float> rec(orig.size()), flat(orig.size());
    std::vector<double> avg(size_t(Dp), 0.0);
    for (int64_t t = 0; t < W; ++t)
      for (int64_t d = 0; d < Dp; ++d) {
        const size_t row = size_t(t * Dp + d);
        rec[row] = y[size_t((t * B + b) * Dp + d)] * sd[size_t(d)] + mean[size_t(d)];
        avg[size_t(d)] += orig[row] / double(W);
      }
    for (int64_t t = 0; t < W; ++t)
      for (int64_t d = 0; d < Dp; ++d) flat[size_t(t * Dp + d)] = float(avg[size_t(d)]);
    const auto p0 = positions(orig, int(W), m), pr = positions(rec, int(W), m), pm = positions(flat, int(W), m);
    q.error_cm += mean_error(pr, p0, c.joints, joints, to_cm) / double(B);
    q.mean_pose_error_cm += mean_error(pm, p0, c.joints, joints, to_cm) / double(B);
    ++used[int(std::lround(idx[size_t(b)]))];
  }
  q.codes_used = int(used.size());
  for (const auto& [code, n] : used) {
    const double p = double(n) / double(B);
    q.perplexity -= p * std::log(p);
  }
  q.perplexity = std::exp(q.perplexity);
  return q;
}

}  // namespace casg::eval
