#include "model/casg_model.hpp"

#include "core/error.hpp"
#include "io/run_files.hpp"
#include "io/safetensors_writer.hpp"
#include "io/weights.hpp"
#include "model/quantize.hpp"
#include "model/statistics.hpp"
#include "motion/features.hpp"
#include "motion/normalization.hpp"

namespace casg::model {

namespace fs = std::filesystem;

namespace {

motion::RootOptions root_options(const ModelConfig& c) {
  motion::RootOptions o;
  o.root_joint = c.root_joint;
  o.direction_joint = c.direction_joint;
  return o;
}

}  // namespace

CasgModel init_model(ModelConfig config, const motion::Motion& bvh, uint64_t seed) {
  check(bvh.skeleton.size() > 0, "init: the skeleton has no joints");
  config.joints = bvh.skeleton.size();
  config.trained = false;
  config.validate();
  CasgModel m;
  m.config = config;
  m.params = init_parameters(config, seed);
  m.skeleton = bvh.skeleton;
  m.bvh_frame_time = 1.0 / config.fps;
  if (bvh.frames > 0)
    m.rest_pose.assign(bvh.row(0), bvh.row(0) + bvh.skeleton.channel_count);
  else
    m.rest_pose.assign(static_cast<size_t>(bvh.skeleton.channel_count), 0.0);
  if (bvh.frames >= 8) {
    const motion::RootOptions ro = root_options(config);
    const motion::FeatureClip enc =
        motion::encode_features(bvh, ro, motion::FeatureLayout::Kind::Encoder);
    const motion::FeatureClip pred =
        motion::encode_features(bvh, ro, motion::FeatureLayout::Kind::Prediction);
    motion::StatsAccumulator ai(enc.layout), ao(pred.layout);
    ai.add(enc);
    ao.add(pred);
    const motion::NormStats si = ai.finish(motion::StdMode::Grouped, 1e-5);
    const motion::NormStats so = ao.finish(motion::StdMode::PerDimension, 1e-5);
    ModelStatistics st;
    st.in_mean = si.mean;
    st.in_std = si.std;
    st.out_mean = so.mean;
    st.out_std = so.std;
    write_statistics(m.params, config, st);
  }
  return m;
}

void save_model(const fs::path& dir, const CasgModel& m) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  check(!ec && fs::is_directory(dir), dir.string() + ": cannot create the model directory");
  io::SafetensorsWriter w;
  w.metadata("format", kModelDir.format);
  w.metadata("trained", m.config.trained ? "true" : "false");
  w.metadata("weights", weight_format_name(params_format(m.params)));
  for (const ParamSpec& s : parameter_specs(m.config)) write_param(w, s.name, m.params.at(s.name));
  w.write(dir / "model.safetensors");
  motion::Motion sk;
  sk.skeleton = m.skeleton;
  sk.frame_time = m.bvh_frame_time;
  sk.frames = 1;
  sk.values = m.rest_pose;
  motion::write_bvh(dir / "skeleton.bvh", sk, 6);
  save_config(dir / "config.json", m.config);
}

void reconfigure(CasgModel& m, const ModelConfig& config, uint64_t seed) {
  config.validate();
  const HostParams fresh = init_parameters(config, seed);
  for (const ParamSpec& s : parameter_specs(config)) {
    const auto it = m.params.find(s.name);
    if (it == m.params.end() || it->second.shape != s.shape) m.params[s.name] = fresh.at(s.name);
  }
  m.config = config;
}

void remove_training_state(const fs::path& dir) {
  std::error_code ec;
  std::vector<fs::path> stale;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    const bool checkpoint = name.rfind("train-", 0) == 0 && e.path().extension() == ".ckpt";
    if (e.is_regular_file(ec) && (checkpoint || e.path().extension() == ".jsonl"))
      stale.push_back(e.path());
  }
  for (const fs::path& p : stale)
    check(fs::remove(p, ec) && !ec,
          p.string() + ": cannot remove the old model's training state: " + ec.message());
}

CasgModel load_model(const fs::path& dir) {
  check(fs::is_directory(dir), dir.string() + ": not a model directory");
  for (const char* f : {"config.json", "model.safetensors", "skeleton.bvh"})
    check(fs::exists(dir / f), (dir / f).string() +
                                   ": missing (a model directory holds config.json, "
                                   "model.safetensors and skeleton.bvh)");
  io::declare_input(dir);  // every file of the folder is an input of the run (io/run_files.hpp)
  CasgModel m;
  m.dir = dir;
  m.config = load_config(dir / "config.json");
  const motion::Motion bvh = motion::read_bvh(dir / "skeleton.bvh");
  check(bvh.skeleton.size() == m.config.joints,
        (dir / "skeleton.bvh").string() + ": has " + std::to_string(bvh.skeleton.size()) +
            " joints, config.json says " + std::to_string(m.config.joints));
  m.skeleton = bvh.skeleton;
  m.bvh_frame_time = bvh.frame_time;
  m.rest_pose.assign(bvh.row(0), bvh.row(0) + bvh.skeleton.channel_count);
  const fs::path wpath = dir / "model.safetensors";
  std::unique_ptr<io::WeightFile> wf;
  try {
    wf = std::make_unique<io::WeightFile>(wpath);
  } catch (const Error& e) {
    const std::string msg = e.what();
    fail(msg.find(wpath.string()) != std::string::npos ? msg : wpath.string() + ": " + msg);
  }
  const std::vector<ParamSpec> specs = parameter_specs(m.config);
  std::vector<std::string> names;
  for (const ParamSpec& s : specs) names.push_back(s.name);
  wf->require(names);
  for (const ParamSpec& s : specs) m.params[s.name] = read_param(*wf, s);
  const WeightFormat format = params_format(m.params);
  for (const auto& [name, p] : m.params)
    check(!p.quantized || p.quantized->format == format, [&] {
      return wpath.string() + ": tensor '" + name + "' is " +
             weight_format_name(p.quantized->format) + " where others are " +
             weight_format_name(format) + " (one model holds one format)";
    });
  check_statistics(m.params, m.config, wpath.string());
  return m;
}

void check_same_skeleton(const CasgModel& m, const motion::Skeleton& s, const std::string& what) {
  bool same = s.size() == m.skeleton.size();
  for (int j = 0; same && j < s.size(); ++j)
    same = s.joints[j].name == m.skeleton.joints[j].name &&
           s.joints[j].parent == m.skeleton.joints[j].parent;
  check(same, what + ": is on another skeleton (" + std::to_string(s.size()) +
                  " joints) than the model's (" + std::to_string(m.skeleton.size()) + " joints, " +
                  (m.dir / "skeleton.bvh").string() + ")");
}

PackedModel pack_model(Context& ctx, const CasgModel& m) {
  PackedModel p;
  p.model = &m;
  const ModelConfig& c = m.config;
  p.audio = pack_audio_encoder(ctx, m.params, c);
  p.gesture = pack_gesture_encoder(ctx, m.params, c);
  p.generator = pack_generator(ctx, m.params, c);
  p.sem = pack_sem(ctx, m.params, c);
  const ModelStatistics st = read_statistics(m.params, c);
  p.stats = st.feedback_constants();
  p.default_style = st.default_style;
  return p;
}

}  // namespace casg::model
