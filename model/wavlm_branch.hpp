#pragma once
// A model's high-level audio branch at generation time: the WavLM it names (config wavlm.path,
// or a directory given instead), checked against the config (hidden size, frame rate), as the
// hidden-state function generate() takes. The CLI and the C API both load it here.
#include <filesystem>
#include <memory>

#include "model/audio_encoder.hpp"
#include "model/casg_model.hpp"
#include "model/wavlm.hpp"

namespace casg::model {

struct WavlmBranch {
  std::unique_ptr<WavLMModel> wavlm;  // null: the model has no WavLM branch
  WavlmHiddenFn hidden;               // hidden state wavlm.layer, window by window
  // For GenerateOptions::wavlm: null when there is no branch.
  const WavlmHiddenFn* fn() const { return wavlm ? &hidden : nullptr; }
};

// Empty for a model without the branch. `dir` empty: the config's wavlm.path. Errors name the
// directory and what does not match.
WavlmBranch load_wavlm_branch(Context& ctx, const CasgModel& m,
                              const std::filesystem::path& dir = {});

}  // namespace casg::model
