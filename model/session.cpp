#include "model/session.hpp"

#include <utility>

#include "core/error.hpp"
#include "runtime/device.hpp"

namespace casg::model {

Backend backend_named(const std::string& device, const std::string& what) {
  if (device == "vulkan") return Backend::vulkan;
  if (device == "cpu") return Backend::cpu;
  fail(what + " '" + device + "': expected vulkan or cpu");
}

Context make_context(Backend backend, int device_index) {
  if (backend == Backend::cpu) return Context::cpu();
  if (device_index >= 0) vk::Device::use(uint32_t(device_index));
  return Context::vulkan();
}

Context make_context(const std::string& device) { return make_context(backend_named(device)); }

Session::Session(CasgModel model, Context ctx, const std::filesystem::path& wavlm_dir)
    : model_(std::move(model)),
      ctx_(std::move(ctx)),
      packed_(pack_model(ctx_, model_)),
      wavlm_(load_wavlm_branch(ctx_, model_, wavlm_dir)) {}

GenerateOptions Session::with_wavlm(GenerateOptions opt) const {
  opt.wavlm = wavlm_.fn();
  return opt;
}

std::vector<GeneratedMotion> Session::generate(const std::vector<GenerateInput>& in,
                                               const GenerateOptions& opt) {
  return model::generate(ctx_, packed_, in, with_wavlm(opt));
}

}  // namespace casg::model
