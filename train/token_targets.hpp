#pragma once
// The token head's side of stage 2 (docs/MODEL.md "SEM codes as tokens"): the codes the frozen
// SEM gives the recorded window, which the generator is fed as its input's code, and the code
// Linear's cross-entropy against them (the "token" term), read from the top GRU layer's state
// before each code's first frame.
#include <vector>

#include "kernels/context.hpp"
#include "model/casg_model.hpp"
#include "model/generator.hpp"
#include "model/sem.hpp"

namespace casg::train {

class TokenTargets {
 public:
  // T: the training window's frames, a multiple of sem.window (refused otherwise).
  TokenTargets(Context& ctx, const model::CasgModel& m, const model::GeneratorWeights& g,
               int64_t T);

  struct Window {
    Tensor codes;    // [T / r, B, Dc]: the recorded codes' embeddings
    Tensor index;    // [T / r · B]: their indices (row k·B + b: item b's k-th code)
    Tensor states;   // [T / r · B, H]: what the code Linear read
    Tensor logits;   // [T / r · B, N]
    Tensor dlogits;  // the term's gradient, when the forward was asked for it
  };
  // poses [T, B, Dp]: the recorded window (normalised encoder layout), SEM window by SEM window.
  Window encode(const Tensor& poses) const;
  // Frame t's code, code t / r: [T, B, Dc] (teacher forcing's inputs).
  Tensor per_frame(const Window& w) const;
  // states: each code's [1, B, H] -> the logits, and weight · the cross-entropy into
  // loss[index]; with_grad: its gradient too, in the same pass (w.dlogits).
  void forward(const model::GeneratorWeights& g, Window& w, const std::vector<Tensor>& states,
               float weight, Tensor& loss, int64_t index, bool with_grad) const;
  // From w.dlogits: the code Linear's gradients (g.grad) and the states' [T, B, H] (0 between
  // codes).
  Tensor backward(model::GeneratorWeights& g, const Window& w) const;

 private:
  Context& ctx_;
  model::SemWeights sem_;
  int64_t T_, r_, Dp_, Dc_, N_, H_;
};

}  // namespace casg::train
