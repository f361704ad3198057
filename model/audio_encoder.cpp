#include "model/audio_encoder.hpp"

#include <algorithm>
#include <cmath>

#include "audio/mel.hpp"
#include "core/error.hpp"
#include "kernels/activation.hpp"
#include "kernels/conv1d.hpp"
#include "kernels/resample.hpp"
#include "kernels/transpose.hpp"
#include "model/statistics.hpp"

namespace casg::model {

void visit_audio_encoder_params(ParamVisitor& v, const ModelConfig& c, AudioEncoderWeights& w) {
  const int64_t F = c.mel_features(), C = c.audio_channels, A = c.audio_dim;
  AudioEncoderWeights::Grads& g = w.grad;
  visit_conv(v, "audio_low.conv1", C, F, 1, w.c1w, w.c1b, g.c1w, g.c1b);
  visit_conv(v, "audio_low.conv2", C, C, c.audio_kernel, w.c2w, w.c2b, g.c2w, g.c2b);
  // A frame-wise nn.Linear [A, C], run as a k1 conv (pack_audio_encoder's view [A, C, 1]).
  const double bound = 1.0 / std::sqrt(double(C));
  v.tensor("audio_low.linear.weight", {A, C}, Init::Uniform, bound, w.lw, g.lw);
  v.tensor("audio_low.linear.bias", {A}, Init::Uniform, bound, w.lb, g.lb);
  if (c.has_wavlm()) v.linear("audio_high.linear", c.wavlm_embed, c.wavlm_dim, 0, w.high, g.high);
}

AudioEncoderWeights pack_audio_encoder(Context& ctx, const HostParams& p, const ModelConfig& c) {
  AudioEncoderWeights w;
  w.F = c.mel_features();
  w.C = c.audio_channels;
  w.A = c.audio_dim;
  w.K = c.audio_kernel;
  w.has_high = c.has_wavlm();
  w.A2 = w.has_high ? c.wavlm_embed : 0;
  PackVisitor pack(ctx, p);
  visit_audio_encoder_params(pack, c, w);
  w.lw = w.lw.reshaped({w.A, w.C, 1});
  const ModelStatistics st = read_statistics(p, c);
  w.row_mean = st.audio_mean;
  w.row_std = st.audio_std;
  return w;
}

void normalize_audio_rows(const AudioEncoderWeights& w, std::vector<float>& rows) {
  if (w.row_mean.empty()) return;
  const size_t F = w.row_mean.size();
  check(rows.size() % F == 0, "audio encoder: feature rows are not a whole number of frames");
  for (size_t i = 0; i < rows.size(); ++i)
    rows[i] = (rows[i] - w.row_mean[i % F]) / w.row_std[i % F];
}

int64_t motion_frame_count(size_t n_samples, const ModelConfig& c) {
  return static_cast<int64_t>(std::llround(double(n_samples) * c.fps / c.sample_rate));
}

int64_t mel_frame_count(size_t n_samples, const ModelConfig& c) {
  return 1 + static_cast<int64_t>(n_samples) / c.hop;
}

namespace {

audio::MelParams mel_params(const ModelConfig& c) {
  audio::MelParams p = audio::casg_mel_params();
  p.sr = c.sample_rate;
  p.n_fft = c.n_fft;
  p.hop = c.hop;
  p.n_mels = c.n_mels;
  p.fmin = c.fmin;
  p.fmax = c.fmax;
  p.power = 2;
  return p;
}

const audio::MelPlan& plan_for(const ModelConfig& c) {
  static thread_local std::unique_ptr<audio::MelPlan> plan;
  const audio::MelParams p = mel_params(c);
  if (!plan || plan->params.sr != p.sr || plan->params.n_fft != p.n_fft ||
      plan->params.hop != p.hop || plan->params.n_mels != p.n_mels || plan->params.fmin != p.fmin ||
      plan->params.fmax != p.fmax)
    plan = std::make_unique<audio::MelPlan>(p);
  return *plan;
}

}  // namespace

std::vector<float> mel_energy_frames(const float* samples, size_t n, int64_t first, int64_t count,
                                     const ModelConfig& c) {
  const audio::MelPlan& plan = plan_for(c);
  const int64_t F = c.mel_features();
  std::vector<float> out(static_cast<size_t>(count * F));
  constexpr int64_t kBlock = 256;
  for (int64_t b0 = 0; b0 < count; b0 += kBlock) {
    const int64_t nb = std::min(kBlock, count - b0);
    audio::RowMatrix frames =
        audio::frame_signal(samples, n, plan.params, int(first + b0), int(nb));
    audio::RowMatrix power = audio::stft_power_cpu(frames, plan.basis, 2.0);
    audio::RowMatrix mel = power * plan.filterbank.transpose();
    for (int64_t r = 0; r < nb; ++r) {
      float* o = out.data() + (b0 + r) * F;
      for (int64_t m = 0; m < c.n_mels; ++m) o[m] = std::log(std::max(mel(r, m), 1e-10f));
      double e = 0;
      for (int64_t k = 0; k < power.cols(); ++k) e += power(r, k);
      o[c.n_mels] = static_cast<float>(std::log(std::max(e, 1e-10)));
    }
  }
  return out;
}

std::vector<float> resample_rows(const std::vector<float>& mel, int64_t Tm, int64_t F, int64_t i0,
                                 int64_t i1, const ModelConfig& c, int64_t row_base) {
  const double rate_in = double(c.sample_rate) / c.hop;
  const ResampleRatio r = resample_ratio(rate_in, c.fps, std::max<int64_t>(i1, 1));
  std::vector<float> out(static_cast<size_t>((i1 - i0) * F));
  for (int64_t i = i0; i < i1; ++i) {
    const ResamplePosition at = resample_position(i, r, Tm);
    check(at.j0 >= row_base, [&] {
      return "resample_rows: mel row " + std::to_string(at.j0) + " was dropped (rows from " +
             std::to_string(row_base) + " kept)";
    });
    const float* a = mel.data() + (at.j0 - row_base) * F;
    const float* e = mel.data() + (at.j1 - row_base) * F;
    float* o = out.data() + (i - i0) * F;
    for (int64_t f = 0; f < F; ++f) o[f] = (1.0f - at.w) * a[f] + at.w * e[f];
  }
  return out;
}

std::vector<float> audio_features(const std::vector<float>& samples, const ModelConfig& c) {
  const int64_t Tm = mel_frame_count(samples.size(), c), T = motion_frame_count(samples.size(), c);
  const std::vector<float> mel = mel_energy_frames(samples.data(), samples.size(), 0, Tm, c);
  return resample_rows(mel, Tm, c.mel_features(), 0, T, c);
}

void audio_low_forward(Context& ctx, const AudioEncoderWeights& w, const Tensor& feats, int64_t pad,
                       Tensor& out, AudioLowActivations* saved) {
  check(feats.rank() == 3 && feats.dim(1) == w.F, "audio encoder: features " +
                                                      shape_str(feats.shape()) + ", expected [B, " +
                                                      std::to_string(w.F) + ", T]");
  const int64_t B = feats.dim(0), Tw = feats.dim(2), To = Tw + 2 * pad - (w.K - 1);
  check(To >= 1, "audio encoder: too few frames");
  expect_shape("audio encoder", "out", out, {B, w.A, To});
  // conv -> ELU into post, through pre when the activations are kept.
  const auto conv_elu = [&](const Tensor& x, const Tensor& cw, const Tensor& cb,
                            const Conv1dArgs& args, Tensor* pre, Tensor& post) {
    Conv1dArgs a = args;
    if (!saved) {
      a.act = Activation::elu;
      conv1d_forward(ctx, x, cw, cb, post, a);
      return;
    }
    *pre = ctx.zeros(post.shape());
    conv1d_forward(ctx, x, cw, cb, *pre, a);
    activation_forward(ctx, *pre, post, Activation::elu);
  };
  AudioLowActivations local;
  AudioLowActivations& s = saved ? *saved : local;
  s.post1 = ctx.zeros({B, w.C, Tw});
  s.post2 = ctx.zeros({B, w.C, To});
  const Conv1dArgs k1;  // the frame-wise convs
  const Conv1dArgs k31{.pad_left = pad, .pad_right = pad, .padding = Padding::replicate};
  conv_elu(feats, w.c1w, w.c1b, k1, &s.pre1, s.post1);
  conv_elu(s.post1, w.c2w, w.c2b, k31, &s.pre2, s.post2);
  conv_elu(s.post2, w.lw, w.lb, k1, &s.pre3, out);
}

void audio_low_backward(Context& ctx, AudioEncoderWeights& w, const Tensor& feats,
                        const AudioLowActivations& s, const Tensor& dout) {
  const int64_t B = feats.dim(0), Tw = feats.dim(2), To = dout.dim(2);
  check(To == Tw - (w.K - 1), "audio encoder backward: the k31 conv must run unpadded");
  AudioEncoderWeights::Grads& g = w.grad;
  const Conv1dArgs k1;
  Tensor dpre3 = ctx.zeros({B, w.A, To}), dpost2 = ctx.zeros({B, w.C, To}),
         dpre2 = ctx.zeros({B, w.C, To}), dpost1 = ctx.zeros({B, w.C, Tw}),
         dpre1 = ctx.zeros({B, w.C, Tw});
  activation_backward(ctx, s.pre3, dout, dpre3, Activation::elu);
  conv1d_backward(ctx, dpre3, s.post2, w.lw, &dpost2, &g.lw, &g.lb, k1);
  activation_backward(ctx, s.pre2, dpost2, dpre2, Activation::elu);
  conv1d_backward(ctx, dpre2, s.post1, w.c2w, &dpost1, &g.c2w, &g.c2b, k1);
  activation_backward(ctx, s.pre1, dpost1, dpre1, Activation::elu);
  conv1d_backward(ctx, dpre1, feats, w.c1w, nullptr, &g.c1w, &g.c1b, k1);
}

void audio_high_forward(Context& ctx, const AudioEncoderWeights& w, const Tensor& hidden,
                        double rate, double fps, Tensor& out, AudioHighActivations* saved) {
  check(w.has_high, "audio encoder: this model has no high-level (WavLM) branch");
  check(hidden.rank() == 3 && hidden.dim(2) == w.high.in,
        "audio encoder: WavLM hidden states " + shape_str(hidden.shape()) + ", expected [B, T, " +
            std::to_string(w.high.in) + "]");
  const int64_t B = hidden.dim(0), T = out.dim(2);
  expect_shape("audio encoder", "high-level out", out, {B, w.A2, T});
  Tensor rs = ctx.zeros({B, T, w.high.in});
  resample_forward(ctx, hidden, rate, fps, rs);
  Tensor e = ctx.zeros({B, T, w.A2}), rows = rs.reshaped({B * T, w.high.in});
  if (saved) {
    saved->rows = rows;
    saved->pre = ctx.zeros({B * T, w.A2});
    linear_forward(ctx, rows, w.high, saved->pre);
    activation_forward(ctx, saved->pre, e, Activation::elu);
  } else {
    linear_forward(ctx, rows, w.high, e, Activation::elu);
  }
  transpose(ctx, e, out);
}

void audio_high_backward(Context& ctx, AudioEncoderWeights& w, const AudioHighActivations& s,
                         const Tensor& dout) {
  const int64_t B = dout.dim(0), T = dout.dim(2);
  Tensor de = ctx.zeros({B, T, w.A2}), dpre = ctx.zeros({B * T, w.A2});
  transpose(ctx, dout, de);
  activation_backward(ctx, s.pre, de.reshaped({B * T, w.A2}), dpre, Activation::elu);
  linear_backward(ctx, dpre, s.rows, w.high, nullptr, &w.grad.high.w_t, &w.grad.high.b);
}

}  // namespace casg::model
