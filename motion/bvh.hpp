#pragma once
// BVH skeletons and motions, kept exactly as the file has them: any joint names and count,
// each joint's own channels in its own order (positions optional), End Sites, and one row of
// channel values (degrees / file units) per frame. Joints are stored in file order, so a
// parent always comes before its children.
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <glm/glm.hpp>

#include "motion/rotations.hpp"

namespace casg::motion {

enum class Channel { Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation };

std::string channel_name(Channel c);

// The channels ZEGGS, BEAT and SMPL-X exports give a joint: Zrotation Yrotation Xrotation, after
// Xposition Yposition Zposition on the root.
std::vector<Channel> zyx_channels(bool root);

struct Joint {
  std::string name;
  int parent = -1;
  glm::dvec3 offset{0.0};
  std::vector<Channel> channels;  // in file order
  int first_channel = 0;          // index of channels[0] within a frame row
  bool has_end_site = false;
  glm::dvec3 end_site{0.0};

  // Derived from channels by Skeleton::finish(): where each value sits in a frame row.
  int position_index[3] = {-1, -1, -1};  // X, Y, Z position channel, -1 when absent
  int rotation_index[3] = {-1, -1, -1};  // rotation channels in file (= product) order
  EulerOrder rotation_order = EulerOrder::ZYX;
  bool has_position() const { return position_index[0] >= 0; }
  bool has_rotation() const { return rotation_index[0] >= 0; }
};

struct Skeleton {
  std::vector<Joint> joints;
  int channel_count = 0;

  int find(std::string_view name) const;  // -1 when absent
  int size() const { return static_cast<int>(joints.size()); }
  // Fills first_channel and the derived indices; channel sets must be 0 or 3 positions and
  // 0 or 3 rotations, each axis once (checked by the reader with file and line).
  void finish();
};

struct Motion {
  Skeleton skeleton;
  double frame_time = 1.0 / 30.0;  // seconds
  int frames = 0;
  std::vector<double> values;  // frames * skeleton.channel_count, row-major

  double fps() const { return 1.0 / frame_time; }
  double duration() const { return frames * frame_time; }
  double* row(int frame) {
    return values.data() + static_cast<size_t>(frame) * skeleton.channel_count;
  }
  const double* row(int frame) const {
    return values.data() + static_cast<size_t>(frame) * skeleton.channel_count;
  }
};

// Errors name the file (or `name`) and the line: "walk.bvh:12: unknown channel 'Wrotation'".
Motion read_bvh(const std::filesystem::path& path);
Motion parse_bvh(std::string_view text, const std::string& name);

// decimals < 0 (the default) prints every number in the shortest form that reads back as the
// same double, so a file read and written back keeps every value exactly; decimals 0 to
// kMaxBvhDecimals prints fixed decimals (6 is the usual BVH precision, for computed motion). The
// frame time is always printed exactly. Nothing a reader could not read back is written: more
// decimals, or a NaN or infinite value, fail naming the frame, channel and joint (write_bvh puts
// the path in front). write_bvh writes atomically.
// A double carries 17 significant digits: more decimals than that print only noise.
inline constexpr int kMaxBvhDecimals = 17;
std::string format_bvh(const Motion& motion, int decimals = -1);
// What every motion writer (BVH, glTF) checks first: a positive frame time, finite offsets and
// channel values; fails at the first bad value "frame 12, channel 3 (Hips Zrotation) is nan".
void check_finite_motion(const Motion& motion);
void write_bvh(const std::filesystem::path& path, const Motion& motion, int decimals = -1);

}  // namespace casg::motion
