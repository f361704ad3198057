// The extractor's configuration, its directory (config.json + model.safetensors) and embedding a
// BVH motion with it.
#include "eval/extractor.hpp"

#include <algorithm>
#include <cmath>
#include <memory>

#include "core/error.hpp"
#include "eval/extractor_model.hpp"
#include "io/atomic_file.hpp"
#include "io/json_value.hpp"
#include "io/run_files.hpp"
#include "io/safetensors_writer.hpp"
#include "io/weights.hpp"
#include "motion/features.hpp"
#include "motion/resample.hpp"

namespace casg::eval {

namespace fs = std::filesystem;
using json = nlohmann::json;

std::string features_name(ExtractorFeatures f) {
  return f == ExtractorFeatures::encoder ? "encoder" : "root+rotations";
}

ExtractorFeatures features_from_name(const std::string& name) {
  if (name == "root+rotations") return ExtractorFeatures::root_rotations;
  if (name == "encoder") return ExtractorFeatures::encoder;
  fail("extractor features: '" + name + "' is not root+rotations or encoder");
}

int ExtractorConfig::input_dims() const { return static_cast<int>(input_columns().size()); }

std::vector<int> ExtractorConfig::input_columns() const {
  const motion::FeatureLayout l = motion::FeatureLayout::encoder(joints);
  std::vector<int> cols;
  if (features == ExtractorFeatures::encoder) {
    for (int i = 0; i < l.dims; ++i) cols.push_back(i);
    return cols;
  }
  for (int i = 0; i < 3; ++i) cols.push_back(l.root_velocity + i);
  for (int i = 0; i < 3; ++i) cols.push_back(l.root_angular_velocity + i);
  for (int i = 0; i < 6 * joints; ++i) cols.push_back(l.rotations + i);
  return cols;
}

void ExtractorConfig::validate() const {
  check(joints >= 1, "extractor config: no joints");
  check(fps > 0 && std::isfinite(fps), "extractor config: fps must be positive");
  // conv1..conv4 take W to W - 2, W - 4, (W - 8) / 2 + 1, then 2 fewer: >= 1 from W = 12.
  check(window >= 12, "extractor config: window " + std::to_string(window) +
                          " is too short (the encoder's convolutions need at least 12 frames)");
  check(stride >= 1, "extractor config: stride must be at least 1");
  check(channels >= 1 && latent >= 1 && decoder_channels >= 1,
        "extractor config: channels, latent and decoder_channels must be positive");
}

namespace {

json config_json(const Extractor& e) {
  const ExtractorConfig& c = e.config;
  json j;
  j["format"] = kExtractorDir.format;
  j["version"] = 1;
  j["architecture"] = "BEAT HalfEmbeddingNet (PoseEncoderConv + PoseDecoderConv), no BatchNorm";
  j["window"] = c.window;
  j["stride"] = c.stride;
  j["channels"] = c.channels;
  j["latent"] = c.latent;
  j["decoder_channels"] = c.decoder_channels;
  j["features"] = features_name(c.features);
  j["input_dims"] = c.input_dims();
  j["fps"] = c.fps;
  j["joints"] = e.joints;
  j["normalisation"] = {{"mean", e.mean}, {"std", e.std}};
  j["training"] = e.training;
  return j;
}

Extractor from_json(const json& j, const std::string& file) {
  check(j.is_object() && j.value("format", std::string()) == kExtractorDir.format,
        file + ": not an extractor config (\"format\" is not \"" + kExtractorDir.format + "\")");
  check(j.contains("version") && j["version"] == 1,
        file + ": unsupported extractor config version");
  Extractor e;
  try {
    ExtractorConfig& c = e.config;
    const auto count = [&](const char* key) { return io::json_as<int>(j.at(key), key); };
    c.window = count("window");
    c.stride = count("stride");
    c.channels = count("channels");
    c.latent = count("latent");
    c.decoder_channels = count("decoder_channels");
    c.features = features_from_name(j.at("features"));
    c.fps = io::json_as<double>(j.at("fps"), "fps");
    e.joints = j.at("joints").get<std::vector<std::string>>();
    c.joints = int(e.joints.size());
    e.mean = j.at("normalisation").at("mean").get<std::vector<float>>();
    e.std = j.at("normalisation").at("std").get<std::vector<float>>();
    e.training = j.value("training", json());
    c.validate();
  } catch (const json::exception& x) {
    fail(file + ": " + x.what());
  } catch (const Error& x) {
    fail(file + ": " + x.what());
  }
  const size_t D = size_t(e.config.input_dims());
  check(j.contains("input_dims") && j["input_dims"] == D,
        file + ": input_dims does not match the features of " + std::to_string(e.joints.size()) +
            " joints");
  check(e.mean.size() == D && e.std.size() == D,
        file + ": the normalisation has " + std::to_string(e.mean.size()) + " means and " +
            std::to_string(e.std.size()) + " stds for " + std::to_string(D) + " input features");
  for (float s : e.std)
    check(s > 0 && std::isfinite(s), file + ": the normalisation holds a non-positive std");
  return e;
}

std::string extractor_name(const Extractor& e) {
  return e.dir.empty() ? std::string("the extractor")
                       : "the extractor " + (e.dir / kExtractorDir.marker).string();
}

// The motion is on the extractor's skeleton, at its frame rate, and [first, end) holds a window.
void check_motion(const Extractor& e, const motion::Motion& m, int first, int end,
                  const std::string& source) {
  const std::string who = extractor_name(e);
  const motion::Skeleton& s = m.skeleton;
  check(s.size() == int(e.joints.size()), source + ": the skeleton has " +
                                              std::to_string(s.size()) + " joints, " + who +
                                              " was trained on " + std::to_string(e.joints.size()));
  for (int j = 0; j < s.size(); ++j)
    check(s.joints[size_t(j)].name == e.joints[size_t(j)],
          source + ": joint " + std::to_string(j) + " is '" + s.joints[size_t(j)].name + "', " +
              who + " was trained on a skeleton whose joint " + std::to_string(j) + " is '" +
              e.joints[size_t(j)] + "'");
  check(std::abs(m.fps() - e.config.fps) <= motion::kSameRateTolerance * e.config.fps,
        source + ": the motion is at " + std::to_string(m.fps()) + " fps, " + who +
            " was trained at " + std::to_string(e.config.fps) + " fps (resample it first)");
  check(first >= 0 && first <= end && end <= m.frames,
        source + ": frames [" + std::to_string(first) + ", " + std::to_string(end) +
            ") are outside the motion's " + std::to_string(m.frames));
  check(end - first >= e.config.window, source + ": " + std::to_string(end - first) +
                                            " frames, fewer than one window of " +
                                            std::to_string(e.config.window) + " frames of " + who);
}

}  // namespace

void save_extractor(const Extractor& e, const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  check(!ec && fs::is_directory(dir), dir.string() + ": cannot create the extractor directory");
  io::SafetensorsWriter w;
  w.metadata("format", kExtractorDir.format);
  for (const model::ParamSpec& s : extractor_param_specs(e.config)) {
    auto it = e.params.find(s.name);
    check(it != e.params.end() && it->second.shape == s.shape,
          dir.string() + ": cannot save the extractor: tensor '" + s.name + "' is missing or not " +
              shape_str(s.shape));
    w.add(s.name, s.shape, it->second.data);
  }
  w.write(dir / "model.safetensors");
  io::write_file_atomic(dir / kExtractorDir.marker, config_json(e).dump(1));
}

Extractor load_extractor(const fs::path& dir) {
  check(fs::is_directory(dir),
        dir.string() + ": not an extractor directory (from `casg eval train-extractor`)");
  const fs::path cp = dir / kExtractorDir.marker, wp = dir / "model.safetensors";
  for (const fs::path& p : {cp, wp})
    check(
        fs::exists(p),
        p.string() + ": missing (an extractor directory holds config.json and model.safetensors)");
  io::declare_input(dir);  // every file of the folder is an input of the run (io/run_files.hpp)
  json j;
  try {
    j = json::parse(io::read_file(cp));
  } catch (const json::exception& x) {
    fail(cp.string() + ": " + x.what());
  }
  Extractor e = from_json(j, cp.string());
  e.dir = dir;
  const std::unique_ptr<io::WeightFile> wf = io::open_weight_file(wp);
  const std::vector<model::ParamSpec> specs = extractor_param_specs(e.config);
  std::vector<std::string> names;
  for (const model::ParamSpec& s : specs) names.push_back(s.name);
  wf->require(names);
  for (const model::ParamSpec& s : specs)
    e.params[s.name] = {s.shape, wf->get_f32(s.name, s.shape)};
  return e;
}

Eigen::MatrixXd embed_motion(const Extractor& e, const motion::Motion& motion, int first, int end,
                             Context& ctx, const std::string& source) {
  check_motion(e, motion, first, end, source);
  const ExtractorConfig& c = e.config;
  // The whole motion is encoded, as the cache encodes whole takes: the velocities of frame
  // `first` come from frame first - 1 when there is one.
  const motion::FeatureClip f = motion::encode_features(motion);
  const std::vector<int> cols = c.input_columns();
  const int64_t Dp = f.layout.dims, D = int64_t(cols.size()), W = c.window;
  const int64_t n = (end - first - W) / c.stride + 1;
  const ExtractorNet net = pack_extractor(ctx, c, e.params);
  Eigen::MatrixXd out(n, c.latent);
  // Batches of windows bound the activations' memory on long motions.
  constexpr int64_t kBatch = 256;
  for (int64_t i0 = 0; i0 < n; i0 += kBatch) {
    const int64_t B = std::min(kBatch, n - i0);
    std::vector<float> x(size_t(B * D * W));
    for (int64_t b = 0; b < B; ++b)
      fill_window(e, cols, f.row(int(first + (i0 + b) * c.stride)), Dp, x.data() + b * D * W);
    Trace t;
    encode_forward(ctx, net, ctx.from({B, D, W}, x), t);
    const std::vector<float> z = ctx.read(t.z);
    for (int64_t b = 0; b < B; ++b)
      for (int64_t k = 0; k < c.latent; ++k) out(i0 + b, k) = z[size_t(b * c.latent + k)];
  }
  return out;
}

}  // namespace casg::eval
