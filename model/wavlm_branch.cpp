#include "model/wavlm_branch.hpp"

#include <cmath>
#include <filesystem>

#include "core/error.hpp"

namespace casg::model {

namespace {

WavLMModel load_checked(Context& ctx, const ModelConfig& c, const std::string& dir) {
  check(std::filesystem::is_directory(dir),
        dir + ": the model needs WavLM (config wavlm.path) and this is not a directory (use --wavlm DIR)");
  WavLMModel w = WavLMModel::load(ctx, dir);
  check(w.config().hidden == c.wavlm_dim, dir + ": WavLM hidden size " + std::to_string(w.config().hidden) +
                                              ", the model expects " + std::to_string(c.wavlm_dim));
  check(std::abs(w.config().frame_rate() - c.wavlm_rate) < 1e-6,
        dir + ": WavLM runs at " + std::to_string(w.config().frame_rate()) +
            " frames/s, the model's config says wavlm.rate " + std::to_string(c.wavlm_rate));
  return w;
}

}  // namespace

WavlmBranch::WavlmBranch(Context& ctx, const CasgModel& m, const std::string& dir)
    : wavlm_(load_checked(ctx, m.config, dir.empty() ? m.config.wavlm_path : dir)),
      hidden_([this, layer = m.config.wavlm_layer](Context& c, const std::vector<float>& samples) {
        return wavlm_.hidden_state(c, samples, layer);
      }) {}

}  // namespace casg::model
