#include "audio/mel_gpu.hpp"

#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "core/narrow.hpp"
#include "kernels/gemm.hpp"
#include "runtime/kernel.hpp"

namespace casg::audio {
namespace {

enum class StftOp : uint32_t { frames = 0, power = 1, db = 2 };

struct StftPush {
  uint32_t op, count;
  // frames
  uint32_t n_samples, n_fft, hop, first;
  int32_t pad;
  uint32_t pad_mode;
  // power
  uint32_t bins, cols;
  float power;
  // db
  float amin, offset;
};

void dispatch(Context& ctx, const StftPush& p, const Tensor& src, Tensor& dst, int64_t n,
              vk::Work work) {
  const uint32_t groups = uint32_t((n + 255) / 256);
  const uint32_t gx = std::min<uint32_t>(groups, 65535), gy = (groups + gx - 1) / gx;
  ctx.sequence().dispatch(ctx.device().kernel("stft"),
                          {vk::in(src.buffer()), vk::out(dst.buffer())}, p, {gx, gy, 1}, work);
}

uint32_t pad_mode_code(PadMode m) {
  return m == PadMode::Constant ? 0u : m == PadMode::Reflect ? 1u : 2u;
}

}  // namespace

namespace detail {

void stft_power_rows_cpu(const float* spec, int64_t frames, int64_t bins, int64_t cols,
                         double power, float* out) {
  for (int64_t f = 0; f < frames; ++f)
    for (int64_t k = 0; k < bins; ++k) {
      const float re = spec[f * cols + k], im = spec[f * cols + bins + k];
      const float m2 = re * re + im * im;
      out[f * bins + k] = power == 2.0   ? m2
                          : power == 1.0 ? std::sqrt(m2)
                                         : std::pow(m2, float(power / 2.0));
    }
}

}  // namespace detail

MelGpuPlan::MelGpuPlan(Context& ctx, const MelParams& p) : params(p) {
  p.validate();
  const int64_t bins = p.bins(), n_fft = p.n_fft;
  cols = (2 * bins + 3) / 4 * 4;           // a multiple of 4 lets the GEMM take its vec4 variant
  const RowMatrix b = dft_basis(p);        // [2*bins, n_fft]
  const RowMatrix fb = mel_filterbank(p);  // [n_mels, bins]
  std::vector<float> bt(size_t(n_fft * cols), 0.0f), fbt(size_t(bins * p.n_mels));
  for (int64_t r = 0; r < 2 * bins; ++r)
    for (int64_t k = 0; k < n_fft; ++k) bt[size_t(k * cols + r)] = b(r, k);
  for (int64_t m = 0; m < p.n_mels; ++m)
    for (int64_t k = 0; k < bins; ++k) fbt[size_t(k * p.n_mels + m)] = fb(m, k);
  basis = ctx.from({n_fft, cols}, bt);
  filterbank = ctx.from({bins, int64_t(p.n_mels)}, fbt);
}

void mel_spectrogram(Context& ctx, const float* samples, size_t n, const MelGpuPlan& plan,
                     Tensor& out) {
  const MelParams& p = plan.params;
  const int64_t frames = stft_frame_count(n, p), bins = p.bins(), n_fft = p.n_fft;
  expect_shape("mel_spectrogram", "output", out, {frames, int64_t(p.n_mels)});
  check(n > 0 || p.pad_mode == PadMode::Constant, "stft: empty signal");
  const int64_t block = std::min<int64_t>(std::max<int64_t>(plan.block_frames, 1), frames);
  Tensor fr = ctx.zeros({block, n_fft}), spec = ctx.zeros({block, plan.cols}),
         pw = ctx.zeros({block, bins});
  Tensor x;
  const float zero = 0.0f;  // an empty signal still binds a buffer
  if (!ctx.is_cpu()) x = ctx.from({std::max<int64_t>(int64_t(n), 1)}, n ? samples : &zero);
  for (int64_t f0 = 0; f0 < frames; f0 += block) {
    const int64_t count = std::min(block, frames - f0);
    // 1. framing
    if (ctx.is_cpu()) {
      const RowMatrix rows = frame_signal(samples, n, p, int(f0), int(count));
      std::copy(rows.data(), rows.data() + rows.size(), fr.data());
    } else {
      StftPush push{};
      push.op = uint32_t(StftOp::frames);
      push.count = to_u31(count * n_fft, "mel: frame block");
      push.n_samples = to_u31(int64_t(n), "mel: samples");
      push.n_fft = to_u31(n_fft, "mel: n_fft");
      push.hop = to_u31(p.hop, "mel: hop");
      push.first = to_u31(f0, "mel: frame");
      push.pad = p.center ? int32_t(n_fft / 2) : 0;
      push.pad_mode = pad_mode_code(p.pad_mode);
      dispatch(ctx, push, x, fr, count * n_fft, {0.0, 8.0 * double(count * n_fft)});
    }
    // 2. windowed DFT
    gemm(ctx, fr, plan.basis, Tensor(), spec, {.M = count, .N = plan.cols, .K = n_fft});
    // 3. power
    if (ctx.is_cpu()) {
      detail::stft_power_rows_cpu(spec.data(), count, bins, plan.cols, p.power, pw.data());
    } else {
      StftPush push{};
      push.op = uint32_t(StftOp::power);
      push.count = to_u31(count * bins, "mel: power block");
      push.bins = to_u31(bins, "mel: bins");
      push.cols = to_u31(plan.cols, "mel: cols");
      push.power = float(p.power);
      dispatch(ctx, push, spec, pw, count * bins,
               {3.0 * double(count * bins), 12.0 * double(count * bins)});
    }
    // 4. mel filterbank, straight into the output rows
    gemm(ctx, pw, plan.filterbank, Tensor(), out,
         {.M = count, .N = p.n_mels, .K = bins, .c_offset = f0 * p.n_mels});
  }
}

Tensor mel_spectrogram(Context& ctx, const std::vector<float>& samples, const MelGpuPlan& plan) {
  Tensor out =
      ctx.zeros({stft_frame_count(samples.size(), plan.params), int64_t(plan.params.n_mels)});
  mel_spectrogram(ctx, samples.data(), samples.size(), plan, out);
  return out;
}

void power_to_db(Context& ctx, const Tensor& s, Tensor& y, double ref, double amin) {
  check(amin > 0, "power_to_db: amin must be positive");
  check(y.numel() == s.numel(), "power_to_db: output has " + std::to_string(y.numel()) +
                                    " elements, input " + std::to_string(s.numel()));
  const float offset = float(10.0 * std::log10(std::max(amin, ref)));
  if (ctx.is_cpu()) {
    for (int64_t i = 0; i < s.numel(); ++i)
      y.data()[i] = 10.0f * std::log10(std::max(float(amin), s.data()[i])) - offset;
    return;
  }
  StftPush push{};
  push.op = uint32_t(StftOp::db);
  push.count = to_u31(s.numel(), "mel: elements");
  push.amin = float(amin);
  push.offset = offset;
  dispatch(ctx, push, s, y, s.numel(), {2.0 * double(s.numel()), 8.0 * double(s.numel())});
}

RowMatrix mel_spectrogram_host(Context& ctx, const std::vector<float>& samples, const MelParams& p,
                               bool db, double top_db) {
  const MelGpuPlan plan(ctx, p);
  Tensor mel = mel_spectrogram(ctx, samples, plan);
  if (db) {
    Tensor y = ctx.zeros(mel.shape());
    power_to_db(ctx, mel, y);
    mel = y;
  }
  const std::vector<float> v = ctx.read(mel);
  RowMatrix out(mel.dim(0), mel.dim(1));
  std::copy(v.begin(), v.end(), out.data());
  if (db && top_db >= 0 && out.size() > 0)
    out.array() = out.array().max(out.maxCoeff() - float(top_db));
  return out;
}

}  // namespace casg::audio
