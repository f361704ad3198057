#include "motion/smplx.hpp"

#include <cmath>
#include <functional>

#include "core/error.hpp"
#include "io/npy.hpp"
#include "io/npz.hpp"
#include "motion/kinematics.hpp"

namespace casg::motion {

const std::array<const char*, kSmplxJoints> kSmplxJointNames = {"pelvis",
                                                                "left_hip",
                                                                "right_hip",
                                                                "spine1",
                                                                "left_knee",
                                                                "right_knee",
                                                                "spine2",
                                                                "left_ankle",
                                                                "right_ankle",
                                                                "spine3",
                                                                "left_foot",
                                                                "right_foot",
                                                                "neck",
                                                                "left_collar",
                                                                "right_collar",
                                                                "head",
                                                                "left_shoulder",
                                                                "right_shoulder",
                                                                "left_elbow",
                                                                "right_elbow",
                                                                "left_wrist",
                                                                "right_wrist",
                                                                "jaw",
                                                                "left_eye_smplhf",
                                                                "right_eye_smplhf",
                                                                "left_index1",
                                                                "left_index2",
                                                                "left_index3",
                                                                "left_middle1",
                                                                "left_middle2",
                                                                "left_middle3",
                                                                "left_pinky1",
                                                                "left_pinky2",
                                                                "left_pinky3",
                                                                "left_ring1",
                                                                "left_ring2",
                                                                "left_ring3",
                                                                "left_thumb1",
                                                                "left_thumb2",
                                                                "left_thumb3",
                                                                "right_index1",
                                                                "right_index2",
                                                                "right_index3",
                                                                "right_middle1",
                                                                "right_middle2",
                                                                "right_middle3",
                                                                "right_pinky1",
                                                                "right_pinky2",
                                                                "right_pinky3",
                                                                "right_ring1",
                                                                "right_ring2",
                                                                "right_ring3",
                                                                "right_thumb1",
                                                                "right_thumb2",
                                                                "right_thumb3"};

namespace {

std::string shape_str(const std::vector<int64_t>& shape) {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

// The array `name` of `npz`, checked to have `rank` dimensions and, where `want` is not -1, those
// sizes.
io::NpyArray shaped(const io::NpzFile& npz, const std::string& name, std::vector<int64_t> want) {
  io::NpyArray a = npz.array(name);
  bool ok = a.shape.size() == want.size();
  for (size_t i = 0; ok && i < want.size(); ++i) ok = want[i] < 0 || a.shape[i] == want[i];
  std::string expected = "[";
  for (size_t i = 0; i < want.size(); ++i)
    expected += (i ? ", " : "") + (want[i] < 0 ? std::string("*") : std::to_string(want[i]));
  check(ok, [&] {
    return npz.path().string() + ": " + name + " has shape " + shape_str(a.shape) + ", expected " +
           expected + "]";
  });
  return a;
}

bool all_finite(const std::vector<float>& v) {
  for (float x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

}  // namespace

SmplxModel::SmplxModel(const std::filesystem::path& path) : path_(path) {
  const io::NpzFile npz(path);
  const io::NpyArray v = shaped(npz, "v_template", {-1, 3});
  vertices_ = v.shape[0];
  check(vertices_ > 0, path.string() + ": v_template has no vertices");
  const io::NpyArray dirs = shaped(npz, "shapedirs", {vertices_, 3, -1});
  components_ = dirs.shape[2];
  shape_space_ = components_ >= 300 ? 300 : std::min<int64_t>(components_, 10);
  const io::NpyArray reg = shaped(npz, "J_regressor", {kSmplxJoints, vertices_});
  const io::NpyArray tree = shaped(npz, "kintree_table", {2, kSmplxJoints});
  check(all_finite(v.data) && all_finite(dirs.data) && all_finite(reg.data),
        path.string() + ": the body model holds a NaN or an infinity");
  v_template_ = v.data;
  shapedirs_ = dirs.data;
  j_regressor_ = reg.data;
  parents_.assign(kSmplxJoints, -1);
  for (int j = 0; j < kSmplxJoints; ++j) {
    // Row 0 holds the parents; the root's is -1 or, in files from SMPL's pickles, 2^32 - 1.
    const double p = tree.data[size_t(j)];
    if (j == 0) {
      check(p < 0 || p >= kSmplxJoints,
            path.string() + ": kintree_table gives the pelvis a parent");
      continue;
    }
    check(p >= 0 && p < j && p == std::floor(p), [&] {
      return path.string() + ": kintree_table: joint " + std::to_string(j) + " has parent " +
             std::to_string(p) + "; expected an earlier joint";
    });
    parents_[size_t(j)] = int(p);
  }
}

std::vector<glm::dvec3> SmplxModel::rest_joints(const std::vector<float>& betas) const {
  const int64_t n = std::min<int64_t>(int64_t(betas.size()), shape_space_);
  std::vector<double> shaped(v_template_.begin(), v_template_.end());
  for (int64_t vc = 0; vc < vertices_ * 3; ++vc) {
    const float* d = shapedirs_.data() + vc * components_;
    double s = 0;
    for (int64_t b = 0; b < n; ++b) s += double(d[b]) * betas[size_t(b)];
    shaped[size_t(vc)] += s;
  }
  std::vector<glm::dvec3> joints(kSmplxJoints, glm::dvec3(0.0));
  for (int j = 0; j < kSmplxJoints; ++j) {
    const float* w = j_regressor_.data() + int64_t(j) * vertices_;
    for (int64_t v = 0; v < vertices_; ++v)
      if (w[v] != 0.0f)
        joints[size_t(j)] +=
            double(w[v]) *
            glm::dvec3(shaped[size_t(3 * v)], shaped[size_t(3 * v + 1)], shaped[size_t(3 * v + 2)]);
  }
  return joints;
}

Skeleton smplx_skeleton(const SmplxModel& model, const std::vector<glm::dvec3>& rest,
                        std::vector<int>& order) {
  const std::vector<int>& parents = model.parents();
  std::vector<std::vector<int>> children(kSmplxJoints);
  for (int j = 1; j < kSmplxJoints; ++j) children[size_t(parents[size_t(j)])].push_back(j);
  order.clear();
  std::vector<int> at(kSmplxJoints, -1);  // model joint -> skeleton joint
  std::function<void(int)> visit = [&](int j) {
    at[size_t(j)] = int(order.size());
    order.push_back(j);
    for (int c : children[size_t(j)]) visit(c);
  };
  visit(0);
  Skeleton sk;
  for (int j : order) {
    Joint joint;
    joint.name = kSmplxJointNames[size_t(j)];
    const int p = parents[size_t(j)];
    joint.parent = p < 0 ? -1 : at[size_t(p)];
    joint.offset = 100.0 * (p < 0 ? rest[size_t(j)] : rest[size_t(j)] - rest[size_t(p)]);
    joint.channels = zyx_channels(p < 0);
    sk.joints.push_back(joint);
  }
  sk.finish();
  return sk;
}

std::vector<float> read_betas(const std::filesystem::path& path) {
  const io::NpzFile npz(path);
  const io::NpyArray betas = npz.array("betas");
  check(betas.shape.size() == 1 || (betas.shape.size() == 2 && betas.shape[0] == 1), [&] {
    return path.string() + ": betas has shape " + shape_str(betas.shape) + ", expected [B]";
  });
  check(all_finite(betas.data), path.string() + ": a NaN or an infinity in betas");
  return betas.data;
}

Motion read_beat2_take(const std::filesystem::path& path, const SmplxModel& model) {
  const io::NpzFile npz(path);
  const std::string name = path.string();
  const io::NpyArray poses = shaped(npz, "poses", {-1, 3 * kSmplxJoints});
  const int64_t T = poses.shape[0];
  const io::NpyArray trans = shaped(npz, "trans", {T, 3});
  const std::vector<float> betas = read_betas(path);
  const io::NpyArray rate = npz.array("mocap_frame_rate");
  check(rate.data.size() == 1 && std::isfinite(rate.data[0]) && rate.data[0] >= 1 &&
            rate.data[0] <= 1000,
        name + ": mocap_frame_rate is not one rate between 1 and 1000 fps");
  check(T >= 1, name + ": no frames");
  check(all_finite(poses.data) && all_finite(trans.data),
        name + ": a NaN or an infinity in poses or trans");

  const std::vector<glm::dvec3> rest = model.rest_joints(betas);
  Motion m;
  std::vector<int> order;
  m.skeleton = smplx_skeleton(model, rest, order);
  m.frame_time = 1.0 / rate.data[0];
  m.frames = int(T);
  m.values.assign(size_t(T) * size_t(m.skeleton.channel_count), 0.0);
  Pose local;
  local.resize(kSmplxJoints);
  for (int64_t f = 0; f < T; ++f) {
    const float* row = poses.data.data() + f * 3 * kSmplxJoints;
    for (int k = 0; k < kSmplxJoints; ++k) {
      const float* aa = row + 3 * order[size_t(k)];
      local.rotation[size_t(k)] = quat_exp(glm::dvec3(aa[0], aa[1], aa[2]));
      local.position[size_t(k)] = m.skeleton.joints[size_t(k)].offset;
    }
    const float* t = trans.data.data() + f * 3;
    local.position[0] = 100.0 * (rest[0] + glm::dvec3(t[0], t[1], t[2]));
    set_local_pose(m, int(f), local);
  }
  return m;
}

std::vector<int> smplx_joints_in(const Skeleton& sk, const std::string& name) {
  std::vector<int> joint(kSmplxJoints);
  for (int j = 0; j < kSmplxJoints; ++j) {
    joint[size_t(j)] = sk.find(kSmplxJointNames[size_t(j)]);
    check(joint[size_t(j)] >= 0, [&] {
      return name + ": not on the SMPL-X skeleton (no joint '" + kSmplxJointNames[size_t(j)] + "')";
    });
  }
  check(sk.joints[size_t(joint[0])].parent < 0, name + ": 'pelvis' is not the root");
  return joint;
}

Beat2Arrays beat2_arrays(const Motion& m, const std::string& name) {
  const std::vector<int> joint = smplx_joints_in(m.skeleton, name);  // model joint -> the motion's
  const int root = joint[0];
  Beat2Arrays a;
  a.frames = m.frames;
  a.poses.resize(size_t(m.frames) * 3 * kSmplxJoints);
  a.trans.resize(size_t(m.frames) * 3);
  const glm::dvec3 offset = m.skeleton.joints[size_t(root)].offset;
  for (int f = 0; f < m.frames; ++f) {
    const Pose local = local_pose(m, f);
    for (int j = 0; j < kSmplxJoints; ++j) {
      const glm::dvec3 aa = quat_log(local.rotation[size_t(joint[size_t(j)])]);
      for (int c = 0; c < 3; ++c)
        a.poses[size_t(f) * 3 * kSmplxJoints + size_t(3 * j + c)] = float(aa[c]);
    }
    const glm::dvec3 t = (local.position[size_t(root)] - offset) / 100.0;
    for (int c = 0; c < 3; ++c) a.trans[size_t(f) * 3 + size_t(c)] = t[c];
  }
  return a;
}

void write_beat2_npz(const std::filesystem::path& path, const Motion& m,
                     const std::vector<float>& betas) {
  const Beat2Arrays a = beat2_arrays(m, path.string());
  const auto bytes = [](const auto& v) {
    return std::string_view(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(v[0]));
  };
  // numpy's '<U' strings: UTF-32LE code points, as many as the dtype says.
  const auto utf32 = [](const std::string& s) {
    std::string out;
    for (char c : s) out += std::string{c, '\0', '\0', '\0'};
    return out;
  };
  const std::vector<double> expressions(size_t(a.frames) * 100, 0.0);
  const int32_t rate = int32_t(std::lround(m.fps()));
  const std::string model = "smplx2020", gender = "neutral";
  io::write_npz(
      path,
      {
          {"betas", io::npy_bytes({int64_t(betas.size())}, "<f4", 4, bytes(betas))},
          {"poses", io::npy_bytes({a.frames, 3 * kSmplxJoints}, "<f4", 4, bytes(a.poses))},
          {"expressions", io::npy_bytes({a.frames, 100}, "<f8", 8, bytes(expressions))},
          {"trans", io::npy_bytes({a.frames, 3}, "<f8", 8, bytes(a.trans))},
          {"model",
           io::npy_bytes({}, "<U" + std::to_string(model.size()), 4 * model.size(), utf32(model))},
          {"gender", io::npy_bytes({}, "<U" + std::to_string(gender.size()), 4 * gender.size(),
                                   utf32(gender))},
          {"mocap_frame_rate",
           io::npy_bytes({}, "<i4", 4, std::string_view(reinterpret_cast<const char*>(&rate), 4))},
      });
}

}  // namespace casg::motion
