#pragma once
// A model ready to generate: the loaded directory, its weights packed on one backend's context,
// and its WavLM branch there. casg generate, the C API's casg_context and the Python module's
// casg.Model each hold one. Also the one rule that turns a --device string into a backend and a
// backend into a context, for every command that chooses one.
#include <filesystem>
#include <string>
#include <vector>

#include "kernels/context.hpp"
#include "model/casg_model.hpp"
#include "model/pipeline.hpp"
#include "model/wavlm_branch.hpp"

namespace casg::model {

// "vulkan" or "cpu"; anything else fails as "<what> '<device>': expected vulkan or cpu".
Backend backend_named(const std::string& device, const std::string& what = "--device");

// A fresh context on `backend`. On Vulkan, device_index >= 0 picks the device by its place in
// `casg devices` (a process has one device, vk::Device::use); -1 leaves it to CASG_DEVICE, else
// the best device.
Context make_context(Backend backend, int device_index = -1);
Context make_context(const std::string& device);  // backend_named(device)

class Session {
 public:
  // Packs `model` on `ctx` and loads its WavLM branch there (`wavlm_dir` empty: the config's
  // wavlm.path, as casg generate without --wavlm). Errors name the file or directory.
  Session(CasgModel model, Context ctx, const std::filesystem::path& wavlm_dir = {});
  // packed() points into model(): a session stays where it was made.
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  const CasgModel& model() const { return model_; }
  const ModelConfig& config() const { return model_.config; }
  Context& context() { return ctx_; }
  Backend backend() const { return ctx_.backend(); }
  const PackedModel& packed() const { return packed_; }
  // `opt` with the session's WavLM branch, which a model with that branch needs.
  GenerateOptions with_wavlm(GenerateOptions opt) const;

  // model::generate on the session's context.
  std::vector<GeneratedMotion> generate(const std::vector<GenerateInput>& in,
                                        const GenerateOptions& opt);

 private:
  CasgModel model_;
  Context ctx_;
  PackedModel packed_;  // refers to model_, on ctx_
  WavlmBranch wavlm_;   // empty for a model without the high-level branch
};

}  // namespace casg::model
