#pragma once
// The bridge between a model's host parameters (PyTorch layouts, model/weights_init.hpp) and
// the packed module weights the kernels use: each trained tensor is registered once with its
// gradient in the ParamSet, in the layout its backward produces its gradient in (Linear: w_t
// [in, out]; GRU: w [3H, in]; conv / norm / codebook as stored), and after every optimizer step
// the other layouts are refreshed on the device (transpose, vq_refresh_codebook). to_host reads
// the trained tensors back into PyTorch layouts (padding columns dropped), from_host writes them
// (a checkpoint's restore). A module is registered through its parameter list
// (model/params.hpp) with a Registrar.
#include <functional>
#include <string>
#include <vector>

#include "kernels/attention_backward.hpp"
#include "kernels/gru_backward.hpp"
#include "kernels/linear.hpp"
#include "kernels/vq.hpp"
#include "model/params.hpp"
#include "model/weights_init.hpp"
#include "train/optimizer.hpp"

namespace casg::train {

class Trainable {
 public:
  // Linear "<name>.weight/.bias": trains lw.w_t / lw.bias; `in` is the unpadded input width.
  // Returns the gradients (dw_t [in_padded, out], db [out]).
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
  const ParamSet& params() const { return set_; }
  void refresh(Context& ctx);  // the other layouts, after an optimizer step
  // Trained tensors in PyTorch layouts into `out` (existing entries overwritten; shapes kept).
  void to_host(Context& ctx, model::HostParams& out) const;
  // The trained tensors into a model's parameters: only names the model has (training-only
  // tensors such as the SEM's text projection stay out), each keeping the model's shape.
  void to_model(Context& ctx, model::HostParams& params) const;
  // Every trained tensor from `params` (PyTorch layouts; a missing or misshapen one is an error
  // naming it), then the other layouts refreshed: to_host's inverse.
  void from_host(Context& ctx, const model::HostParams& params);

  // Registers every trained parameter a module's list visits, with its gradient.
  class Registrar : public model::ParamVisitor {
   public:
    Registrar(Trainable& t, Context& ctx) : t_(t), ctx_(ctx) {}
    void tensor(const std::string& name, const std::vector<int64_t>& shape, model::Init init,
                double bound, Tensor& t, Tensor& grad) override;
    void linear(const std::string& name, int64_t out, int64_t in, int64_t in_padded,
                LinearWeights& w, LinearGrads& grad) override;
    void gru(const std::string& name, int64_t in, int64_t hidden, int layers, int64_t in_padded,
             GruWeights& w, GruGrads& grad) override;
    void attention(const std::string& name, int64_t embed, AttentionWeights& w,
                   AttentionGrads& grad) override;
    void codebook(const std::string& name, int64_t codes, int64_t dim, VqCodebook& cb,
                  Tensor& grad) override;
    void statistic(const std::string& name, int64_t size, model::Init init,
                   std::vector<float>& v) override;

   private:
    Trainable& t_;
    Context& ctx_;
  };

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
