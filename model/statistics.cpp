#include "model/statistics.hpp"

#include <cmath>

#include "core/error.hpp"

namespace casg::model {
namespace {

struct Entry {
  const char* name;
  int64_t size;
  Init init;
  std::vector<float> ModelStatistics::*field;
  bool is_std = false;  // a divisor: must be positive
};

std::vector<Entry> entries(const ModelConfig& c) {
  using S = ModelStatistics;
  std::vector<Entry> e = {{"style.default", c.style_dim, Init::Zeros, &S::default_style},
                          {"norm.input.mean", c.pose_dims(), Init::Zeros, &S::in_mean},
                          {"norm.input.std", c.pose_dims(), Init::Ones, &S::in_std, true},
                          {"norm.output.mean", c.prediction_dims(), Init::Zeros, &S::out_mean},
                          {"norm.output.std", c.prediction_dims(), Init::Ones, &S::out_std, true}};
  if (c.normalize_audio) {
    e.push_back({"norm.audio.mean", c.mel_features(), Init::Zeros, &S::audio_mean});
    e.push_back({"norm.audio.std", c.mel_features(), Init::Ones, &S::audio_std, true});
  }
  return e;
}

}  // namespace

std::vector<float> ModelStatistics::feedback_constants() const {
  std::vector<float> v = in_mean;
  for (const std::vector<float>* part : {&in_std, &out_mean, &out_std})
    v.insert(v.end(), part->begin(), part->end());
  return v;
}

void visit_statistics(ParamVisitor& v, const ModelConfig& c, ModelStatistics& s) {
  for (const Entry& e : entries(c)) v.statistic(e.name, e.size, e.init, s.*e.field);
}

ModelStatistics read_statistics(const HostParams& p, const ModelConfig& c) {
  ModelStatistics s;
  for (const Entry& e : entries(c)) {
    auto it = p.find(e.name);
    check(it != p.end(), std::string("model: missing tensor '") + e.name + "'");
    s.*e.field = it->second.data;
  }
  return s;
}

void check_statistics(const HostParams& p, const ModelConfig& c, const std::string& what) {
  for (const Entry& e : entries(c)) {
    if (!e.is_std) continue;
    for (float v : p.at(e.name).data)
      check(v > 0 && std::isfinite(v), what + ": tensor '" + e.name + "' holds a non-positive std");
  }
}

void write_statistics(HostParams& p, const ModelConfig& c, const ModelStatistics& s) {
  for (const Entry& e : entries(c)) {
    const std::vector<float>& v = s.*e.field;
    if (v.empty()) continue;
    check(int64_t(v.size()) == e.size, std::string("model: tensor '") + e.name + "' takes " +
                                           std::to_string(e.size) + " values, not " +
                                           std::to_string(v.size()));
    p[e.name] = HostParam{{e.size}, v, nullptr};
  }
}

}  // namespace casg::model
