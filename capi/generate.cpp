// One-shot generation: one clip or a batch into caller buffers, and frames as BVH.
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "capi/handles.hpp"
#include "capi/options.hpp"
#include "capi/status.hpp"
#include "core/finite.hpp"
#include "model/audio_encoder.hpp"

using namespace casg;
using namespace casg::capi;

namespace {

// Frames for the buffer check: the count generate() gives (a test holds them equal).
size_t frames_needed(const model::Session& s, size_t n_samples) {
  return size_t(model::motion_frame_count(n_samples, s.config()));
}

void copy_frames(const model::GeneratedMotion& g, size_t expected, float* out) {
  check(size_t(g.frames) == expected, "generate: " + std::to_string(g.frames) +
                                          " frames generated, " + std::to_string(expected) +
                                          " expected");
  std::memcpy(out, g.rows.data(), g.rows.size() * sizeof(float));
}

motion::Motion frames_motion(const casg_context* ctx, const float* frames, size_t n_frames,
                             const char* fn) {
  require_arg(ctx, fn, "ctx");
  require(n_frames > 0, CASG_ERROR_INVALID_ARGUMENT,
          std::string(fn) + ": n_frames is 0 (a BVH needs a frame)");
  require_arg(frames, fn, "frames");
  const model::CasgModel& m = ctx->session->model();
  const size_t D = size_t(m.config.prediction_dims());
  check_input_size(n_frames, D * sizeof(float), std::string(fn) + ": frames", "frames");
  model::GeneratedMotion g;
  g.frames = int64_t(n_frames);
  g.rows.assign(frames, frames + n_frames * D);
  // The caller's frames become a BVH only when finite: NaN would be written as "nan" text.
  try {
    check_finite_rows(g.rows, D, std::string(fn) + ": frames");
  } catch (const Error& e) {
    fail_with(CASG_ERROR_INVALID_ARGUMENT, e.what());
  }
  return model::to_bvh(m, g);
}

char* malloc_string(const std::string& s) {
  char* p = static_cast<char*>(std::malloc(s.size() + 1));
  require(p != nullptr, CASG_ERROR_OUT_OF_MEMORY,
          "no memory for " + std::to_string(s.size()) + " bytes of BVH");
  std::memcpy(p, s.c_str(), s.size() + 1);
  return p;
}

}  // namespace

extern "C" {

casg_status casg_generate(casg_context* ctx, const float* samples, size_t n_samples,
                          const casg_options* options, float* frames, size_t max_frames,
                          size_t* n_frames) {
  return guarded([&] {
    require_arg(ctx, "casg_generate", "ctx");
    require_arg(n_frames, "casg_generate", "n_frames");
    model::Session& s = *ctx->session;
    *n_frames = frames_needed(s, n_samples);
    if (!frames && max_frames == 0) return;  // the size query
    require_arg(frames, "casg_generate", "frames");
    require(max_frames >= *n_frames, CASG_ERROR_BUFFER_TOO_SMALL,
            "casg_generate: frames holds " + std::to_string(max_frames) + " frames, " +
                std::to_string(*n_frames) + " needed");
    const model::GenerateOptions opt = generate_options(options, "casg_generate");
    check_pcm(s, samples, n_samples, "casg_generate: samples", true);
    const auto style = load_style(s, options ? options->style_bvh : nullptr);
    CallLock lock(ctx->mutex, s.backend());
    const std::vector<model::GenerateInput> in{
        {model_pcm(s, samples, n_samples), style.get(), "samples"}};
    const auto out = s.generate(in, opt);
    copy_frames(out[0], *n_frames, frames);
  });
}

casg_status casg_generate_batch(casg_context* ctx, casg_batch_item* items, size_t n_items,
                                const casg_options* options) {
  return guarded([&] {
    require_arg(ctx, "casg_generate_batch", "ctx");
    require_arg(items, "casg_generate_batch", "items");
    require(n_items > 0, CASG_ERROR_INVALID_ARGUMENT, "casg_generate_batch: n_items is 0");
    model::Session& s = *ctx->session;
    std::string too_small;
    for (size_t i = 0; i < n_items; ++i) {
      items[i].n_frames = frames_needed(s, items[i].n_samples);
      if (items[i].max_frames < items[i].n_frames && too_small.empty())
        too_small = "casg_generate_batch: items[" + std::to_string(i) + "].frames holds " +
                    std::to_string(items[i].max_frames) + " frames, " +
                    std::to_string(items[i].n_frames) + " needed";
    }
    require(too_small.empty(), CASG_ERROR_BUFFER_TOO_SMALL, too_small);
    const model::GenerateOptions opt = generate_options(options, "casg_generate_batch");
    const auto shared_style = load_style(s, options ? options->style_bvh : nullptr);
    std::vector<std::unique_ptr<motion::Motion>> own_styles;
    std::vector<model::GenerateInput> in;
    for (size_t i = 0; i < n_items; ++i) {
      const std::string name = "casg_generate_batch: items[" + std::to_string(i) + "]";
      require(items[i].frames != nullptr, CASG_ERROR_INVALID_ARGUMENT, name + ".frames is NULL");
      check_pcm(s, items[i].samples, items[i].n_samples, name + ".samples", true);
      const motion::Motion* style = shared_style.get();
      if (items[i].style_bvh) {
        own_styles.push_back(load_style(s, items[i].style_bvh));
        style = own_styles.back().get();
      }
      in.push_back({model_pcm(s, items[i].samples, items[i].n_samples), style, name});
    }
    CallLock lock(ctx->mutex, s.backend());
    const auto out = s.generate(in, opt);
    for (size_t i = 0; i < n_items; ++i) copy_frames(out[i], items[i].n_frames, items[i].frames);
  });
}

casg_status casg_frames_to_bvh(const casg_context* ctx, const float* frames, size_t n_frames,
                               char** bvh) {
  if (bvh) *bvh = nullptr;
  return guarded([&] {
    require_arg(bvh, "casg_frames_to_bvh", "bvh");
    *bvh = malloc_string(
        motion::format_bvh(frames_motion(ctx, frames, n_frames, "casg_frames_to_bvh"), 6));
  });
}

casg_status casg_write_bvh(const casg_context* ctx, const float* frames, size_t n_frames,
                           const char* path) {
  return guarded([&] {
    require_arg(path, "casg_write_bvh", "path");
    const motion::Motion m = frames_motion(ctx, frames, n_frames, "casg_write_bvh");
    as_status(CASG_ERROR_IO, [&] { motion::write_bvh(path, m, 6); });
  });
}

casg_status casg_generate_bvh(casg_context* ctx, const float* samples, size_t n_samples,
                              const casg_options* options, char** bvh) {
  if (bvh) *bvh = nullptr;
  return guarded([&] {
    require_arg(ctx, "casg_generate_bvh", "ctx");
    require_arg(bvh, "casg_generate_bvh", "bvh");
    size_t n = 0;
    std::vector<float> frames;
    auto run = [&](float* out, size_t max) {
      const casg_status st = casg_generate(ctx, samples, n_samples, options, out, max, &n);
      if (st != CASG_OK) fail_with(st, casg_last_error());
    };
    run(nullptr, 0);
    frames.resize(n * size_t(ctx->session->config().prediction_dims()));
    run(frames.data(), n);
    *bvh = malloc_string(
        motion::format_bvh(frames_motion(ctx, frames.data(), n, "casg_generate_bvh"), 6));
  });
}

}  // extern "C"
