#pragma once
// The bridge between a model's host parameters (PyTorch layouts, model/weights_init.hpp) and
// the packed module weights the kernels use: each trained tensor is registered once with its
// gradient in the ParamSet, in the layout its backward produces its gradient in (Linear: w_t
// [in, out]; GRU: w [3H, in]; conv / norm / codebook as stored), and after every optimizer step
// the other layouts are refreshed on the device (transpose, vq_refresh_codebook). to_host reads
// the trained tensors back into PyTorch layouts (padding columns dropped).
#include <functional>
#include <string>
#include <vector>

#include "kernels/attention_backward.hpp"
#include "kernels/gru_backward.hpp"
#include "kernels/linear.hpp"
#include "kernels/vq.hpp"
#include "model/weights_init.hpp"
#include "train/optimizer.hpp"

namespace casg::train {

class Trainable {
 public:
  // Linear "<name>.weight/.bias": trains lw.w_t / lw.bias; `in` is the unpadded input width.
  // Returns the gradients (dw_t [in_padded, out], db [out]).
  struct LinearGrads {
    Tensor w_t, b;
  };
  LinearGrads linear(Context& ctx, const std::string& name, LinearWeights& lw, int64_t in = 0);
  // nn.GRU "<name>.weight_ih_l{k}" ...; `in` is layer 0's unpadded input width.
  GruGrads gru(Context& ctx, const std::string& name, GruWeights& w, int64_t in);
  // nn.MultiheadAttention "<name>.in_proj_weight" ...
  AttentionGrads attention(Context& ctx, const std::string& name, AttentionWeights& w);
  // A tensor trained as stored (conv weights, LayerNorm, codebook codes); `refresh` runs after
  // every step (e.g. vq_refresh_codebook). Returns the gradient.
  Tensor plain(Context& ctx, const std::string& name, Tensor& t,
               std::function<void(Context&)> refresh = {});

  ParamSet& params() { return set_; }
  void refresh(Context& ctx);  // the other layouts, after an optimizer step
  // Trained tensors in PyTorch layouts into `out` (existing entries overwritten; shapes kept).
  void to_host(Context& ctx, model::HostParams& out) const;
  // The trained tensors into a model's parameters: only names the model has (training-only
  // tensors such as the SEM's text projection stay out), each keeping the model's shape.
  void to_model(Context& ctx, model::HostParams& params) const;

 private:
  struct Slot {
    enum Kind { Plain, LinearT, GruW } kind = Plain;
    std::string host_name;
    Tensor t;
    int64_t rows = 0, cols = 0,
            keep = 0;  // LinearT: [in_p, out], keep in; GruW: [3H, in_p], keep in
  };
  ParamSet set_;
  std::vector<Slot> slots_;
  std::vector<std::function<void(Context&)>> refresh_;
};

}  // namespace casg::train
