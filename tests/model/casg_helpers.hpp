#pragma once
// Shared by the casg_*_test files: a tiny config, a synthetic skeleton, a tiny model, backends.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "model/casg_model.hpp"
#include "model/pipeline.hpp"
#include "motion/bvh.hpp"
#include "tests/kernels/harness.hpp"

namespace casg::test {

inline motion::Motion tiny_skeleton(int joints, int frames, uint32_t seed, double amplitude = 20) {
  motion::Motion m;
  for (int j = 0; j < joints; ++j) {
    motion::Joint jt;
    jt.name = j == 0 ? "Hips" : "J" + std::to_string(j);
    jt.parent = j == 0 ? -1 : (j - 1) / 2;
    jt.offset = j == 0 ? glm::dvec3(0, 90, 0) : glm::dvec3(1, 5, 0.5);
    jt.channels = motion::zyx_channels(j == 0);
    m.skeleton.joints.push_back(jt);
  }
  m.skeleton.joints.back().has_end_site = true;
  m.skeleton.finish();
  m.frames = frames;
  m.frame_time = 1.0 / 30.0;
  std::mt19937 rng(seed);
  std::normal_distribution<double> d(0, 1);
  m.values.resize(size_t(frames) * m.skeleton.channel_count);
  // A smooth random walk so velocities stay moderate.
  std::vector<double> cur(m.skeleton.channel_count, 0.0);
  for (int f = 0; f < frames; ++f)
    for (int c = 0; c < m.skeleton.channel_count; ++c) {
      cur[c] += amplitude * 0.05 * d(rng);
      m.values[size_t(f) * m.skeleton.channel_count + c] = cur[c];
    }
  return m;
}

inline model::ModelConfig tiny_config() {
  model::ModelConfig c = model::preset_config("casg-small");
  c.preset = "tiny";
  c.audio_channels = 8;
  c.audio_dim = 8;
  c.audio_kernel = 5;
  c.style_dim = 8;
  c.style_hidden = 16;
  c.style_heads = 2;
  c.hidden = 16;
  c.layers = 2;
  c.sem_hidden = 8;
  c.sem_latent = 4;
  c.sem_codes = 8;
  c.sem_window = 4;
  c.sem_stride = 2;    // two codes per window
  c.sem_weight = 1.0;  // on: the tests see what the SEM does
  return c;
}

// A tiny model with `head` (regression | mdn | tokens); the token head's logits scaled far enough
// apart that a draw is not the argmax every time. `sem_weight` 0: the head alone.
inline model::CasgModel tiny_head_model(const std::string& head, float sem_weight) {
  model::ModelConfig c = tiny_config();
  c.head = head;
  c.mixtures = head == "mdn" ? 3 : 0;
  c.sem_weight = sem_weight;
  model::CasgModel m = model::init_model(c, tiny_skeleton(4, 40, 5, 5), 5);
  if (head == "tokens")
    for (float& w : m.params.at("generator.code_head.weight").data) w *= 20.0f;
  return m;
}

// test::relative_error under the name the C API tests use.
inline double rel_err(const std::vector<float>& a, const std::vector<float>& b) {
  return relative_error(a, b);
}

inline std::vector<float> randn(size_t n, uint32_t seed, float s = 1.0f) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> d(0, s);
  std::vector<float> v(n);
  for (auto& x : v) x = d(rng);
  return v;
}

inline std::vector<float> sine_audio(double seconds, int rate, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> d(0, 0.05f);
  std::vector<float> s(size_t(seconds * rate));
  for (size_t i = 0; i < s.size(); ++i)
    s[i] = 0.3f * std::sin(2 * M_PI * 220 * i / rate) *
               (0.5f + 0.5f * std::sin(2 * M_PI * 1.5 * i / rate)) +
           d(rng);
  return s;
}

struct Tiny {
  model::CasgModel m;
  Tiny(uint32_t seed = 5)
      : m(model::init_model(tiny_config(), tiny_skeleton(4, 40, seed, 5), seed)) {}
};

inline std::vector<model::GeneratedMotion> run_generate(
    Context ctx, const model::CasgModel& m, const std::vector<std::vector<float>>& audio, bool sem,
    const motion::Motion* style = nullptr) {
  const model::PackedModel pm = model::pack_model(ctx, m);
  std::vector<model::GenerateInput> in;
  for (const auto& a : audio) in.push_back({a, style, "test"});
  model::GenerateOptions opt;
  opt.sem = sem;
  return model::generate(ctx, pm, in, opt);
}

}  // namespace casg::test
