#include "eval/sem_quality.hpp"

#include <algorithm>
#include <cmath>
#include <map>

#include "core/error.hpp"
#include "model/sem.hpp"
#include "model/statistics.hpp"
#include "motion/features.hpp"
#include "motion/kinematics.hpp"

namespace casg::eval {
namespace {

// Raw encoder-layout rows of one window -> world positions [frames][joints], from the origin.
std::vector<glm::dvec3> positions(const std::vector<float>& rows, int frames,
                                  const model::CasgModel& m) {
  const motion::FeatureLayout L = motion::FeatureLayout::encoder(m.config.joints);
  return motion::world_positions(
      motion::decode_features(rows.data(), frames, L, m.skeleton, 1.0 / m.config.fps));
}

double mean_error(const std::vector<glm::dvec3>& a, const std::vector<glm::dvec3>& b, int J,
                  const std::vector<int>& joints, double to_cm) {
  double sum = 0;
  const size_t frames = a.size() / size_t(J);
  for (size_t f = 0; f < frames; ++f)
    for (int j : joints)
      sum += glm::length(a[f * size_t(J) + size_t(j)] - b[f * size_t(J) + size_t(j)]);
  return sum * to_cm / double(frames * joints.size());
}

}  // namespace

SemQuality sem_quality(Context& ctx, const model::CasgModel& m, const train::Cache& cache,
                       bool validation, const std::vector<int>& joints, double to_cm) {
  const model::ModelConfig& c = m.config;
  check(cache.Dp == c.pose_dims(), cache.dir.string() + ": the cache's poses are " +
                                       std::to_string(cache.Dp) + " wide, the model's " +
                                       std::to_string(c.pose_dims()));
  const int64_t W = c.sem_window, Dp = c.pose_dims();
  const std::vector<train::Window> ws = train::make_windows(cache, W, W, validation);
  check(!ws.empty(), cache.dir.string() + ": no " + (validation ? "validation" : "training") +
                         " window of " + std::to_string(W) + " frames");
  const int64_t B = int64_t(ws.size());
  const model::ModelStatistics stats = model::read_statistics(m.params, c);
  const std::vector<float>&mean = stats.in_mean, &sd = stats.in_std;
  const auto window_rows = [&](int64_t b) {  // the window's raw rows [W, Dp]
    return cache.clips[size_t(ws[size_t(b)].clip)].pose.data() + ws[size_t(b)].start * Dp;
  };
  std::vector<float> x(size_t(W * B * Dp));
  for (int64_t b = 0; b < B; ++b)
    for (int64_t t = 0; t < W; ++t)
      for (int64_t d = 0; d < Dp; ++d)
        x[size_t((t * B + b) * Dp + d)] =
            (window_rows(b)[t * Dp + d] - mean[size_t(d)]) / sd[size_t(d)];
  const model::SemWeights w = model::pack_sem(ctx, m.params, c);
  model::SemScratch s = model::sem_scratch(ctx, w, B);
  Tensor window = ctx.from({W, B, Dp}, x), decoded = ctx.zeros({W, B, Dp});
  model::sem_forward(ctx, w, window, s, decoded);
  ctx.run();
  const std::vector<float> y = ctx.read(decoded), idx = ctx.read(s.indices);

  SemQuality q;
  q.windows = int(B);
  q.codes = int(c.sem_codes);
  const int64_t S = s.S;
  q.codes_per_window = int(S);
  const auto code = [&](int64_t b, int64_t k) { return int(std::lround(idx[size_t(k * B + b)])); };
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
    const auto p0 = positions(orig, int(W), m), pr = positions(rec, int(W), m),
               pm = positions(flat, int(W), m);
    q.error_cm += mean_error(pr, p0, c.joints, joints, to_cm) / double(B);
    q.mean_pose_error_cm += mean_error(pm, p0, c.joints, joints, to_cm) / double(B);
    for (int64_t k = 0; k < S; ++k) ++used[code(b, k)];
    for (int64_t k = 1; k < S; ++k)
      q.code_changes += double(code(b, k) != code(b, k - 1)) / double(B * (S - 1));
  }
  // Pairs of windows with words: the same CLIP row (the same words) or not.
  for (int64_t a = 0; a < B; ++a)
    for (int64_t b = a + 1; b < B; ++b) {
      const float* ta = train::window_text(cache, ws[size_t(a)]);
      const float* tb = train::window_text(cache, ws[size_t(b)]);
      if (!ta || !tb) continue;
      int agree = 0;
      for (int64_t k = 0; k < S; ++k) agree += code(a, k) == code(b, k);
      const bool same = std::equal(ta, ta + cache.text_dim, tb);
      (same ? q.same_word_agreement : q.other_agreement) += double(agree) / double(S);
      ++(same ? q.same_word_pairs : q.other_pairs);
    }
  if (q.same_word_pairs > 0) q.same_word_agreement /= q.same_word_pairs;
  if (q.other_pairs > 0) q.other_agreement /= q.other_pairs;
  q.codes_used = int(used.size());
  for (const auto& [code, n] : used) {
    const double p = double(n) / double(B * S);
    q.perplexity -= p * std::log(p);
  }
  q.perplexity = std::exp(q.perplexity);
  return q;
}

}  // namespace casg::eval
