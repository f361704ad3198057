#include "audio/mel.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include <unsupported/Eigen/FFT>

#include "core/error.hpp"

namespace casg::audio {

void MelParams::validate() const {
  const auto bad = [](const std::string& what) { fail("mel parameters: " + what); };
  if (!(sr > 0)) bad("sr must be positive");
  if (n_fft < 2) bad("n_fft must be at least 2");
  if (hop < 1) bad("hop must be at least 1");
  if (win_length() > n_fft) bad("win (" + std::to_string(win) + ") exceeds n_fft");
  if (n_mels < 1) bad("n_mels must be at least 1");
  if (fmin < 0 || !(fmax_hz() > fmin)) bad("need 0 <= fmin < fmax");
  if (!(power > 0)) bad("power must be positive");
}

MelParams casg_mel_params() {
  MelParams p;
  p.sr = 16000;
  p.n_fft = 800;
  p.hop = 200;
  p.n_mels = 80;
  p.fmin = 20;
  p.fmax = 7600;
  return p;
}

// Slaney's Auditory Toolbox scale: linear below 1 kHz (200/3 Hz a mel), logarithmic above.
namespace {
constexpr double kFsp = 200.0 / 3.0, kMinLogHz = 1000.0, kMinLogMel = kMinLogHz / kFsp;
const double kLogStep = std::log(6.4) / 27.0;
}  // namespace

double hz_to_mel(double hz, MelScale scale) {
  if (scale == MelScale::Htk) return 2595.0 * std::log10(1.0 + hz / 700.0);
  if (hz >= kMinLogHz) return kMinLogMel + std::log(hz / kMinLogHz) / kLogStep;
  return hz / kFsp;
}

double mel_to_hz(double mel, MelScale scale) {
  if (scale == MelScale::Htk) return 700.0 * (std::pow(10.0, mel / 2595.0) - 1.0);
  if (mel >= kMinLogMel) return kMinLogHz * std::exp(kLogStep * (mel - kMinLogMel));
  return kFsp * mel;
}

std::vector<double> stft_window(const MelParams& p) {
  const int win = p.win_length();
  std::vector<double> w(size_t(p.n_fft), 0.0);
  const int offset = (p.n_fft - win) / 2;
  for (int n = 0; n < win; ++n)
    w[size_t(offset + n)] = 0.5 - 0.5 * std::cos(2.0 * std::numbers::pi * n / win);
  return w;
}

int stft_frame_count(size_t n_samples, const MelParams& p) {
  const long long padded = (long long)n_samples + (p.center ? 2LL * (p.n_fft / 2) : 0);
  check(padded >= p.n_fft, "stft: signal of " + std::to_string(n_samples) +
                               " samples is shorter than n_fft " + std::to_string(p.n_fft));
  return int(1 + (padded - p.n_fft) / p.hop);
}

// Index into the unpadded signal for padded position i (np.pad semantics).
static float padded_sample(const float* x, long long n, long long i, PadMode mode) {
  if (i >= 0 && i < n) return x[i];
  switch (mode) {
    case PadMode::Constant:
      return 0.0f;
    case PadMode::Edge:
      return x[i < 0 ? 0 : n - 1];
    case PadMode::Reflect: {
      if (n == 1) return x[0];
      const long long period = 2 * (n - 1);
      long long j = ((i % period) + period) % period;
      return x[j < n ? j : period - j];
    }
  }
  return 0.0f;
}

RowMatrix frame_signal(const float* samples, size_t n_samples, const MelParams& p) {
  return frame_signal(samples, n_samples, p, 0, stft_frame_count(n_samples, p));
}

RowMatrix frame_signal(const float* samples, size_t n_samples, const MelParams& p, int first,
                       int count) {
  p.validate();
  check(first >= 0 && count >= 0 && first + count <= stft_frame_count(n_samples, p),
        "stft: frame range out of bounds");
  check(n_samples > 0 || p.pad_mode == PadMode::Constant, "stft: empty signal");
  const long long pad = p.center ? p.n_fft / 2 : 0, n = (long long)n_samples;
  RowMatrix out(count, p.n_fft);
  for (int f = 0; f < count; ++f) {
    const long long start = (long long)(first + f) * p.hop - pad;
    float* row = out.row(f).data();
    if (start >= 0 && start + p.n_fft <= n) {
      std::copy(samples + start, samples + start + p.n_fft, row);
    } else {
      for (int k = 0; k < p.n_fft; ++k) row[k] = padded_sample(samples, n, start + k, p.pad_mode);
    }
  }
  return out;
}

RowMatrix dft_basis(const MelParams& p) {
  const int bins = p.bins(), n_fft = p.n_fft;
  const std::vector<double> w = stft_window(p);
  RowMatrix basis(2 * bins, n_fft);
  for (int k = 0; k < bins; ++k) {
    for (int n = 0; n < n_fft; ++n) {
      // Reduce k*n mod n_fft in integers so the angle stays exact for long transforms.
      const double angle = 2.0 * std::numbers::pi * double((long long)k * n % n_fft) / n_fft;
      basis(k, n) = float(w[size_t(n)] * std::cos(angle));
      basis(bins + k, n) = float(-w[size_t(n)] * std::sin(angle));
    }
  }
  return basis;
}

RowMatrix stft_power_cpu(const RowMatrix& frames, const RowMatrix& basis, double power) {
  const int bins = int(basis.rows() / 2);
  const RowMatrix spec = frames * basis.transpose();  // [frames, 2*bins]
  RowMatrix out(frames.rows(), bins);
  const auto re = spec.leftCols(bins).array(), im = spec.rightCols(bins).array();
  const auto mag2 = re.square() + im.square();
  if (power == 2.0)
    out.array() = mag2;
  else if (power == 1.0)
    out.array() = mag2.sqrt();
  else
    out.array() = mag2.pow(float(power / 2.0));
  return out;
}

RowMatrix mel_filterbank(const MelParams& p) {
  p.validate();
  const int bins = p.bins(), n_mels = p.n_mels;
  // Band edges equally spaced in mel, n_mels + 2 of them.
  const double lo = hz_to_mel(p.fmin, p.scale), hi = hz_to_mel(p.fmax_hz(), p.scale);
  std::vector<double> edge(size_t(n_mels) + 2);
  for (int i = 0; i < n_mels + 2; ++i)
    edge[size_t(i)] = mel_to_hz(lo + (hi - lo) * i / (n_mels + 1), p.scale);
  RowMatrix fb = RowMatrix::Zero(n_mels, bins);
  for (int m = 0; m < n_mels; ++m) {
    const double f0 = edge[size_t(m)], f1 = edge[size_t(m) + 1], f2 = edge[size_t(m) + 2];
    const double scale = p.norm == MelNorm::Slaney ? 2.0 / (f2 - f0) : 1.0;
    for (int k = 0; k < bins; ++k) {
      const double f = double(k) * p.sr / p.n_fft;  // np.fft.rfftfreq
      const double lower = (f - f0) / (f1 - f0), upper = (f2 - f) / (f2 - f1);
      const double w = std::max(0.0, std::min(lower, upper));
      fb(m, k) = float(w * scale);
    }
  }
  return fb;
}

RowMatrix stft_power_fft(const RowMatrix& frames, const std::vector<double>& window, double power) {
  const int n = int(frames.cols()), bins = n / 2 + 1;
  check(window.size() == size_t(n), "stft: the window's length differs from the frames'");
  Eigen::FFT<float> fft;
  fft.SetFlag(Eigen::FFT<float>::HalfSpectrum);
  std::vector<float> x(static_cast<size_t>(n));
  std::vector<std::complex<float>> spec;
  RowMatrix out(frames.rows(), bins);
  for (Eigen::Index t = 0; t < frames.rows(); ++t) {
    for (int k = 0; k < n; ++k) x[size_t(k)] = float(frames(t, k) * window[size_t(k)]);
    fft.fwd(spec, x);
    for (int k = 0; k < bins; ++k) {
      const float mag2 = std::norm(spec[size_t(k)]);
      out(t, k) = power == 2.0   ? mag2
                  : power == 1.0 ? std::sqrt(mag2)
                                 : std::pow(mag2, float(power / 2.0));
    }
  }
  return out;
}

RowMatrix mel_spectrogram_cpu(const std::vector<float>& samples, const MelPlan& plan) {
  return mel_spectrogram_cpu(samples.data(), samples.size(), plan);
}

RowMatrix mel_spectrogram_cpu(const float* samples, size_t n_samples, const MelPlan& plan) {
  const MelParams& p = plan.params;
  const int frames = stft_frame_count(n_samples, p);
  constexpr int kBlock = 128;
  RowMatrix out(frames, p.n_mels);
  for (int first = 0; first < frames; first += kBlock) {
    const int count = std::min(kBlock, frames - first);
    const RowMatrix block = frame_signal(samples, n_samples, p, first, count);
    out.middleRows(first, count).noalias() =
        stft_power_cpu(block, plan.basis, p.power) * plan.filterbank.transpose();
  }
  return out;
}

RowMatrix mel_spectrogram_cpu(const std::vector<float>& samples, const MelParams& p) {
  return mel_spectrogram_cpu(samples, MelPlan(p));
}

void power_to_db(RowMatrix& s, double ref, double amin, double top_db) {
  check(amin > 0, "power_to_db: amin must be positive");
  const float offset = float(10.0 * std::log10(std::max(amin, ref)));
  const float floor_amin = float(amin);
  s.array() = s.array().max(floor_amin).log10() * 10.0f - offset;
  if (top_db >= 0 && s.size() > 0) s.array() = s.array().max(s.maxCoeff() - float(top_db));
}

}  // namespace casg::audio
