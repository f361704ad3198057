#include "motion/resample.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "core/error.hpp"
#include "motion/kinematics.hpp"

namespace casg::motion {

Motion resample(const Motion& in, double fps) {
  check(fps > 0 && std::isfinite(fps), "resample: frame rate must be positive");
  Motion out;
  out.skeleton = in.skeleton;
  out.frame_time = 1.0 / fps;
  if (in.frames == 0) return out;
  const double step = out.frame_time / in.frame_time;  // source frames per output frame
  out.frames = static_cast<int>(std::floor((in.frames - 1) / step + 1e-6)) + 1;
  const int width = in.skeleton.channel_count, J = in.skeleton.size();
  out.values.resize(static_cast<size_t>(out.frames) * width);

  std::vector<Pose> poses(in.frames);  // decoded lazily: only frames that get interpolated
  std::vector<bool> have(in.frames, false);
  auto pose = [&](int f) -> const Pose& {
    if (!have[f]) poses[f] = local_pose(in, f), have[f] = true;
    return poses[f];
  };

  for (int i = 0; i < out.frames; ++i) {
    double u = i * step;
    if (std::abs(u - std::round(u)) < 1e-6) u = std::round(u);  // on a source frame
    const int f0 = std::min(static_cast<int>(std::floor(u)), in.frames - 1);
    const double w = u - f0;
    if (w == 0 || f0 == in.frames - 1) {  // an original frame: copy it untouched
      std::memcpy(out.row(i), in.row(f0), width * sizeof(double));
      continue;
    }
    const Pose& a = pose(f0);
    const Pose& b = pose(f0 + 1);
    Pose p;
    p.resize(J);
    for (int j = 0; j < J; ++j) {
      p.rotation[j] = glm::slerp(a.rotation[j], b.rotation[j], w);
      p.position[j] = glm::mix(a.position[j], b.position[j], w);
    }
    set_local_pose(out, i, p);
  }
  return out;
}

Motion at_rate(const Motion& motion, double fps) {
  check(fps > 0 && std::isfinite(fps), "resample: frame rate must be positive");
  if (std::abs(motion.fps() - fps) > kSameRateTolerance * fps) return resample(motion, fps);
  Motion out = motion;
  out.frame_time = 1.0 / fps;
  return out;
}

}  // namespace casg::motion
