#include "audio/onsets.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.hpp"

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

std::vector<float> onset_strength(const std::vector<float>& samples, const OnsetParams& p) {
  MelParams mp;
  mp.sr = p.sr;
  mp.n_fft = p.n_fft;
  mp.hop = p.hop;
  mp.n_mels = p.n_mels;
  mp.center = p.center;
  mp.fmax = p.sr / 2;  // onset_strength_multi sets fmax = 0.5 sr
  RowMatrix db = mel_spectrogram_cpu(samples, mp);
  power_to_db(db);
  const int pad = p.lag + (p.center ? p.n_fft / (2 * p.hop) : 0);
  return onset_strength_db(db, p.lag, pad, p.center);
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

}  // namespace casg::audio
