#pragma once
// SMPL-X skeletons (Pavlakos et al., CVPR 2019) and BEAT2 takes, whose motion is SMPL-X
// axis-angle: turned into a skeleton and local rotations like any BVH, so the same features,
// training and generation serve them. The body model cannot ship with casg (its licence): the
// user gives the SMPLX_*.npz they downloaded from smpl-x.is.tue.mpg.de.
//
// The skeleton (units: centimetres, as BEAT's BVH; SMPL-X's own are metres; y up):
//   rest joints  J = J_regressor (v_template + shapedirs[:, :, :n] betas[:n]), n = min(the take's
//                betas, the model's shape space: 300 where shapedirs has 300 or more components,
//                the 2020 models' layout with the face's expression space after them; else 10),
//                as smplx's SMPLX layer shapes its template (expressions left out: they move
//                only the jaw and eye joints, by the face, and vary every frame);
//   joints       the 55 of SMPL-X (body 22, jaw, 2 eyes, 15 a hand) in depth-first order of
//                kintree_table (a BVH file's order: the writer nests them), named as smplx's
//                JOINT_NAMES; every joint three rotation channels Z Y X, the root also three
//                positions: (J[0] + trans) x 100, where SMPL-X puts the pelvis;
//   rotations    each joint's axis-angle `poses` triple (radians), parent-relative.
#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "motion/bvh.hpp"

namespace casg::motion {

constexpr int kSmplxJoints = 55;
// smplx's JOINT_NAMES[0:55], in the model's joint order.
extern const std::array<const char*, kSmplxJoints> kSmplxJointNames;

// The parts of the body model that the skeleton needs, read once.
class SmplxModel {
 public:
  // Reads v_template [V, 3], shapedirs [V, 3, C], J_regressor [55, V] and kintree_table [2, 55];
  // fails naming the file and the array that is missing or of the wrong shape, and refuses a
  // joint tree whose parents do not precede their children.
  explicit SmplxModel(const std::filesystem::path& npz);

  // Rest joint positions (metres, the model's joint order) of the template shaped by `betas`.
  std::vector<glm::dvec3> rest_joints(const std::vector<float>& betas) const;
  const std::vector<int>& parents() const { return parents_; }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
  int64_t vertices_ = 0, components_ = 0, shape_space_ = 0;
  std::vector<float> v_template_, shapedirs_, j_regressor_;
  std::vector<int> parents_;
};

// The skeleton above for rest joints `rest` (metres, model order), and where each model joint
// went in it: order[k] = the model joint at skeleton joint k.
Skeleton smplx_skeleton(const SmplxModel& model, const std::vector<glm::dvec3>& rest,
                        std::vector<int>& order);

// A BEAT2 take (smplxflame_30/*.npz: poses [T, 165], trans [T, 3], betas [B],
// mocap_frame_rate) on its own shaped skeleton, at its own rate. Errors name the file.
Motion read_beat2_take(const std::filesystem::path& npz, const SmplxModel& model);

// A take's betas (BEAT2's npz: the speaker's body shape); errors name the file.
std::vector<float> read_betas(const std::filesystem::path& npz);

// Where each SMPL-X joint (model order) is in `sk`, by name; fails naming `name` when one is
// missing or the pelvis is not the root.
std::vector<int> smplx_joints_in(const Skeleton& sk, const std::string& name);

// The way back, for a motion on an SMPL-X skeleton (one read_beat2_take made, or a model's
// output on it; joints found by name, so any order): poses [T, 165], the axis-angle of each
// joint's local rotation in the model's order, and trans [T, 3], the root's position less its
// offset, in metres. Fails naming `name` when a joint of SMPL-X is missing.
struct Beat2Arrays {
  int64_t frames = 0;
  std::vector<float> poses;
  std::vector<double> trans;
};
Beat2Arrays beat2_arrays(const Motion& m, const std::string& name);

// A BEAT2-style npz, as EMAGE's tools read it: poses, trans, the given betas, expressions
// (zeros [T, 100]: casg makes no face), mocap_frame_rate (the motion's, rounded), model
// "smplx2020", gender "neutral". Written whole or not at all.
void write_beat2_npz(const std::filesystem::path& path, const Motion& m,
                     const std::vector<float>& betas);

}  // namespace casg::motion
