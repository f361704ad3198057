#include "model/weights_init.hpp"

#include <cmath>
#include <random>

#include "model/audio_encoder.hpp"
#include "model/generator.hpp"
#include "model/gesture_encoder.hpp"
#include "model/params.hpp"
#include "model/sem.hpp"
#include "model/statistics.hpp"

namespace casg::model {
namespace {

// Writes down what each module's parameter list says, packing nothing.
class SpecVisitor : public ParamVisitor {
 public:
  std::vector<ParamSpec> specs;

  void tensor(const std::string& name, const std::vector<int64_t>& shape, Init init, double bound,
              Tensor&, Tensor&) override {
    specs.push_back({name, shape, init, bound});
  }
  void linear(const std::string& name, int64_t out, int64_t in, int64_t, LinearWeights&,
              LinearGrads&) override {
    add_linear(name, out, in);
  }
  void gru(const std::string& name, int64_t in, int64_t hidden, int layers, int64_t, GruWeights&,
           GruGrads&) override {
    const double b = 1.0 / std::sqrt(double(hidden));
    for (int l = 0; l < layers; ++l) {
      const std::string k = std::to_string(l);
      specs.push_back(
          {name + ".weight_ih_l" + k, {3 * hidden, l == 0 ? in : hidden}, Init::Uniform, b});
      specs.push_back({name + ".weight_hh_l" + k, {3 * hidden, hidden}, Init::Uniform, b});
      specs.push_back({name + ".bias_ih_l" + k, {3 * hidden}, Init::Uniform, b});
      specs.push_back({name + ".bias_hh_l" + k, {3 * hidden}, Init::Uniform, b});
    }
  }
  void attention(const std::string& name, int64_t embed, AttentionWeights&,
                 AttentionGrads&) override {
    specs.push_back({name + ".in_proj_weight",
                     {3 * embed, embed},
                     Init::Uniform,
                     1.0 / std::sqrt(double(embed))});
    specs.push_back({name + ".in_proj_bias", {3 * embed}, Init::Zeros, 0});
    add_linear(name + ".out_proj", embed, embed);
  }
  void codebook(const std::string& name, int64_t codes, int64_t dim, VqCodebook&,
                Tensor&) override {
    specs.push_back({name, {codes, dim}, Init::Uniform, 1.0 / double(codes)});
  }
  void statistic(const std::string& name, int64_t size, Init init, std::vector<float>&) override {
    specs.push_back({name, {size}, init, 0, false});
  }

 private:
  void add_linear(const std::string& name, int64_t out, int64_t in) {
    const double b = 1.0 / std::sqrt(double(in));
    specs.push_back({name + ".weight", {out, in}, Init::Uniform, b});
    specs.push_back({name + ".bias", {out}, Init::Uniform, b});
  }
};

}  // namespace

std::vector<ParamSpec> list_params(const std::function<void(ParamVisitor&)>& visit) {
  SpecVisitor v;
  visit(v);
  return v.specs;
}

// The modules in the order of the seeded draws (CONTRIBUTING.md: append, never reorder).
std::vector<ParamSpec> parameter_specs(const ModelConfig& c) {
  return list_params([&](ParamVisitor& v) {
    AudioEncoderWeights audio;
    GestureEncoderWeights gesture;
    GeneratorWeights generator;
    SemWeights sem;
    ModelStatistics stats;
    visit_audio_encoder_params(v, c, audio);
    visit_gesture_encoder_params(v, c, gesture);
    visit_generator_params(v, c, generator);
    visit_sem_params(v, c, sem);
    visit_statistics(v, c, stats);
  });
}

HostParams init_parameters(const ModelConfig& c, uint64_t seed) {
  return init_params(parameter_specs(c), seed);
}

HostParams init_params(const std::vector<ParamSpec>& specs, uint64_t seed) {
  std::mt19937_64 rng(seed);
  HostParams out;
  for (const ParamSpec& p : specs) {
    int64_t n = 1;
    for (int64_t d : p.shape) n *= d;
    HostParam h{p.shape, std::vector<float>(static_cast<size_t>(n))};
    if (p.init == ParamSpec::Init::Uniform) {
      std::uniform_real_distribution<double> dist(-p.bound, p.bound);
      for (float& v : h.data) v = static_cast<float>(dist(rng));
    } else {
      std::fill(h.data.begin(), h.data.end(), p.init == ParamSpec::Init::Ones ? 1.0f : 0.0f);
    }
    out[p.name] = std::move(h);
  }
  return out;
}

int64_t parameter_count(const ModelConfig& c) {
  int64_t total = 0;
  for (const ParamSpec& p : parameter_specs(c)) {
    if (p.trained) total += shape_numel(p.shape);
  }
  return total;
}

}  // namespace casg::model
