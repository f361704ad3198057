#include "model/wavlm_branch.hpp"

#include <cmath>
#include <string>

#include "core/error.hpp"

namespace casg::model {

WavlmBranch load_wavlm_branch(Context& ctx, const CasgModel& m,
                              const std::filesystem::path& dir_override) {
  const ModelConfig& c = m.config;
  WavlmBranch b;
  if (!c.has_wavlm()) return b;
  const std::string dir = dir_override.empty() ? c.wavlm_path : dir_override.string();
  check(std::filesystem::is_directory(dir), dir +
                                                ": the model needs WavLM (config wavlm.path; casg "
                                                "generate --wavlm DIR overrides it) and this is "
                                                "not a directory");
  b.wavlm = std::make_unique<WavLMModel>(WavLMModel::load(ctx, dir));
  check(b.wavlm->config().hidden == c.wavlm_dim,
        dir + ": WavLM hidden size " + std::to_string(b.wavlm->config().hidden) +
            ", the model expects " + std::to_string(c.wavlm_dim));
  check(std::abs(b.wavlm->config().frame_rate() - c.wavlm_rate) < 1e-6,
        dir + ": WavLM runs at " + std::to_string(b.wavlm->config().frame_rate()) +
            " frames/s, the model's config says wavlm.rate " + std::to_string(c.wavlm_rate));
  // Hidden state `layer`, window by window: memory stays bounded however long the audio.
  b.hidden = [w = b.wavlm.get(), layer = c.wavlm_layer](Context& cx,
                                                        const std::vector<float>& samples) {
    return w->hidden_state(cx, samples, layer);
  };
  return b;
}

}  // namespace casg::model
