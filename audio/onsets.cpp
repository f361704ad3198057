#include "audio/onsets.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.hpp"
#include "kernels/parallel.hpp"

namespace casg::audio {

std::vector<float> onset_strength_db(const RowMatrix& db, int lag, int pad_frames, bool trim) {
  check(lag >= 1, "onset_strength: lag must be a positive integer");
  const int frames = int(db.rows()), bands = int(db.cols());
  std::vector<float> env(size_t(pad_frames), 0.0f);
  for (int t = lag; t < frames; ++t) {
    float sum = 0.0f;
    for (int b = 0; b < bands; ++b) sum += std::max(0.0f, db(t, b) - db(t - lag, b));
    env.push_back(sum / float(bands));
  }
  if (trim && env.size() > size_t(frames)) env.resize(size_t(frames));
  return env;
}

StrengthAndRms onset_strength_and_rms(const std::vector<float>& samples, const OnsetParams& p) {
  MelParams mp;
  mp.sr = p.sr;
  mp.n_fft = p.n_fft;
  mp.hop = p.hop;
  mp.n_mels = p.n_mels;
  mp.center = p.center;
  mp.pad_mode = p.pad_mode;
  mp.fmax = p.fmax < 0 ? p.sr / 2 : p.fmax;  // onset_strength_multi sets fmax = 0.5 sr
  const RowMatrix filterbank = mel_filterbank(mp);
  const std::vector<double> window = stft_window(mp);
  const int frames = stft_frame_count(samples.size(), mp), bins = mp.bins();
  RowMatrix db(frames, mp.n_mels);
  StrengthAndRms r;
  r.rms.resize(size_t(frames));
  constexpr int kBlock = 128;
  parallel_for((frames + kBlock - 1) / kBlock, [&](int64_t b) {
    const int first = int(b) * kBlock, count = std::min(kBlock, frames - first);
    const RowMatrix power =
        stft_power_fft(frame_signal(samples.data(), samples.size(), mp, first, count), window, 2.0);
    db.middleRows(first, count).noalias() = power * filterbank.transpose();
    for (int t = 0; t < count; ++t) {
      double sum = 0;
      for (int k = 0; k < bins; ++k) {
        const bool halved = k == 0 || (mp.n_fft % 2 == 0 && k == bins - 1);
        sum += (halved ? 0.5 : 1.0) * power(t, k);
      }
      r.rms[size_t(first + t)] = float(std::sqrt(2.0 * sum / (double(mp.n_fft) * mp.n_fft)));
    }
  });
  power_to_db(db);
  const int pad = p.lag + (p.center ? p.n_fft / (2 * p.hop) : 0);
  r.envelope = onset_strength_db(db, p.lag, pad, p.center);
  return r;
}

std::vector<float> onset_strength(const std::vector<float>& samples, const OnsetParams& p) {
  return onset_strength_and_rms(samples, p).envelope;
}

PeakPick onset_peak_params(double sr, int hop) {
  check(sr > 0 && hop > 0, "onset_detect: sr and hop must be positive");
  const auto fl = [&](double seconds) { return int(std::floor(seconds * sr / hop)); };
  return PeakPick{fl(0.03), 1, fl(0.10), fl(0.10) + 1, fl(0.03), 0.07f};
}

std::vector<int> peak_pick(const std::vector<float>& x, const PeakPick& p) {
  check(p.pre_max >= 0 && p.post_max >= 1 && p.pre_avg >= 0 && p.post_avg >= 1 && p.wait >= 0,
        "peak_pick: need pre_max, pre_avg, wait >= 0 and post_max, post_avg >= 1");
  const int n_x = int(x.size());
  const auto window_max = [&](int a, int b) {
    return *std::max_element(x.begin() + std::max(0, a), x.begin() + std::min(b, n_x));
  };
  const auto window_mean = [&](int a, int b) {
    a = std::max(0, a);
    b = std::min(b, n_x);
    double s = 0;
    for (int i = a; i < b; ++i) s += x[size_t(i)];
    return float(s / (b - a));
  };
  std::vector<int> peaks;
  int n = 0;
  while (n < n_x) {
    const float v = x[size_t(n)];
    // Frame 0 is special-cased in librosa: its windows start at 0 (no pre-context at all).
    const bool is_peak = v == window_max(n - p.pre_max, n + p.post_max) &&
                         v >= window_mean(n - p.pre_avg, n + p.post_avg) + p.delta;
    if (is_peak) {
      peaks.push_back(n);
      n += p.wait + 1;
    } else {
      ++n;
    }
  }
  return peaks;
}

std::vector<int> onset_detect(const std::vector<float>& envelope, double sr, int hop) {
  if (envelope.empty()) return {};
  for (float v : envelope)
    if (!std::isfinite(v)) return {};
  std::vector<float> x = envelope;
  const float lo = *std::min_element(x.begin(), x.end());
  for (float& v : x) v -= lo;
  const float hi = *std::max_element(x.begin(), x.end());
  if (hi == 0.0f) return {};
  for (float& v : x) v /= hi + std::numeric_limits<float>::min();  // util.tiny
  return peak_pick(x, onset_peak_params(sr, hop));
}

std::vector<int> onset_backtrack(const std::vector<int>& events, const std::vector<float>& energy) {
  std::vector<int> minima{0};
  for (size_t i = 1; i + 1 < energy.size(); ++i)
    if (energy[i] <= energy[i - 1] && energy[i] < energy[i + 1]) minima.push_back(int(i));
  std::vector<int> out;
  out.reserve(events.size());
  for (int e : events) {
    // match_events(right=False): the last minimum <= e (frame 0 always qualifies for e >= 0).
    auto it = std::upper_bound(minima.begin(), minima.end(), e);
    out.push_back(it == minima.begin() ? minima.front() : *(it - 1));
  }
  return out;
}

}  // namespace casg::audio
