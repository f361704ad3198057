#include "train/token_targets.hpp"

#include <string>

#include "core/error.hpp"
#include "kernels/concat.hpp"
#include "kernels/linear.hpp"
#include "kernels/softmax_xent.hpp"

namespace casg::train {

TokenTargets::TokenTargets(Context& ctx, const model::CasgModel& m,
                           const model::GeneratorWeights& g, int64_t T)
    : ctx_(ctx), T_(T), r_(g.r), Dp_(g.Dp), Dc_(g.Dc), N_(g.N), H_(g.H) {
  const model::ModelConfig& c = m.config;
  check(T % c.sem_window == 0,
        "train gen: the token head needs --window a multiple of "
        "sem.window (" +
            std::to_string(c.sem_window) + ")");
  sem_ = model::pack_sem(ctx, m.params, c);
}

TokenTargets::Window TokenTargets::encode(const Tensor& poses) const {
  const int64_t B = poses.dim(1), W = sem_.W, Sw = W / sem_.r, n = T_ / W;
  std::vector<Tensor> index, codes;
  for (int64_t j = 0; j < n; ++j) {
    Tensor window = ctx_.zeros({W, B, Dp_}), decoded = ctx_.zeros({W, B, Dp_});
    slice(ctx_, poses, 0, j * W, W, window);
    model::SemScratch sc = model::sem_scratch(ctx_, sem_, B);
    model::sem_forward(ctx_, sem_, window, sc, decoded);
    index.push_back(sc.indices);
    codes.push_back(sc.quantized.reshaped({Sw, B, Dc_}));
  }
  Window w;
  w.index = ctx_.zeros({n * Sw * B});
  w.codes = ctx_.zeros({n * Sw, B, Dc_});
  concat(ctx_, index, 0, w.index);
  concat(ctx_, codes, 0, w.codes);
  return w;
}

Tensor TokenTargets::per_frame(const Window& w) const {
  const int64_t B = w.codes.dim(1);
  std::vector<Tensor> frames;
  for (int64_t t = 0; t < T_; ++t) {
    Tensor row = ctx_.zeros({1, B, Dc_});
    slice(ctx_, w.codes, 0, t / r_, 1, row);
    frames.push_back(row);
  }
  Tensor out = ctx_.zeros({T_, B, Dc_});
  concat(ctx_, frames, 0, out);
  return out;
}

void TokenTargets::forward(const model::GeneratorWeights& g, Window& w,
                           const std::vector<Tensor>& states, float weight, Tensor& loss,
                           int64_t index, bool with_grad) const {
  const int64_t S = int64_t(states.size()), B = w.codes.dim(1);
  w.states = ctx_.zeros({S, B, H_});
  concat(ctx_, states, 0, w.states);
  w.states = w.states.reshaped({S * B, H_});
  w.logits = ctx_.zeros({S * B, N_});
  linear_forward(ctx_, w.states, g.code_head, w.logits);
  if (with_grad) w.dlogits = ctx_.zeros(w.logits.shape());
  softmax_xent(ctx_, w.logits, w.index, weight, loss, index, with_grad ? &w.dlogits : nullptr);
}

Tensor TokenTargets::backward(model::GeneratorWeights& g, const Window& w) const {
  const int64_t S = T_ / r_, B = w.codes.dim(1);
  check(!w.dlogits.empty(), "train gen: the token term's forward ran without its gradient");
  Tensor dstates = ctx_.zeros({S * B, H_});
  linear_backward(ctx_, w.dlogits, w.states, g.code_head, &dstates, &g.grad.code_head.w_t,
                  &g.grad.code_head.b);
  Tensor dstate = ctx_.zeros({T_, B, H_});
  for (int64_t k = 0; k < S; ++k) {
    Tensor row = ctx_.zeros({1, B, H_});
    slice(ctx_, dstates.reshaped({S, B, H_}), 0, k, 1, row);
    slice_backward(ctx_, row, 0, k * r_, dstate);
  }
  return dstate;
}

}  // namespace casg::train
