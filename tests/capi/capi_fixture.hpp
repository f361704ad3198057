#pragma once
// What the C API tests share: a tiny model directory with its style clips, a context on it, the
// C API's frames and the C++ code's for the same input, and a status's message.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "casg/casg.h"
#include "io/atomic_file.hpp"
#include "io/audio.hpp"
#include "model/audio_encoder.hpp"
#include "model/pipeline.hpp"
#include "model/wavlm_branch.hpp"
#include "motion/bvh.hpp"
#include "tests/cli_run.hpp"
#include "tests/model/casg_helpers.hpp"
#include "tests/model/model_test_util.hpp"

namespace casg::test {

namespace fs = std::filesystem;

inline const std::string kZeggsWav =
    std::string(CASG_SOURCE_DIR) + "/data/zeggs/067_Speech_2_x_1_0.wav";

// A tiny random model saved to a directory, its style clip, and a clip on another skeleton.
struct TinyModelDir {
  TempDir dir{"capi"};
  fs::path model = dir.path() / "model", style = dir.path() / "style.bvh",
           alien = dir.path() / "alien.bvh";
  TinyModelDir() {
    model::save_model(model, model::init_model(tiny_config(), tiny_skeleton(4, 40, 5, 5), 5));
    motion::write_bvh(style, tiny_skeleton(4, 30, 11, 5));
    motion::write_bvh(alien, tiny_skeleton(5, 30, 11, 5));
  }
};

inline const TinyModelDir& tiny() {
  static const TinyModelDir t;
  return t;
}

// A context on the model, failing the test (with the message) when it cannot be made.
struct Ctx {
  casg_context* c = nullptr;
  explicit Ctx(casg_backend b, const fs::path& dir = tiny().model) {
    casg_context_params p = casg_default_context_params();
    p.backend = b;
    const casg_status s = casg_init(dir.c_str(), &p, &c);
    EXPECT_EQ(s, CASG_OK) << casg_last_error();
  }
  ~Ctx() { casg_free(c); }
  int dims() const {
    casg_model_info info;
    EXPECT_EQ(casg_get_model_info(c, &info), CASG_OK);
    return info.frame_dims;
  }
};

inline std::vector<float> c_generate(casg_context* c, const std::vector<float>& pcm,
                                     const casg_options* opt) {
  size_t n = 0;
  EXPECT_EQ(casg_generate(c, pcm.data(), pcm.size(), opt, nullptr, 0, &n), CASG_OK)
      << casg_last_error();
  casg_model_info info;
  EXPECT_EQ(casg_get_model_info(c, &info), CASG_OK);
  std::vector<float> frames(n * size_t(info.frame_dims));
  size_t got = 0;
  EXPECT_EQ(casg_generate(c, pcm.data(), pcm.size(), opt, frames.data(), n, &got), CASG_OK)
      << casg_last_error();
  EXPECT_EQ(got, n);
  return frames;
}

// model::generate on the same directory and backend, as the CLI runs it.
inline model::GeneratedMotion cpp_generate(Context ctx, const std::vector<float>& pcm,
                                           const model::GenerateOptions& opt,
                                           const motion::Motion* style) {
  const model::CasgModel m = model::load_model(tiny().model);
  const model::PackedModel pm = model::pack_model(ctx, m);
  return model::generate(ctx, pm, {{pcm, style, "test"}}, opt)[0];
}

inline Context backend_context(casg_backend b) {
  return b == CASG_BACKEND_CPU ? Context::cpu() : Context::vulkan();
}

inline std::string message_of(casg_status expected, casg_status got) {
  EXPECT_EQ(got, expected) << casg_status_name(got) << ": " << casg_last_error();
  return casg_last_error();
}

}  // namespace casg::test
