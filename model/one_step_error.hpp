#pragma once
// How far another weight format moves the generator, one step at a time: quantisation's error
// without the drift of a free-running generation compounding it (docs/MODEL.md, "Quantised
// weights"; casg quantize --check).
#include <cstdint>
#include <vector>

#include "kernels/context.hpp"
#include "model/casg_model.hpp"
#include "model/pipeline.hpp"

namespace casg::model {

struct OneStepError {
  int64_t frames = 0;
  double mean = 0, max = 0;  // of ||pred_other - pred_ref|| / ||pred_ref|| over the frames
};

// Along the reference's own generation of `samples` (the model's sample rate; the default style,
// no SEM), at each of the first `max_frames` frames both models step from the reference's state
// (its hidden state and its assembled input: the same audio embedding, the reference's previous
// pose) and their predictions are compared. `other` is the same model in another weight format.
// opt.wavlm serves models with a WavLM branch; opt.sem is ignored.
OneStepError one_step_error(Context& ctx, const PackedModel& reference, const PackedModel& other,
                            const std::vector<float>& samples, int64_t max_frames,
                            const GenerateOptions& opt = {});

}  // namespace casg::model
