#include "motion/gltf.hpp"

#include <assimp/scene.h>
#include <assimp/Exporter.hpp>

#include <memory>

#include "core/error.hpp"
#include "io/atomic_file.hpp"
#include "motion/kinematics.hpp"

namespace casg::motion {

namespace {

aiVector3D scaled(const glm::dvec3& v, double s) {
  return aiVector3D(float(v.x * s), float(v.y * s), float(v.z * s));
}

aiNode* make_node(const std::string& name, const aiVector3D& translation) {
  auto* node = new aiNode(name);
  aiMatrix4x4::Translation(translation, node->mTransformation);
  return node;
}

// The joint tree, parents before children as the skeleton stores them. aiScene owns the nodes.
aiNode* joint_nodes(const Skeleton& skeleton, double s) {
  std::vector<aiNode*> nodes;
  std::vector<std::vector<aiNode*>> children(skeleton.joints.size());
  for (const Joint& j : skeleton.joints) nodes.push_back(make_node(j.name, scaled(j.offset, s)));
  for (size_t i = 0; i < skeleton.joints.size(); ++i) {
    const Joint& j = skeleton.joints[i];
    if (j.parent >= 0) children[size_t(j.parent)].push_back(nodes[i]);
    if (j.has_end_site) children[i].push_back(make_node(j.name + "_end", scaled(j.end_site, s)));
  }
  for (size_t i = 0; i < nodes.size(); ++i)
    if (!children[i].empty())
      nodes[i]->addChildren(unsigned(children[i].size()), children[i].data());
  return nodes[0];
}

aiAnimation* joint_animation(const Motion& motion, double s) {
  const int n_joints = motion.skeleton.size();
  auto* anim = new aiAnimation();
  anim->mName = "motion";
  anim->mTicksPerSecond = motion.fps();
  anim->mDuration = double(std::max(motion.frames - 1, 0));
  anim->mNumChannels = unsigned(n_joints);
  anim->mChannels = new aiNodeAnim*[size_t(n_joints)];
  for (int j = 0; j < n_joints; ++j) {
    auto* ch = anim->mChannels[j] = new aiNodeAnim();
    ch->mNodeName = motion.skeleton.joints[size_t(j)].name;
    ch->mNumPositionKeys = ch->mNumRotationKeys = unsigned(motion.frames);
    ch->mPositionKeys = new aiVectorKey[size_t(motion.frames)];
    ch->mRotationKeys = new aiQuatKey[size_t(motion.frames)];
    ch->mNumScalingKeys = 1;
    ch->mScalingKeys = new aiVectorKey[1];
    ch->mScalingKeys[0] = aiVectorKey(0.0, aiVector3D(1, 1, 1));
  }
  for (int f = 0; f < motion.frames; ++f) {
    const Pose pose = local_pose(motion, f);
    for (int j = 0; j < n_joints; ++j) {
      const glm::dquat& q = pose.rotation[size_t(j)];
      anim->mChannels[j]->mPositionKeys[f] =
          aiVectorKey(double(f), scaled(pose.position[size_t(j)], s));
      anim->mChannels[j]->mRotationKeys[f] =
          aiQuatKey(double(f), aiQuaternion(float(q.w), float(q.x), float(q.y), float(q.z)));
    }
  }
  return anim;
}

}  // namespace

std::string format_glb(const Motion& motion, double metres_per_unit) {
  check(motion.skeleton.size() > 0 && motion.frames > 0,
        "glTF export: the motion has no joints or no frames");
  check_finite_motion(motion);
  aiScene scene;
  scene.mRootNode = joint_nodes(motion.skeleton, metres_per_unit);
  scene.mNumAnimations = 1;
  scene.mAnimations = new aiAnimation* [1] { joint_animation(motion, metres_per_unit) };
  // The glTF 2 exporter expects a material table, even for a scene without meshes.
  scene.mNumMaterials = 1;
  scene.mMaterials = new aiMaterial* [1] { new aiMaterial() };
  Assimp::Exporter exporter;
  const aiExportDataBlob* blob = exporter.ExportToBlob(&scene, "glb2");
  check(blob != nullptr, std::string("glTF export failed: ") + exporter.GetErrorString());
  return std::string(static_cast<const char*>(blob->data), blob->size);
}

void write_glb(const std::filesystem::path& path, const Motion& motion, double metres_per_unit) {
  std::string bytes;
  try {
    bytes = format_glb(motion, metres_per_unit);
  } catch (const Error& e) {
    fail(path.string() + ": " + e.what());
  }
  io::write_file_atomic(path, bytes);
}

}  // namespace casg::motion
