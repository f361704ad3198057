#include "motion/feature_file.hpp"

#include <nlohmann/json.hpp>

#include "core/error.hpp"
#include "core/finite.hpp"
#include "io/atomic_file.hpp"
#include "io/json_value.hpp"
#include "io/npy.hpp"

namespace casg::motion {

std::filesystem::path sidecar_path(const std::filesystem::path& npy) {
  std::filesystem::path p = npy;
  return p.replace_extension(".json");
}

void save_features(const std::filesystem::path& npy, const FeatureClip& clip, const Skeleton& sk,
                   const std::string& source) {
  nlohmann::json j;
  j["format"] = "casg-motion-features";
  j["version"] = 1;
  j["layout"] = clip.layout.name();
  j["joints"] = clip.layout.joints;
  j["dims"] = clip.layout.dims;
  j["frames"] = clip.frames;
  j["fps"] = 1.0 / clip.frame_time;
  j["frame_time"] = clip.frame_time;
  j["root_joint"] = clip.root_joint;
  j["direction_joint"] = clip.direction_joint;
  const auto& r = clip.start;
  j["root_start"] = {{"position", {r.position.x, r.position.y, r.position.z}},
                     {"rotation", {r.rotation.w, r.rotation.x, r.rotation.y, r.rotation.z}}};
  std::vector<std::string> names;
  for (const Joint& joint : sk.joints) names.push_back(joint.name);
  j["joint_names"] = names;
  for (const FeatureGroup& g : clip.layout.groups())
    j["groups"].push_back(
        {{"name", g.name}, {"offset", g.offset}, {"size", g.size}, {"per_joint", g.per_joint}});
  if (!source.empty()) j["source"] = source;
  // The data first: a sidecar never describes an array that is not there.
  io::write_npy(npy, {clip.frames, clip.layout.dims}, clip.data.data());
  io::write_file_atomic(sidecar_path(npy), j.dump(2) + "\n");
}

LoadedFeatures load_features(const std::filesystem::path& npy, int joints,
                             double fallback_frame_time) {
  const std::string name = npy.string();
  const std::string bytes = io::read_file(npy);
  // Features are floats: an integer array read as float would decode garbage without a word.
  check(io::parse_npy_header(bytes, name).kind == 'f',
        name + ": features must be float32 or float64, not an integer array");
  io::NpyArray a = io::parse_npy(bytes, name);
  check(a.shape.size() == 2, name + ": features must be a 2-D array [frames, dims]");
  LoadedFeatures out;
  FeatureClip& clip = out.clip;
  clip.frames = static_cast<int>(a.shape[0]);
  const int dims = static_cast<int>(a.shape[1]);
  clip.frame_time = fallback_frame_time;
  const auto side = sidecar_path(npy);
  if (std::filesystem::exists(side)) {
    const std::string sname = side.string();
    out.has_sidecar = true;
    try {
      const nlohmann::json j = nlohmann::json::parse(io::read_file(side));
      check(j.value("format", "") == "casg-motion-features",
            sname + ": not a casg feature sidecar");
      const int sj = io::json_as<int>(j.at("joints"), sname + ": joints");
      check(sj == joints, sname + ": features are for " + std::to_string(sj) +
                              " joints, the skeleton has " + std::to_string(joints));
      clip.layout = j.at("layout") == "prediction" ? FeatureLayout::prediction(sj)
                                                   : FeatureLayout::encoder(sj);
      check(clip.layout.dims == dims, sname + ": says " + std::to_string(clip.layout.dims) +
                                          " dims, " + name + " has " + std::to_string(dims));
      // The width the sidecar records, when it records one, must be the array's too.
      if (j.contains("dims")) {
        const int said = io::json_as<int>(j.at("dims"), sname + ": dims");
        check(said == dims, sname + ": says dims " + std::to_string(said) + ", " + name + " has " +
                                std::to_string(dims));
      }
      clip.frame_time = io::json_as<double>(j.at("frame_time"), sname + ": frame_time");
      check(clip.frame_time > 0, sname + ": frame_time must be positive");
      clip.root_joint = j.value("root_joint", "");
      clip.direction_joint = j.value("direction_joint", "");
      const auto& p = j.at("root_start").at("position");
      const auto& q = j.at("root_start").at("rotation");
      clip.start.position = {p.at(0), p.at(1), p.at(2)};
      clip.start.rotation = glm::normalize(glm::dquat(q.at(0), q.at(1), q.at(2), q.at(3)));
      if (j.contains("joint_names")) {
        out.joint_names = j["joint_names"].get<std::vector<std::string>>();
        check(int(out.joint_names.size()) == sj,
              sname + ": " + std::to_string(out.joint_names.size()) + " joint names for " +
                  std::to_string(sj) + " joints");
      }
    } catch (const nlohmann::json::exception& e) {
      fail(sname + ": " + e.what());
    }
  } else {
    try {
      clip.layout = FeatureLayout::for_dims(dims, joints);
    } catch (const Error& e) {
      fail(name + ": " + e.what());
    }
  }
  clip.data = std::move(a.data);
  // A float64 value beyond float32 arrives here as inf.
  check_finite_rows(clip.data, size_t(dims), name, "frame", "feature");
  return out;
}

}  // namespace casg::motion
