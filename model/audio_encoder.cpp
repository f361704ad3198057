#include "model/audio_encoder.hpp"

#include <algorithm>
#include <cmath>

#include "audio/mel.hpp"
#include "core/error.hpp"
#include "kernels/activation.hpp"
#include "kernels/conv1d.hpp"
#include "kernels/resample.hpp"
#include "kernels/transpose.hpp"
#include "model/params.hpp"

namespace casg::model {

AudioEncoderWeights pack_audio_encoder(Context& ctx, const HostParams& p, const ModelConfig& c) {
  AudioEncoderWeights w;
  w.F = c.mel_features();
  w.C = c.audio_channels;
  w.A = c.audio_dim;
  w.K = c.audio_kernel;
  w.c1w = upload(ctx, p, "audio_low.conv1.weight");
  w.c1b = upload(ctx, p, "audio_low.conv1.bias");
  w.c2w = upload(ctx, p, "audio_low.conv2.weight");
  w.c2b = upload(ctx, p, "audio_low.conv2.bias");
  const HostParam& lw = param(p, "audio_low.linear.weight");
  w.lw = ctx.from({w.A, w.C, 1}, lw.data);
  w.lb = upload(ctx, p, "audio_low.linear.bias");
  if (c.has_wavlm()) {
    w.has_high = true;
    w.high = pack_linear_param(ctx, p, "audio_high.linear");
    w.A2 = c.wavlm_embed;
  }
  if (c.normalize_audio) {
    w.row_mean = param(p, "norm.audio.mean").data;
    w.row_std = param(p, "norm.audio.std").data;
  }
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
                                 int64_t i1, const ModelConfig& c) {
  const double rate_in = double(c.sample_rate) / c.hop;
  const ResampleRatio r = resample_ratio(rate_in, c.fps, std::max<int64_t>(i1, 1));
  std::vector<float> out(static_cast<size_t>((i1 - i0) * F));
  for (int64_t i = i0; i < i1; ++i) {
    const ResamplePosition at = resample_position(i, r, Tm);
    const float* a = mel.data() + at.j0 * F;
    const float* e = mel.data() + at.j1 * F;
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

void audio_high_forward(Context& ctx, const AudioEncoderWeights& w, const Tensor& hidden,
                        double rate, double fps, Tensor& out) {
  check(w.has_high, "audio encoder: this model has no high-level (WavLM) branch");
  check(hidden.rank() == 3 && hidden.dim(2) == w.high.in,
        "audio encoder: WavLM hidden states " + shape_str(hidden.shape()) + ", expected [B, T, " +
            std::to_string(w.high.in) + "]");
  const int64_t B = hidden.dim(0), T = out.dim(2);
  expect_shape("audio encoder", "high-level out", out, {B, w.A2, T});
  Tensor rs = ctx.zeros({B, T, w.high.in});
  resample_forward(ctx, hidden, rate, fps, rs);
  Tensor e = ctx.zeros({B, T, w.A2});
  linear_forward(ctx, rs.reshaped({B * T, w.high.in}), w.high, e, Activation::elu);
  transpose(ctx, e, out);
}

}  // namespace casg::model
