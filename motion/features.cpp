#include "motion/features.hpp"

#include <cmath>
#include <limits>
#include <string>

#include "core/error.hpp"
#include "core/finite.hpp"

namespace casg::motion {

FeatureLayout FeatureLayout::encoder(int J) {
  FeatureLayout l;
  l.kind = Kind::Encoder;
  l.joints = J;
  l.root_velocity = 0;
  l.root_angular_velocity = 3;
  l.positions = 6;
  l.rotations = l.positions + 3 * J;
  l.velocities = l.rotations + 6 * J;
  l.angular_velocities = l.velocities + 3 * J;
  l.dims = l.angular_velocities + 3 * J;
  return l;
}

FeatureLayout FeatureLayout::prediction(int J) {
  FeatureLayout l = encoder(J);
  l.kind = Kind::Prediction;
  constexpr int shift = 9;  // root_position 3 + root_rotation 6 come first
  l.root_position = 0;
  l.root_rotation = 3;
  l.root_velocity += shift;
  l.root_angular_velocity += shift;
  l.positions += shift;
  l.rotations += shift;
  l.velocities += shift;
  l.angular_velocities += shift;
  l.dims += shift;
  return l;
}

FeatureLayout FeatureLayout::for_dims(int dims, int J) {
  if (dims == encoder(J).dims) return encoder(J);
  if (dims == prediction(J).dims) return prediction(J);
  fail("features have " + std::to_string(dims) + " values a frame; a " + std::to_string(J) +
       "-joint skeleton needs " + std::to_string(encoder(J).dims) + " (encoder layout) or " +
       std::to_string(prediction(J).dims) + " (prediction layout)");
}

FeatureLayout::Kind FeatureLayout::kind_from_name(const std::string& name) {
  if (name == "encoder") return Kind::Encoder;
  if (name == "prediction") return Kind::Prediction;
  fail("unknown feature layout '" + name + "' (encoder or prediction)");
}

std::vector<FeatureGroup> FeatureLayout::groups() const {
  std::vector<FeatureGroup> g;
  if (has_root_pose()) {
    g.push_back({"root_position", root_position, 3, 0});
    g.push_back({"root_rotation", root_rotation, 6, 0});
  }
  g.push_back({"root_velocity", root_velocity, 3, 0});
  g.push_back({"root_angular_velocity", root_angular_velocity, 3, 0});
  g.push_back({"positions", positions, 3 * joints, 3});
  g.push_back({"rotations", rotations, 6 * joints, 6});
  g.push_back({"velocities", velocities, 3 * joints, 3});
  g.push_back({"angular_velocities", angular_velocities, 3 * joints, 3});
  return g;
}

RootState integrate_root(const RootState& prev, const glm::dvec3& velocity,
                         const glm::dvec3& angular_velocity, double dt) {
  RootState next;
  next.position = prev.position + prev.rotation * (velocity * dt);
  next.rotation = glm::normalize(prev.rotation * quat_exp(angular_velocity * dt));
  return next;
}

namespace {

int resolve_joint(const Skeleton& sk, const std::string& wanted, const char* fallback,
                  const char* what) {
  if (!wanted.empty()) {
    const int j = sk.find(wanted);
    check(j >= 0, std::string(what) + " '" + wanted + "' is not a joint of this skeleton");
    return j;
  }
  const int j = sk.find(fallback);
  return j >= 0 ? j : 0;
}

// A double beyond float's range becomes a signed infinity explicitly (the bare conversion is
// undefined), for encode_features' finite check to refuse.
float to_feature(double v) {
  constexpr double kMax = std::numeric_limits<float>::max();
  if (std::abs(v) > kMax) return v > 0 ? INFINITY : -INFINITY;
  return static_cast<float>(v);
}

void put3(float* dst, const glm::dvec3& v) {
  for (int n = 0; n < 3; ++n) dst[n] = to_feature(v[n]);
}

// The 2-axis form of a rotation back to a quaternion; two axes that are zero or parallel span
// no rotation (Gram-Schmidt divides by zero), refused naming the joint instead of decoding NaN.
glm::dquat feature_rotation(const float* two_axis_features, const std::string& joint) {
  double two_axis[6];
  for (int n = 0; n < 6; ++n) two_axis[n] = two_axis_features[n];
  const glm::dquat q = two_axis_to_quat(two_axis);
  check(std::isfinite(q.w) && std::isfinite(q.x) && std::isfinite(q.y) && std::isfinite(q.z),
        [&] { return joint + ": the rotation's two axes are zero, parallel or not finite"; });
  return q;
}

glm::dvec3 get3(const float* src) { return glm::dvec3(src[0], src[1], src[2]); }

}  // namespace

std::vector<RootState> root_trajectory(const Motion& m, const RootOptions& options) {
  const Skeleton& sk = m.skeleton;
  check(sk.size() > 0, "motion has no joints");
  const int root_joint = resolve_joint(sk, options.root_joint, "Spine2", "root joint");
  const int dir_joint = resolve_joint(sk, options.direction_joint, "Hips", "direction joint");
  std::vector<RootState> roots(m.frames);
  Pose world;
  for (int f = 0; f < m.frames; ++f) {
    forward_kinematics(sk, local_pose(m, f), world);
    roots[f].position = world.position[root_joint] * glm::dvec3(1, 0, 1);
    roots[f].rotation = yaw_from_direction(world.rotation[dir_joint] * glm::dvec3(0, 0, 1));
  }
  return roots;
}

FeatureClip encode_features(const Motion& m, const RootOptions& options, FeatureLayout::Kind kind) {
  const Skeleton& sk = m.skeleton;
  const int J = sk.size(), T = m.frames;
  FeatureClip clip;
  clip.layout = kind == FeatureLayout::Kind::Encoder ? FeatureLayout::encoder(J)
                                                     : FeatureLayout::prediction(J);
  clip.frames = T;
  clip.frame_time = m.frame_time;
  clip.root_joint = sk.joints[resolve_joint(sk, options.root_joint, "Spine2", "root joint")].name;
  clip.direction_joint =
      sk.joints[resolve_joint(sk, options.direction_joint, "Hips", "direction joint")].name;
  const FeatureLayout& L = clip.layout;
  clip.data.assign(static_cast<size_t>(T) * L.dims, 0.0f);
  if (T == 0) return clip;

  const std::vector<RootState> roots = root_trajectory(m, options);
  clip.start = roots[0];
  const double dt = m.frame_time;

  // Local poses with joint 0 moved into root space.
  std::vector<Pose> local(T);
  for (int f = 0; f < T; ++f) {
    local[f] = local_pose(m, f);
    const glm::dquat inv_root = glm::inverse(roots[f].rotation);
    local[f].rotation[0] = inv_root * local[f].rotation[0];
    local[f].position[0] = inv_root * (local[f].position[0] - roots[f].position);
  }

  for (int f = 0; f < T; ++f) {
    float* row = clip.data.data() + static_cast<size_t>(f) * L.dims;
    // Velocities look back one frame; frame 0 borrows frame 1's (a lone frame has none).
    const int b = f > 0 ? f : (T > 1 ? 1 : 0);
    const int a = b > 0 ? b - 1 : 0;
    if (L.has_root_pose()) {
      put3(row + L.root_position, roots[f].position);
      double two_axis[6];
      quat_to_two_axis(roots[f].rotation, two_axis);
      for (int n = 0; n < 6; ++n) row[L.root_rotation + n] = static_cast<float>(two_axis[n]);
    }
    const glm::dquat inv_prev = glm::inverse(roots[a].rotation);
    put3(row + L.root_velocity, inv_prev * (roots[b].position - roots[a].position) / dt);
    put3(row + L.root_angular_velocity, quat_log(inv_prev * roots[b].rotation) / dt);
    for (int j = 0; j < J; ++j) {
      put3(row + L.position(j), local[f].position[j]);
      double two_axis[6];
      quat_to_two_axis(local[f].rotation[j], two_axis);
      for (int n = 0; n < 6; ++n) row[L.rotation(j) + n] = static_cast<float>(two_axis[n]);
      put3(row + L.velocity(j), (local[b].position[j] - local[a].position[j]) / dt);
      put3(row + L.angular_velocity(j),
           quat_log(local[b].rotation[j] * glm::inverse(local[a].rotation[j])) / dt);
    }
  }
  // Finite BVH values can still give features beyond float32 (a position of 1e308, or its
  // velocity): refused here rather than written as inf.
  check_finite_rows(clip.data, size_t(L.dims), "features", "frame", "feature");
  return clip;
}

Pose decode_pose(const float* row, const FeatureLayout& L, const Skeleton& sk,
                 const RootState& root) {
  const int J = sk.size();
  check(L.joints == J, "features are for " + std::to_string(L.joints) +
                           " joints, the skeleton has " + std::to_string(J));
  Pose p;
  p.resize(J);
  for (int j = 0; j < J; ++j) {
    p.rotation[j] = feature_rotation(row + L.rotation(j), "joint " + sk.joints[j].name);
    const glm::dvec3 pos = get3(row + L.position(j));
    p.position[j] = sk.joints[j].has_position() || j == 0 ? pos : sk.joints[j].offset;
  }
  p.rotation[0] = root.rotation * p.rotation[0];
  p.position[0] = root.position + root.rotation * p.position[0];
  return p;
}

Motion decode_features(const float* data, int frames, const FeatureLayout& L, const Skeleton& sk,
                       double frame_time, const RootState& start, bool use_predicted_root) {
  check(frame_time > 0, "decode: frame time must be positive");
  Motion m;
  m.skeleton = sk;
  m.frame_time = frame_time;
  m.frames = frames;
  m.values.assign(static_cast<size_t>(frames) * sk.channel_count, 0.0);
  RootState root = start;
  for (int f = 0; f < frames; ++f) {
    const float* row = data + static_cast<size_t>(f) * L.dims;
    try {
      if (L.has_root_pose() && use_predicted_root) {
        root.position = get3(row + L.root_position);
        root.rotation = feature_rotation(row + L.root_rotation, "the root");
      } else if (f > 0) {
        root = integrate_root(root, get3(row + L.root_velocity),
                              get3(row + L.root_angular_velocity), frame_time);
      }
      set_local_pose(m, f, decode_pose(row, L, sk, root));
    } catch (const Error& e) {
      fail("frame " + std::to_string(f) + ", " + e.what());
    }
  }
  return m;
}

Motion decode_features(const FeatureClip& clip, const Skeleton& sk) {
  return decode_features(clip.data.data(), clip.frames, clip.layout, sk, clip.frame_time,
                         clip.start);
}

}  // namespace casg::motion
