#pragma once
// One list of parameters per module (CONTRIBUTING.md "Adding a module"). Each module's
// visit_<module>_params walks its packed weights, and the gradients beside them, in a fixed
// order and names every tensor once (PyTorch state-dict style; docs/MODEL.md lists them). A
// visitor does the rest with that one list:
//   parameter_specs / init_parameters (model/weights_init): names, shapes, seeded initialisation;
//   PackVisitor (below): host parameters -> the packed tensors on a backend;
//   train::Trainable's registration: each trained tensor with its gradient, which checkpoints
//   save and restore by the same names.
// Adding a layer to a module therefore touches that module's files only.
#include <functional>
#include <string>
#include <vector>

#include "kernels/attention.hpp"
#include "kernels/attention_backward.hpp"
#include "kernels/context.hpp"
#include "kernels/gru.hpp"
#include "kernels/gru_backward.hpp"
#include "kernels/linear.hpp"
#include "kernels/vq.hpp"
#include "model/weights_init.hpp"

namespace casg::model {

using Init = ParamSpec::Init;

class ParamVisitor {
 public:
  virtual ~ParamVisitor() = default;
  // A tensor trained as stored (conv weights [out, in, k], LayerNorm weights and biases):
  // values uniform in ±bound, or ones or zeros.
  virtual void tensor(const std::string& name, const std::vector<int64_t>& shape, Init init,
                      double bound, Tensor& t, Tensor& grad) = 0;
  // nn.Linear "<name>.weight" [out, in] + "<name>.bias" [out], uniform in ±1/sqrt(in); packed
  // with in_padded > in zero input columns (0: none).
  virtual void linear(const std::string& name, int64_t out, int64_t in, int64_t in_padded,
                      LinearWeights& w, LinearGrads& grad) = 0;
  // nn.GRU "<name>.weight_ih_l{k}" ..., uniform in ±1/sqrt(hidden); layer 0 packed with
  // in_padded > in zero input columns (0: none).
  virtual void gru(const std::string& name, int64_t in, int64_t hidden, int layers,
                   int64_t in_padded, GruWeights& w, GruGrads& grad) = 0;
  // nn.MultiheadAttention "<name>.in_proj_weight" [3E, E] (uniform in ±1/sqrt(E)),
  // "<name>.in_proj_bias" (zeros) and the "<name>.out_proj" Linear.
  virtual void attention(const std::string& name, int64_t embed, AttentionWeights& w,
                         AttentionGrads& grad) = 0;
  // A VQ codebook [codes, dim], uniform in ±1/codes; its search layouts follow its codes.
  virtual void codebook(const std::string& name, int64_t codes, int64_t dim, VqCodebook& cb,
                        Tensor& grad) = 0;
  // Host values no gradient trains (normalisation statistics, the default style): ones or zeros
  // until set from data.
  virtual void statistic(const std::string& name, int64_t size, Init init,
                         std::vector<float>& v) = 0;
};

// The parameters a visit declares (names, shapes, initialisation), in its order.
std::vector<ParamSpec> list_params(const std::function<void(ParamVisitor&)>& visit);

// Conv1d "<name>.weight" [out, in, k] + "<name>.bias" [out], uniform in ±1/sqrt(in·k).
void visit_conv(ParamVisitor& v, const std::string& name, int64_t out, int64_t in, int64_t k,
                Tensor& w, Tensor& b, Tensor& gw, Tensor& gb);
// LayerNorm "<name>.weight" [d] (ones) + "<name>.bias" [d] (zeros).
void visit_layer_norm(ParamVisitor& v, const std::string& name, int64_t d, Tensor& g, Tensor& b,
                      Tensor& gg, Tensor& gb);

// Host parameters by name -> packed tensors on ctx's backend (a missing tensor is an error
// naming it). Gradients are left alone.
class PackVisitor : public ParamVisitor {
 public:
  PackVisitor(Context& ctx, const HostParams& p) : ctx_(ctx), p_(p) {}
  void tensor(const std::string& name, const std::vector<int64_t>& shape, Init init, double bound,
              Tensor& t, Tensor& grad) override;
  void linear(const std::string& name, int64_t out, int64_t in, int64_t in_padded, LinearWeights& w,
              LinearGrads& grad) override;
  void gru(const std::string& name, int64_t in, int64_t hidden, int layers, int64_t in_padded,
           GruWeights& w, GruGrads& grad) override;
  void attention(const std::string& name, int64_t embed, AttentionWeights& w,
                 AttentionGrads& grad) override;
  void codebook(const std::string& name, int64_t codes, int64_t dim, VqCodebook& cb,
                Tensor& grad) override;
  void statistic(const std::string& name, int64_t size, Init init, std::vector<float>& v) override;

 private:
  Context& ctx_;
  const HostParams& p_;
};

}  // namespace casg::model
