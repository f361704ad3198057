#include "eval/controls.hpp"

#include <algorithm>
#include <cmath>

#include "core/error.hpp"

namespace casg::eval {

const std::vector<double>& control_delays() {
  static const std::vector<double> delays{0.5, 1, 1.5, 2, 3, 4};
  return delays;
}

FrameMap delay_map(int frames, int k) {
  FrameMap m(static_cast<size_t>(frames));
  for (int t = 0; t < frames; ++t) m[size_t(t)] = ((t - k) % frames + frames) % frames;
  return m;
}

FrameMap reverse_map(int frames) {
  FrameMap m(static_cast<size_t>(frames));
  for (int t = 0; t < frames; ++t) m[size_t(t)] = frames - 1 - t;
  return m;
}

FrameMap still_map(int frames) { return FrameMap(static_cast<size_t>(frames), 0); }

FrameMap range_map(int first, int end) {
  check(first < end, "empty frame range");
  FrameMap m(static_cast<size_t>(end - first));
  for (int t = first; t < end; ++t) m[size_t(t - first)] = t;
  return m;
}

motion::Motion remap(const motion::Motion& m, const FrameMap& map) {
  motion::Motion out;
  out.skeleton = m.skeleton;
  out.frame_time = m.frame_time;
  out.frames = int(map.size());
  const size_t c = size_t(m.skeleton.channel_count);
  out.values.resize(map.size() * c);
  for (size_t t = 0; t < map.size(); ++t) {
    check(0 <= map[t] && map[t] < m.frames, "frame map out of the motion");
    std::copy_n(m.row(map[t]), c, out.row(int(t)));
  }
  return out;
}

Track remap(const Track& t, const FrameMap& map) {
  Track out = t;
  out.frames = int(map.size());
  out.xyz.resize(map.size() * size_t(t.joints));
  for (size_t f = 0; f < map.size(); ++f) {
    check(0 <= map[f] && map[f] < t.frames, "frame map out of the track");
    std::copy_n(&t.at(map[f], 0), t.joints, &out.xyz[f * size_t(t.joints)]);
  }
  return out;
}

motion::Motion cut_frames(const motion::Motion& m, int first, int end) {
  check(0 <= first && end <= m.frames, "frame range out of the motion");
  return remap(m, range_map(first, end));
}

motion::Motion rolled(const motion::Motion& m, int k) { return remap(m, delay_map(m.frames, k)); }

std::vector<Control> controls(int frames, double fps) {
  std::vector<Control> out;
  for (double d : control_delays()) {
    char name[32];
    std::snprintf(name, sizeof name, "%g", d);
    out.push_back({name, d, delay_map(frames, int(std::lround(d * fps)))});
  }
  out.push_back({"reversed", 0, reverse_map(frames)});
  out.push_back({"motionless", 0, still_map(frames)});
  return out;
}

Margin alignment_margin(double score, const std::vector<double>& delayed_scores) {
  Margin r;
  if (delayed_scores.empty()) return r;
  for (double s : delayed_scores) r.mean_delayed += s;
  r.mean_delayed /= double(delayed_scores.size());
  for (double s : delayed_scores) r.std_delayed += (s - r.mean_delayed) * (s - r.mean_delayed);
  r.std_delayed = std::sqrt(r.std_delayed / double(delayed_scores.size()));
  r.margin = score - r.mean_delayed;
  return r;
}

}  // namespace casg::eval
