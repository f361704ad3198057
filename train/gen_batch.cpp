#include "train/gen_batch.hpp"

#include <algorithm>
#include <random>

#include "motion/rotations.hpp"

namespace casg::train {

GenBatcher::GenBatcher(Context& ctx, const Cache& cache, const model::ModelConfig& c,
                       const model::AudioEncoderWeights& audio, const model::ModelStatistics& stats,
                       int64_t T, int64_t Ts, GenBatchParts parts, const ForwardKinematics& fk)
    : ctx_(ctx),
      cache_(cache),
      audio_(audio),
      stats_(stats),
      lay_(motion::FeatureLayout::prediction(c.joints)),
      T_(T),
      Ts_(Ts),
      Dp_(c.pose_dims()),
      Dq_(c.prediction_dims()),
      S_(c.style_dim),
      parts_(parts),
      fk_(fk) {}

float GenBatcher::norm_in(int64_t d, float v) const {
  return (v - stats_.in_mean[size_t(d)]) / stats_.in_std[size_t(d)];
}

GenBatch GenBatcher::make(const std::vector<Window>& ws, const uint64_t* noise_seed,
                          int64_t first) const {
  const int64_t B = int64_t(ws.size()), T = T_, Dp = Dp_, Dq = Dq_, F = audio_.F;
  const int64_t Dw = audio_.has_high ? audio_.high.in : 0;
  const int64_t p = (audio_.K - 1) / 2, Tf = T + 2 * p;
  const std::vector<float>&out_mean = stats_.out_mean, &out_std = stats_.out_std;
  std::vector<float> wavlm(size_t(B * T * Dw));
  std::vector<float> feats(size_t(B * F * Tf)), style(size_t(B * Dp * Ts_)),
      prev(size_t(T * B * Dp)), seed(size_t(B * Dp)), target(size_t(T * B * Dq)),
      eps(size_t(B * S_), 0.0f), root_pos(parts_.root ? size_t(T * B * 3) : 0),
      root_rot(parts_.root ? size_t(T * B * 6) : 0), target_raw(parts_.fk ? size_t(T * B * Dq) : 0),
      poses(parts_.poses ? size_t(T * B * Dp) : 0);
  for (int64_t b = 0; b < B; ++b) {
    const CacheClip& c = cache_.clips[size_t(ws[size_t(b)].clip)];
    const int64_t s = ws[size_t(b)].start;
    std::vector<float> rows(size_t(Tf * F));  // the window's front-end rows, edges replicated
    for (int64_t i = 0; i < Tf; ++i) {
      const int64_t fr = std::clamp<int64_t>(s - p + i, 0, c.frames - 1);
      std::copy_n(c.audio.data() + fr * F, F, rows.data() + i * F);
    }
    model::normalize_audio_rows(audio_, rows);
    for (int64_t i = 0; i < Tf; ++i)
      for (int64_t k = 0; k < F; ++k) feats[size_t((b * F + k) * Tf + i)] = rows[size_t(i * F + k)];
    if (Dw > 0) std::copy_n(c.wavlm.data() + s * Dw, T * Dw, wavlm.data() + b * T * Dw);
    for (int64_t t = 0; t < T; ++t) {
      const float* pr = c.pred.data() + (s + t) * Dq;
      float* tg = target.data() + (t * B + b) * Dq;
      for (int64_t d = 0; d < Dq; ++d) tg[d] = (pr[d] - out_mean[size_t(d)]) / out_std[size_t(d)];
      if (parts_.fk) std::copy_n(pr, Dq, target_raw.data() + (t * B + b) * Dq);
      float* pv = prev.data() + (t * B + b) * Dp;
      if (s + t - 1 >= 0) {
        const float* pp = c.pose.data() + (s + t - 1) * Dp;
        for (int64_t d = 0; d < Dp; ++d) pv[d] = norm_in(d, pp[d]);
      }  // else the mean pose: 0
      if (parts_.poses) {
        const float* pc = c.pose.data() + (s + t) * Dp;
        float* po = poses.data() + (t * B + b) * Dp;
        for (int64_t d = 0; d < Dp; ++d) po[d] = norm_in(d, pc[d]);
      }
    }
    std::copy(prev.begin() + b * Dp, prev.begin() + (b + 1) * Dp, seed.begin() + b * Dp);
    if (parts_.root) relative_root(c, s, b, B, root_pos, root_rot);
    for (int64_t t = 0; t < Ts_; ++t) {
      const float* pose = c.pose.data() + style_frame(c, s, t) * Dp;
      for (int64_t d = 0; d < Dp; ++d) style[size_t((b * Dp + d) * Ts_ + t)] = norm_in(d, pose[d]);
    }
    c.release();  // the window is copied: its pages leave memory (train/clip_rows.hpp)
  }
  if (noise_seed) {
    std::mt19937_64 rng(*noise_seed);
    std::normal_distribution<float> n(0.0f, 1.0f);
    for (int64_t i = 0; i < first * S_; ++i) n(rng);  // the rows of the ranks before this one
    for (float& v : eps) v = n(rng);
  }
  GenBatch g;
  g.B = B;
  g.feats = ctx_.from({B, F, Tf}, feats);
  if (Dw > 0) g.wavlm = ctx_.from({B, T, Dw}, wavlm);
  g.style = ctx_.from({B, Dp, Ts_}, style);
  g.pose_prev = ctx_.from({T, B, Dp}, prev);
  g.seed = ctx_.from({B, Dp}, seed);
  g.target = ctx_.from({T, B, Dq}, target);
  g.eps = ctx_.from({B, S_}, eps);
  if (parts_.root) {
    g.root_pos = ctx_.from({T, B, 3}, root_pos);
    g.root_rot = ctx_.from({T, B, 6}, root_rot);
  }
  if (parts_.poses) g.poses = ctx_.from({T, B, Dp}, poses);
  if (parts_.fk) {
    g.target_raw = ctx_.from({T, B, Dq}, target_raw);  // kept: the recorded step reads it later
    g.target_fk = ctx_.zeros({T * B, lay_.joints, kFkWidth});
    forward_kinematics(ctx_, fk_, g.target_raw, g.target_fk);
  }
  return g;
}

// Frame t of the style clip of the window starting at s: Ts frames centred on the window,
// shifted to stay inside the window's part of the clip (training or validation: no held-out
// motion reaches the style encoder in training), as ZeroEGGS' dataset shifts it at a take's
// edges. A part shorter than Ts repeats its last frame.
int64_t GenBatcher::style_frame(const CacheClip& c, int64_t s, int64_t t) const {
  const bool validation = s >= c.val_from;
  const int64_t lo = validation ? c.val_from : 0, hi = validation ? c.frames : c.val_from;
  const int64_t start = std::max(lo, std::min(s + T_ / 2 - Ts_ / 2, hi - Ts_));
  return std::min(start + t, hi - 1);
}

// The recorded root of frames s .. s + T − 1 in frame s's root space (where generation's
// integration starts: origin, identity), into item b of pos [T, B, 3] and rot [T, B, 6].
void GenBatcher::relative_root(const CacheClip& c, int64_t s, int64_t b, int64_t B,
                               std::vector<float>& pos, std::vector<float>& rot) const {
  const auto root = [&](int64_t frame, glm::dvec3& p, glm::dmat3& r) {
    const float* row = c.pred.data() + frame * Dq_;
    double six[6];
    for (int k = 0; k < 6; ++k) six[k] = row[lay_.root_rotation + k];
    r = motion::two_axis_to_matrix(six);
    p = {row[lay_.root_position], row[lay_.root_position + 1], row[lay_.root_position + 2]};
  };
  glm::dvec3 p0, p;
  glm::dmat3 r0, r;
  root(s, p0, r0);
  const glm::dmat3 inv0 = glm::transpose(r0);
  for (int64_t t = 0; t < T_; ++t) {
    root(s + t, p, r);
    const glm::dvec3 rp = inv0 * (p - p0);
    double six[6];
    motion::matrix_to_two_axis(inv0 * r, six);
    for (int k = 0; k < 3; ++k) pos[size_t((t * B + b) * 3 + k)] = float(rp[k]);
    for (int k = 0; k < 6; ++k) rot[size_t((t * B + b) * 6 + k)] = float(six[k]);
  }
}

}  // namespace casg::train
