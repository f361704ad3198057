#pragma once
// A BVH motion as a glTF 2.0 binary (.glb) for engines and DCC tools that do not read BVH
// (Unity without a plug-in, three.js, Godot): one node per joint (End Sites as leaf nodes), the
// rest pose in the nodes' translations, and one animation with a translation and a rotation key
// per joint per frame (the local pose of motion/kinematics.hpp, so every channel order comes out
// the same). glTF is in metres: lengths are multiplied by metres_per_unit (0.01 for a BVH in
// centimetres). Written through Assimp's glTF 2 exporter, atomically; a NaN or infinite value is
// refused first (check_finite_motion), the path in front.
#include <filesystem>
#include <string>

#include "motion/bvh.hpp"

namespace casg::motion {

std::string format_glb(const Motion& motion, double metres_per_unit);
void write_glb(const std::filesystem::path& path, const Motion& motion, double metres_per_unit);

}  // namespace casg::motion
