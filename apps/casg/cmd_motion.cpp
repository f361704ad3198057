// casg motion info | encode | decode: BVH <-> per-frame feature arrays (layouts in
// motion/features.hpp and docs/MOTION.md).
#include <cstdio>
#include <map>
#include <memory>
#include <string>

#include "apps/casg/commands.hpp"
#include "apps/casg/option_range.hpp"
#include "core/error.hpp"
#include "io/run_files.hpp"
#include "motion/bvh.hpp"
#include "motion/feature_file.hpp"
#include "motion/features.hpp"
#include "motion/mirror.hpp"
#include "motion/resample.hpp"

namespace casg::cli {

namespace {

void print_info(const std::string& path) {
  const motion::Motion m = motion::read_bvh(path);
  const motion::Skeleton& sk = m.skeleton;
  // Joints grouped by channel layout: "6 Xposition Yposition ... (1 joint: Hips)".
  std::map<std::string, std::vector<std::string>> by_layout;
  std::vector<std::string> order;
  int end_sites = 0;
  for (const motion::Joint& j : sk.joints) {
    std::string key = std::to_string(j.channels.size());
    for (motion::Channel c : j.channels) key += " " + motion::channel_name(c);
    if (!by_layout.count(key)) order.push_back(key);
    by_layout[key].push_back(j.name);
    end_sites += j.has_end_site;
  }
  std::printf("file      %s\n", path.c_str());
  std::printf("joints    %d (root %s, %d end sites)\n", sk.size(),
              sk.size() ? sk.joints[0].name.c_str() : "-", end_sites);
  std::printf("channels  %d\n", sk.channel_count);
  for (const std::string& key : order) {
    const auto& names = by_layout[key];
    std::string who = names.size() == 1 ? names[0] : std::to_string(names.size()) + " joints";
    std::printf("          %s (%s)\n", key.c_str(), who.c_str());
  }
  std::printf("frames    %d\n", m.frames);
  std::printf("fps       %.6g\n", m.fps());
  std::printf("duration  %.3f s\n", m.duration());
}

struct EncodeArgs {
  std::string bvh, out, layout = "encoder", root_joint, direction_joint;
  double fps = 0;
  bool mirror = false;
};

void run_encode(const EncodeArgs& a) {
  io::check_run_files({a.bvh}, {a.out, motion::sidecar_path(a.out)});
  io::check_output_extension(a.out, {".npy"}, "motion encode");
  motion::Motion m = motion::read_bvh(a.bvh);
  if (a.fps > 0) m = motion::at_rate(m, a.fps);
  if (a.mirror) m = motion::mirror(m);
  motion::RootOptions root;
  root.root_joint = a.root_joint;
  root.direction_joint = a.direction_joint;
  motion::FeatureClip clip;
  try {
    clip = motion::encode_features(m, root, motion::FeatureLayout::kind_from_name(a.layout));
  } catch (const Error& e) {
    fail(a.bvh + ": " + e.what());  // e.g. a --root-joint the skeleton does not have
  }
  motion::save_features(a.out, clip, m.skeleton, a.bvh);
  std::printf("%s: %d frames x %d features (%s layout, %.6g fps), layout in %s\n", a.out.c_str(),
              clip.frames, clip.layout.dims, clip.layout.name().c_str(), 1.0 / clip.frame_time,
              motion::sidecar_path(a.out).string().c_str());
}

struct DecodeArgs {
  std::string features, skeleton, out;
  double fps = 30;
  int decimals = 6;
  bool integrate_root = false;
};

void run_decode(const DecodeArgs& a) {
  io::check_run_files({a.features, motion::sidecar_path(a.features), a.skeleton}, {a.out});
  io::check_output_extension(a.out, {".bvh"}, "motion decode");
  const motion::Motion skel = motion::read_bvh(a.skeleton);
  const auto loaded = motion::load_features(a.features, skel.skeleton.size(), 1.0 / a.fps);
  if (!loaded.joint_names.empty()) {
    for (int j = 0; j < skel.skeleton.size(); ++j)
      check(loaded.joint_names[j] == skel.skeleton.joints[j].name,
            a.features + ": joint " + std::to_string(j) + " is '" + loaded.joint_names[j] + "', " +
                a.skeleton + " has '" + skel.skeleton.joints[j].name + "'");
  }
  const auto& c = loaded.clip;
  motion::Motion m;
  try {
    m = motion::decode_features(c.data.data(), c.frames, c.layout, skel.skeleton, c.frame_time,
                                c.start, !a.integrate_root);
  } catch (const Error& e) {
    fail(a.features + ": " + e.what());  // e.g. a rotation whose two axes are zero
  }
  motion::write_bvh(a.out, m, a.decimals);
  std::printf("%s: %d frames at %.6g fps on %s's skeleton\n", a.out.c_str(), m.frames, m.fps(),
              a.skeleton.c_str());
}

}  // namespace

void add_motion_commands(CLI::App& app) {
  CLI::App* motion = app.add_subcommand("motion", "BVH files and per-frame motion features");
  motion->require_subcommand(1);

  auto path = std::make_shared<std::string>();
  CLI::App* info =
      motion->add_subcommand("info", "joints, channels, frames, fps, duration of a BVH");
  info->add_option("bvh", *path, "BVH file")->required();
  info->callback([path] { print_info(*path); });

  auto enc = std::make_shared<EncodeArgs>();
  CLI::App* encode =
      motion->add_subcommand("encode", "BVH -> float32 .npy features + JSON sidecar");
  encode->add_option("--bvh", enc->bvh, "input BVH")->required();
  encode->add_option("-o,--out", enc->out, "output .npy (the layout goes to the .json beside it)")
      ->required();
  encode->add_option("--fps", enc->fps, "resample to this frame rate first (default: keep)")
      ->check(in_range(1, 1000));
  encode->add_option("--layout", enc->layout, "encoder (6+15J) or prediction (15+15J)")
      ->check(CLI::IsMember({"encoder", "prediction"}));
  encode->add_option("--root-joint", enc->root_joint,
                     "joint whose ground projection is the root (default Spine2)");
  encode->add_option("--direction-joint", enc->direction_joint,
                     "joint whose +Z gives the facing (default Hips)");
  encode->add_flag("--mirror", enc->mirror, "mirror left/right before encoding");
  encode->callback([enc] { run_encode(*enc); });

  auto dec = std::make_shared<DecodeArgs>();
  CLI::App* decode = motion->add_subcommand("decode", "features .npy -> BVH on a given skeleton");
  decode
      ->add_option("--features", dec->features,
                   "features .npy (with its .json sidecar when present)")
      ->required();
  decode->add_option("--skeleton", dec->skeleton, "BVH whose skeleton and channel order to use")
      ->required();
  decode->add_option("-o,--out", dec->out, "output BVH")->required();
  decode->add_option("--fps", dec->fps, "frame rate when there is no sidecar (default 30)")
      ->check(in_range(1, 1000));
  decode->add_option("--decimals", dec->decimals, "decimals for channel values (default 6)")
      ->check(in_range(0, motion::kMaxBvhDecimals));
  decode->add_flag(
      "--integrate-root", dec->integrate_root,
      "prediction layout: integrate the root velocities instead of using the predicted root");
  decode->callback([dec] { run_decode(*dec); });
}

}  // namespace casg::cli
