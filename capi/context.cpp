// Contexts: a model directory loaded onto a backend, what it says about itself, and audio
// decoded for it.
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include "capi/handles.hpp"
#include "capi/status.hpp"
#include "io/audio.hpp"
#include "model/audio_encoder.hpp"
#include "model/session.hpp"
#include "runtime/device.hpp"

namespace casg::capi {

std::recursive_mutex& vulkan_lock() {
  static std::recursive_mutex m;
  return m;
}

std::shared_ptr<model::Session> make_session(model::CasgModel m, const Context& c) {
  const bool vulkan = !c.is_cpu();
  return std::shared_ptr<model::Session>(
      new model::Session(std::move(m), c), [vulkan](model::Session* s) {
        std::optional<std::lock_guard<std::recursive_mutex>> release_lock;
        if (vulkan) release_lock.emplace(vulkan_lock());
        delete s;
      });
}

namespace {

// The caller holds vulkan_lock() for a Vulkan context.
Context params_context(const casg_context_params& p) {
  const Backend b = p.backend == CASG_BACKEND_CPU ? Backend::cpu : Backend::vulkan;
  return as_status(CASG_ERROR_DEVICE, [&] { return model::make_context(b, p.device_index); });
}

}  // namespace
}  // namespace casg::capi

using namespace casg;
using namespace casg::capi;
namespace fs = std::filesystem;

extern "C" {

casg_context_params casg_default_context_params(void) {
  casg_context_params p;
  p.backend = CASG_BACKEND_VULKAN;
  p.device_index = -1;
  return p;
}

casg_status casg_device_count(int* count) {
  return guarded([&] {
    require_arg(count, "casg_device_count", "count");
    std::lock_guard<std::recursive_mutex> lock(vulkan_lock());
    *count = int(as_status(CASG_ERROR_DEVICE, [] { return vk::list_devices(); }).size());
  });
}

casg_status casg_init(const char* model_dir, const casg_context_params* params,
                      casg_context** out) {
  if (out) *out = nullptr;
  return guarded([&] {
    require_arg(out, "casg_init", "out");
    require_arg(model_dir, "casg_init", "model_dir");
    const casg_context_params p = params ? *params : casg_default_context_params();
    require(p.backend == CASG_BACKEND_VULKAN || p.backend == CASG_BACKEND_CPU,
            CASG_ERROR_INVALID_ARGUMENT,
            "casg_init: params->backend is " + std::to_string(int(p.backend)) +
                " (CASG_BACKEND_VULKAN = 0 or CASG_BACKEND_CPU = 1)");
    require(p.device_index >= -1, CASG_ERROR_INVALID_ARGUMENT,
            "casg_init: params->device_index is " + std::to_string(p.device_index) +
                " (an index, or -1)");
    require(fs::exists(model_dir), CASG_ERROR_NOT_FOUND,
            std::string(model_dir) + ": no such model directory");
    model::CasgModel m =
        as_status(CASG_ERROR_BAD_MODEL, [&] { return model::load_model(model_dir); });
    // Held until every Vulkan object made here, or left behind by a failure, is released.
    std::optional<std::lock_guard<std::recursive_mutex>> lock;
    if (p.backend == CASG_BACKEND_VULKAN) lock.emplace(vulkan_lock());
    const Context ctx = params_context(p);
    auto c = std::make_unique<casg_context>();
    // Packing and the WavLM branch (config wavlm.path) fail on what the directory holds.
    c->session = as_status(CASG_ERROR_BAD_MODEL, [&] { return make_session(std::move(m), ctx); });
    *out = c.release();
  });
}

void casg_free(casg_context* ctx) {
  guarded([&] { delete ctx; });
}

casg_status casg_get_model_info(const casg_context* ctx, casg_model_info* info) {
  return guarded([&] {
    require_arg(ctx, "casg_get_model_info", "ctx");
    require_arg(info, "casg_get_model_info", "info");
    const model::ModelConfig& c = ctx->session->config();
    info->sample_rate = c.sample_rate;
    info->frame_rate = c.fps;
    info->frame_dims = c.prediction_dims();
    info->joints = c.joints;
    info->trained = c.trained ? 1 : 0;
  });
}

casg_status casg_frames_for_samples(const casg_context* ctx, size_t n_samples, size_t* n_frames) {
  return guarded([&] {
    require_arg(ctx, "casg_frames_for_samples", "ctx");
    require_arg(n_frames, "casg_frames_for_samples", "n_frames");
    *n_frames = size_t(model::motion_frame_count(n_samples, ctx->session->config()));
  });
}

casg_status casg_decode_audio(const casg_context* ctx, const char* path, float** samples,
                              size_t* n_samples) {
  if (samples) *samples = nullptr;
  if (n_samples) *n_samples = 0;
  return guarded([&] {
    require_arg(ctx, "casg_decode_audio", "ctx");
    require_arg(path, "casg_decode_audio", "path");
    require_arg(samples, "casg_decode_audio", "samples");
    require_arg(n_samples, "casg_decode_audio", "n_samples");
    require(fs::exists(path), CASG_ERROR_NOT_FOUND, std::string(path) + ": no such audio file");
    // Decoded and resampled only: generation applies the model's loudness normalisation, to
    // this PCM as to any other.
    const model::ModelConfig& c = ctx->session->config();
    const io::Audio a = as_status(CASG_ERROR_BAD_AUDIO, [&] {
      io::Audio d = io::load_audio(path);
      check(!d.samples.empty(), std::string(path) + ": the audio is empty");
      return d.sample_rate == c.sample_rate ? d : io::resample(d, c.sample_rate);
    });
    float* buf = static_cast<float*>(std::malloc(a.samples.size() * sizeof(float)));
    require(buf != nullptr, CASG_ERROR_OUT_OF_MEMORY,
            std::string(path) + ": no memory for " + std::to_string(a.samples.size()) + " samples");
    std::memcpy(buf, a.samples.data(), a.samples.size() * sizeof(float));
    *samples = buf;
    *n_samples = a.samples.size();
  });
}

}  // extern "C"
