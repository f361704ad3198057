#include "motion/kinematics.hpp"

#include <cmath>

namespace casg::motion {

Pose local_pose(const Motion& m, int frame) {
  const Skeleton& sk = m.skeleton;
  const double* row = m.row(frame);
  Pose p;
  p.resize(sk.size());
  for (int j = 0; j < sk.size(); ++j) {
    const Joint& joint = sk.joints[j];
    p.position[j] = joint.has_position()
                        ? glm::dvec3(row[joint.position_index[0]], row[joint.position_index[1]],
                                     row[joint.position_index[2]])
                        : joint.offset;
    if (joint.has_rotation())
      p.rotation[j] =
          euler_to_quat(glm::dvec3(row[joint.rotation_index[0]], row[joint.rotation_index[1]],
                                   row[joint.rotation_index[2]]),
                        joint.rotation_order);
  }
  return p;
}

namespace {

// a moved by whole turns to lie nearest `previous`.
double nearest_turn(double a, double previous) {
  return a - 360.0 * std::round((a - previous) / 360.0);
}

}  // namespace

void set_local_pose(Motion& m, int frame, const Pose& local) {
  const Skeleton& sk = m.skeleton;
  double* row = m.row(frame);
  const double* prev = frame > 0 ? m.row(frame - 1) : nullptr;
  for (int j = 0; j < sk.size(); ++j) {
    const Joint& joint = sk.joints[j];
    if (joint.has_position())
      for (int n = 0; n < 3; ++n) row[joint.position_index[n]] = local.position[j][n];
    if (!joint.has_rotation()) continue;
    const glm::dvec3 e = quat_to_euler(local.rotation[j], joint.rotation_order);
    for (int n = 0; n < 3; ++n) {
      row[joint.rotation_index[n]] =
          prev ? nearest_turn(e[n], prev[joint.rotation_index[n]]) : e[n];
    }
  }
}

void continue_rotations(Motion& m, const double* previous_row) {
  if (m.frames == 0) return;
  for (const Joint& joint : m.skeleton.joints) {
    if (!joint.has_rotation()) continue;
    for (int n = 0; n < 3; ++n) {
      const int c = joint.rotation_index[n];
      const double shift = nearest_turn(m.row(0)[c], previous_row[c]) - m.row(0)[c];
      for (int f = 0; f < m.frames; ++f) m.row(f)[c] += shift;
    }
  }
}

void ChunkAngles::join(Motion& chunk) {
  if (chunk.frames == 0) return;
  if (!last_row_.empty()) continue_rotations(chunk, last_row_.data());
  const double* last = chunk.row(chunk.frames - 1);
  last_row_.assign(last, last + chunk.skeleton.channel_count);
}

void forward_kinematics(const Skeleton& sk, const Pose& local, Pose& world) {
  world.rotation.resize(sk.size());
  world.position.resize(sk.size());
  for (int j = 0; j < sk.size(); ++j) {
    const int p = sk.joints[j].parent;
    if (p < 0) {
      world.rotation[j] = local.rotation[j];
      world.position[j] = local.position[j];
    } else {
      world.rotation[j] = world.rotation[p] * local.rotation[j];
      world.position[j] = world.position[p] + world.rotation[p] * local.position[j];
    }
  }
}

std::vector<glm::dvec3> world_positions(const Motion& m) {
  const int J = m.skeleton.size();
  std::vector<glm::dvec3> out(static_cast<size_t>(m.frames) * J);
  Pose world;
  for (int f = 0; f < m.frames; ++f) {
    forward_kinematics(m.skeleton, local_pose(m, f), world);
    std::copy(world.position.begin(), world.position.end(),
              out.begin() + static_cast<size_t>(f) * J);
  }
  return out;
}

}  // namespace casg::motion
