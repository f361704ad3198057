#include "model/weights_init.hpp"

#include <cmath>
#include <random>

namespace casg::model {
namespace {

using Init = ParamSpec::Init;

void linear(std::vector<ParamSpec>& s, const std::string& name, int64_t out, int64_t in) {
  const double b = 1.0 / std::sqrt(double(in));
  s.push_back({name + ".weight", {out, in}, Init::Uniform, b});
  s.push_back({name + ".bias", {out}, Init::Uniform, b});
}

void conv(std::vector<ParamSpec>& s, const std::string& name, int64_t out, int64_t in, int64_t k) {
  const double b = 1.0 / std::sqrt(double(in * k));
  s.push_back({name + ".weight", {out, in, k}, Init::Uniform, b});
  s.push_back({name + ".bias", {out}, Init::Uniform, b});
}

void norm(std::vector<ParamSpec>& s, const std::string& name, int64_t d) {
  s.push_back({name + ".weight", {d}, Init::Ones, 0});
  s.push_back({name + ".bias", {d}, Init::Zeros, 0});
}

void gru(std::vector<ParamSpec>& s, const std::string& name, int64_t in, int64_t hidden,
         int layers) {
  const double b = 1.0 / std::sqrt(double(hidden));
  for (int l = 0; l < layers; ++l) {
    const std::string k = std::to_string(l);
    s.push_back({name + ".weight_ih_l" + k, {3 * hidden, l == 0 ? in : hidden}, Init::Uniform, b});
    s.push_back({name + ".weight_hh_l" + k, {3 * hidden, hidden}, Init::Uniform, b});
    s.push_back({name + ".bias_ih_l" + k, {3 * hidden}, Init::Uniform, b});
    s.push_back({name + ".bias_hh_l" + k, {3 * hidden}, Init::Uniform, b});
  }
}

}  // namespace

std::vector<ParamSpec> parameter_specs(const ModelConfig& c) {
  std::vector<ParamSpec> s;
  const int64_t Dp = c.pose_dims(), Dq = c.prediction_dims(), S = c.style_dim, H = c.hidden;
  // Low-level audio encoder.
  conv(s, "audio_low.conv1", c.audio_channels, c.mel_features(), 1);
  conv(s, "audio_low.conv2", c.audio_channels, c.audio_channels, c.audio_kernel);
  linear(s, "audio_low.linear", c.audio_dim, c.audio_channels);
  if (c.has_wavlm()) linear(s, "audio_high.linear", c.wavlm_embed, c.wavlm_dim);
  // Gesture encoder.
  conv(s, "gesture.conv1", c.style_hidden, Dp, c.style_kernel);
  norm(s, "gesture.norm1", c.style_hidden);
  conv(s, "gesture.conv2", S, c.style_hidden, c.style_kernel);
  norm(s, "gesture.norm2", S);
  for (int i = 0; i < c.style_blocks; ++i) {
    const std::string a = "gesture.attn" + std::to_string(i);
    const double b = 1.0 / std::sqrt(double(S));
    s.push_back({a + ".in_proj_weight", {3 * S, S}, Init::Uniform, b});
    s.push_back({a + ".in_proj_bias", {3 * S}, Init::Zeros, 0});
    linear(s, a + ".out_proj", S, S);
    norm(s, a + ".norm", S);
  }
  linear(s, "gesture.head", 2 * S, S);
  // Generator.
  linear(s, "generator.cell.linear", H, Dp + S);
  for (int l = 0; l < c.layers; ++l) linear(s, "generator.cell.out" + std::to_string(l), H, H);
  linear(s, "generator.input", H, c.input_dims());
  gru(s, "generator.gru", H + c.input_dims(), H, c.layers);
  linear(s, "generator.output", Dq, H);
  // SEM.
  gru(s, "sem.encoder.gru", Dp, c.sem_hidden, c.sem_layers);
  linear(s, "sem.encoder.latent", c.sem_latent, c.sem_hidden);
  s.push_back({"sem.codebook", {c.sem_codes, c.sem_latent}, Init::Uniform, 1.0 / c.sem_codes});
  gru(s, "sem.decoder.gru", c.sem_latent, c.sem_hidden, c.sem_layers);
  if (!c.sem_single_code)
    linear(s, "sem.decoder.initial", c.sem_layers * c.sem_hidden, c.sem_latent);
  linear(s, "sem.decoder.output", Dp, c.sem_hidden);
  // Statistics and the default style (not trained by gradient).
  s.push_back({"style.default", {S}, Init::Zeros, 0});
  s.push_back({"norm.input.mean", {Dp}, Init::Zeros, 0});
  s.push_back({"norm.input.std", {Dp}, Init::Ones, 0});
  s.push_back({"norm.output.mean", {Dq}, Init::Zeros, 0});
  s.push_back({"norm.output.std", {Dq}, Init::Ones, 0});
  if (c.normalize_audio) {
    s.push_back({"norm.audio.mean", {c.mel_features()}, Init::Zeros, 0});
    s.push_back({"norm.audio.std", {c.mel_features()}, Init::Ones, 0});
  }
  return s;
}

HostParams init_parameters(const ModelConfig& c, uint64_t seed) {
  std::mt19937_64 rng(seed);
  HostParams out;
  for (const ParamSpec& p : parameter_specs(c)) {
    int64_t n = 1;
    for (int64_t d : p.shape) n *= d;
    HostParam h{p.shape, std::vector<float>(static_cast<size_t>(n))};
    if (p.init == Init::Uniform) {
      std::uniform_real_distribution<double> dist(-p.bound, p.bound);
      for (float& v : h.data) v = static_cast<float>(dist(rng));
    } else {
      std::fill(h.data.begin(), h.data.end(), p.init == Init::Ones ? 1.0f : 0.0f);
    }
    out[p.name] = std::move(h);
  }
  return out;
}

int64_t parameter_count(const ModelConfig& c) {
  int64_t total = 0;
  for (const ParamSpec& p : parameter_specs(c)) {
    if (p.name.rfind("norm.", 0) == 0 || p.name == "style.default") continue;
    int64_t n = 1;
    for (int64_t d : p.shape) n *= d;
    total += n;
  }
  return total;
}

}  // namespace casg::model
