#include "eval/timing.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/error.hpp"

namespace casg::eval {

namespace {

double longest_delay() {
  const auto& d = control_delays();
  return *std::max_element(d.begin(), d.end());
}

// Centred moving average over `width` frames (odd), the window shortened at the ends.
std::vector<double> smoothed(const std::vector<double>& x, int width) {
  const int n = int(x.size()), half = width / 2;
  std::vector<double> out(x.size());
  for (int t = 0; t < n; ++t) {
    const int a = std::max(0, t - half), b = std::min(n - 1, t + half);
    double sum = 0;
    for (int k = a; k <= b; ++k) sum += x[size_t(k)];
    out[size_t(t)] = sum / double(b - a + 1);
  }
  return out;
}

// x (at `from_fps`) at the times of `frames` frames at `to_fps`, linearly interpolated.
std::vector<double> resampled(const std::vector<double>& x, double from_fps, double to_fps,
                              int frames) {
  std::vector<double> out(static_cast<size_t>(frames));
  for (int t = 0; t < frames; ++t) {
    const double at = std::min(t / to_fps * from_fps, double(x.size() - 1));
    const size_t i = size_t(at);
    const size_t j = std::min(i + 1, x.size() - 1);
    out[size_t(t)] = x[i] + (at - double(i)) * (x[j] - x[i]);
  }
  return out;
}

}  // namespace

bool long_enough_for_timing(int frames, double fps) {
  return frames >= 2 * int(std::lround(longest_delay() * fps));
}

std::string timing_too_short() {
  char b[128];
  std::snprintf(b, sizeof b,
                "the timing score needs %g s (twice the longest control delay) of motion and "
                "reference",
                2 * longest_delay());
  return b;
}

std::vector<double> speed_envelope(const Track& track, const std::vector<int>& joints) {
  check(!joints.empty(), "speed envelope: no joints to score");
  const std::vector<std::vector<double>> speeds = joint_speeds(track, joints);
  std::vector<double> mean(speeds.size());
  for (size_t t = 0; t < speeds.size(); ++t) {
    for (double v : speeds[t]) mean[t] += v;
    mean[t] /= double(joints.size());
  }
  return smoothed(mean, 2 * int(std::lround(kEnvelopeSeconds * track.fps / 2)) + 1);
}

TimingEnvelopes timing_envelopes(const Track& motion, const std::vector<int>& motion_joints,
                                 const Track& reference, const std::vector<int>& reference_joints) {
  check(motion.fps > 0 && reference.fps > 0, "timing score: a frame rate that is not positive");
  const double seconds = std::min(motion.frames / motion.fps, reference.frames / reference.fps);
  const int frames = std::min(motion.frames, int(std::floor(seconds * motion.fps + 1e-9)));
  check(motion.frames >= 2 && reference.frames >= 2 && long_enough_for_timing(frames, motion.fps),
        timing_too_short());
  TimingEnvelopes e;
  e.fps = motion.fps;
  e.motion = speed_envelope(motion, motion_joints);
  e.motion.resize(size_t(frames));
  e.reference =
      resampled(speed_envelope(reference, reference_joints), reference.fps, motion.fps, frames);
  return e;
}

double envelope_correlation(const TimingEnvelopes& e, const FrameMap* map) {
  const size_t n = e.reference.size();
  std::vector<double> x(n);
  for (size_t t = 0; t < n; ++t) x[t] = e.motion[map ? size_t((*map)[t]) : t];
  double mx = 0, my = 0;
  for (size_t t = 0; t < n; ++t) mx += x[t], my += e.reference[t];
  mx /= double(n), my /= double(n);
  double sxy = 0, sxx = 0, syy = 0, xx = 0, yy = 0;
  for (size_t t = 0; t < n; ++t) {
    const double dx = x[t] - mx, dy = e.reference[t] - my;
    sxy += dx * dy, sxx += dx * dx, syy += dy * dy;
    xx += x[t] * x[t], yy += e.reference[t] * e.reference[t];
  }
  // Constant up to the rounding of its mean: no correlation to speak of.
  const auto constant = [](double centred, double squares) { return centred <= 1e-18 * squares; };
  if (constant(sxx, xx) || constant(syy, yy)) return 0;
  return sxy / std::sqrt(sxx * syy);
}

}  // namespace casg::eval
