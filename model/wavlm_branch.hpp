#pragma once
// The high-level audio branch of a model whose config names WavLM (config wavlm.path): the WavLM
// weights, checked against the model's config, and the hidden-state function generate() takes
// (GenerateOptions::wavlm). casg generate and the Python bindings load it here.
#include <string>

#include "kernels/context.hpp"
#include "model/audio_encoder.hpp"
#include "model/casg_model.hpp"
#include "model/wavlm.hpp"

namespace casg::model {

class WavlmBranch {
 public:
  // `dir`: the WavLM directory, or empty for the config's wavlm.path. Errors name the directory
  // and what does not match the model (not a directory, hidden size, frame rate).
  WavlmBranch(Context& ctx, const CasgModel& m, const std::string& dir);
  WavlmBranch(const WavlmBranch&) = delete;  // hidden() refers to this object
  WavlmBranch& operator=(const WavlmBranch&) = delete;

  // Hidden state wavlm.layer, window by window: memory stays bounded however long the audio.
  const WavlmHiddenFn* hidden() const { return &hidden_; }

 private:
  WavLMModel wavlm_;
  WavlmHiddenFn hidden_;
};

}  // namespace casg::model
