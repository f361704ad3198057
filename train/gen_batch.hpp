#pragma once
// Stage 2's batches, built on the host from the cache and uploaded once (train/gen_trainer): for
// each window of T frames starting at s, every input the generator's modules read and every
// target the losses compare with. Poses are in the normalised encoder layout, predictions in
// the normalised prediction layout (the model's statistics).
#include <cstdint>
#include <vector>

#include "kernels/context.hpp"
#include "model/audio_encoder.hpp"
#include "model/config.hpp"
#include "model/statistics.hpp"
#include "motion/features.hpp"
#include "train/cache.hpp"
#include "train/forward_kinematics.hpp"
#include "train/windows.hpp"

namespace casg::train {

struct GenBatch {
  int64_t B = 0;
  Tensor feats;  // [B, F, T + K − 1]: front-end rows with the k31 conv's context, edges replicated
  Tensor wavlm;      // [B, T, Dw]: the WavLM branch's features at the motion rate, or empty
  Tensor style;      // [B, Dp, Ts]: the gesture encoder's clip (style_frame)
  Tensor pose_prev;  // [T, B, Dp]: row t holds the recorded pose s + t − 1 (teacher forcing)
  Tensor seed;       // [B, Dp]: pose s − 1 (the mean pose, 0, at a clip's start)
  Tensor target;     // [T, B, Dpred]
  Tensor eps;        // [B, S]: the reparameterisation's noise (zeros: z = mu)
  Tensor root_pos, root_rot;     // [T, B, 3 | 6]: the recorded root in frame s's root space
  Tensor target_raw, target_fk;  // [T, B, Dpred] in raw units and its forward kinematics
  Tensor poses;  // [T, B, Dp]: the recorded poses s .. s + T − 1 (what the SEM codes as tokens)
};

// What a batch holds besides the always-present inputs.
struct GenBatchParts {
  bool root = false, fk = false;  // the root and the forward-kinematics terms' targets
  bool poses = false;             // the token head's: the window's own poses
};

class GenBatcher {
 public:
  // T: window frames, Ts: style-clip frames, S: the style code's width.
  GenBatcher(Context& ctx, const Cache& cache, const model::ModelConfig& c,
             const model::AudioEncoderWeights& audio, const model::ModelStatistics& stats,
             int64_t T, int64_t Ts, GenBatchParts parts, const ForwardKinematics& fk);

  // noise_seed: the batch's noise stream, which is the global batch's: this part draws its rows
  // from row `first` on, so that it does not depend on the ranks (train/data_parallel). No
  // noise_seed: eps = 0.
  GenBatch make(const std::vector<Window>& ws, const uint64_t* noise_seed = nullptr,
                int64_t first = 0) const;

  int64_t window() const { return T_; }

 private:
  float norm_in(int64_t d, float v) const;
  int64_t style_frame(const CacheClip& c, int64_t s, int64_t t) const;
  void relative_root(const CacheClip& c, int64_t s, int64_t b, int64_t B, std::vector<float>& pos,
                     std::vector<float>& rot) const;

  Context& ctx_;
  const Cache& cache_;
  const model::AudioEncoderWeights& audio_;
  const model::ModelStatistics& stats_;
  motion::FeatureLayout lay_;
  int64_t T_, Ts_, Dp_, Dq_, S_;
  GenBatchParts parts_;
  const ForwardKinematics& fk_;
};

}  // namespace casg::train
