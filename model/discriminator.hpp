#pragma once
// The adversarial term's discriminator (issue 30 (c); train/adversary trains it): a stack of
// conv1d layers over a window of motion with the audio features beside it, concatenated as
// channels, in the manner of Ginosar et al. 2019's and Yoon et al. 2020's patch discriminators:
//   x = [motion | audio]  [B, Dm + F, T]
//   hidden layer l = 0 .. layers − 1: conv (kernel K, dilation 2^l, unpadded) + leaky ReLU
//   score: conv k1 to one channel  ->  [B, 1, T'], T' = T − (K − 1)(2^layers − 1)
// Each score judges one patch of 1 + (K − 1)(2^layers − 1) frames (29 at the defaults: about
// a second at 30 fps, a gesture's stroke and its preparation). Unpadded, so that no score sees
// a window's edge, which recorded and generated windows share. The leaky ReLU is the kernels'
// (slope 0.01). It is a training-only module: its tensors "discriminator.conv<l>.weight / .bias"
// live in the model folder's training state (train/adversary), never in model.safetensors, and
// `casg generate` neither loads nor needs them.
#include <cstdint>
#include <vector>

#include "kernels/context.hpp"
#include "model/params.hpp"
#include "model/weights_init.hpp"

namespace casg::model {

struct DiscriminatorShape {
  int64_t motion = 0;     // Dm: the motion's channels
  int64_t audio = 0;      // F: the audio features' channels
  int64_t channels = 64;  // each hidden layer's width
  int64_t kernel = 5;
  int64_t layers = 3;  // hidden layers
  // Frames each score looks at, and the scores of a window of T frames (an error below 1).
  int64_t receptive_field() const;
  int64_t scores(int64_t T) const;
};

struct DiscriminatorWeights {
  DiscriminatorShape shape;
  std::vector<Tensor> w, b;  // layers + 1 convs: weights [out, in, k], biases [out]
  struct Grads {
    std::vector<Tensor> w, b;
  } grad;  // training's (train/trainable), accumulated by the backward
};

// The module's parameter list (model/params.hpp): sizes w and grad, then visits each conv.
void visit_discriminator_params(ParamVisitor& v, const DiscriminatorShape& s,
                                DiscriminatorWeights& w);
// Its tensors initialised as PyTorch's Conv1d (uniform in ±1/sqrt(in · k)), drawn in list order
// from std::mt19937_64(seed), as model/weights_init draws a model's.
HostParams init_discriminator(const DiscriminatorShape& s, uint64_t seed);
DiscriminatorWeights pack_discriminator(Context& ctx, const HostParams& p,
                                        const DiscriminatorShape& s);

// What the backward needs: the concatenated input and each hidden conv's output before (pre)
// and after (post) its leaky ReLU.
struct DiscriminatorActivations {
  Tensor input;
  std::vector<Tensor> pre, post;
};

// motion [B, Dm, T], audio [B, F, T] -> scores [B, 1, T'] (raw, no sigmoid: LSGAN's). With
// `saved` each leaky ReLU runs apart from its conv and both are kept; without, it is fused into
// the conv. The same values.
void discriminator_forward(Context& ctx, const DiscriminatorWeights& w, const Tensor& motion,
                           const Tensor& audio, Tensor& scores,
                           DiscriminatorActivations* saved = nullptr);
// dscores [B, 1, T'] -> the weights' gradients (w.grad, accumulated) when weight_grads, and the
// motion's gradient into dmotion [B, Dm, T] (overwritten) when it is not null. The audio is
// data: it gets none.
void discriminator_backward(Context& ctx, DiscriminatorWeights& w,
                            const DiscriminatorActivations& s, const Tensor& dscores,
                            bool weight_grads, Tensor* dmotion);

}  // namespace casg::model
