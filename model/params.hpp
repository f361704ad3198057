#pragma once
// Shared by the module files: host parameters by name -> packed Context tensors.
#include <string>

#include "core/error.hpp"
#include "kernels/context.hpp"
#include "kernels/gru.hpp"
#include "kernels/linear.hpp"
#include "model/weights_init.hpp"

namespace casg::model {

inline const HostParam& param(const HostParams& p, const std::string& name) {
  auto it = p.find(name);
  check(it != p.end(), "model: missing tensor '" + name + "'");
  return it->second;
}

inline Tensor upload(Context& ctx, const HostParams& p, const std::string& name) {
  const HostParam& h = param(p, name);
  return ctx.from(Shape(h.shape.begin(), h.shape.end()), h.data);
}

// PyTorch Linear "<name>.weight" [out, in] + "<name>.bias"; in_padded > in appends zero columns.
inline LinearWeights pack_linear_param(Context& ctx, const HostParams& p, const std::string& name,
                                       int64_t in_padded = 0) {
  const HostParam& w = param(p, name + ".weight");
  const HostParam& b = param(p, name + ".bias");
  const int64_t out = w.shape[0], in = w.shape[1];
  if (w.quantized)
    return pack_linear_quantized(
        ctx, in_padded > in ? pad_columns(*w.quantized, in_padded) : *w.quantized, b.data.data());
  if (in_padded <= in) return pack_linear(ctx, w.data.data(), b.data.data(), out, in);
  std::vector<float> padded(static_cast<size_t>(out * in_padded), 0.0f);
  for (int64_t o = 0; o < out; ++o)
    std::copy(w.data.begin() + o * in, w.data.begin() + (o + 1) * in,
              padded.begin() + o * in_padded);
  return pack_linear(ctx, padded.data(), b.data.data(), out, in_padded);
}

// PyTorch nn.GRU "<name>.weight_ih_l{k}" ...; in_padded > in appends zero input columns.
inline GruWeights pack_gru_param(Context& ctx, const HostParams& p, const std::string& name,
                                 int64_t in, int64_t hidden, int layers, int64_t in_padded = 0) {
  std::vector<GruLayerParams> lp;
  std::vector<std::vector<float>> keep;
  std::vector<QuantizedMatrix> keep_quantized;
  keep_quantized.reserve(static_cast<size_t>(layers));  // pointers into it stay valid
  for (int l = 0; l < layers; ++l) {
    const std::string k = std::to_string(l);
    const HostParam& ih = param(p, name + ".weight_ih_l" + k);
    const HostParam& hh = param(p, name + ".weight_hh_l" + k);
    const float* wih = ih.data.data();
    const bool padded = l == 0 && in_padded > in;
    if (padded) {
      std::vector<float> wide(static_cast<size_t>(3 * hidden * in_padded), 0.0f);
      for (int64_t o = 0; o < 3 * hidden; ++o)
        std::copy(wih + o * in, wih + (o + 1) * in, wide.begin() + o * in_padded);
      keep.push_back(std::move(wide));
      wih = keep.back().data();
    }
    const QuantizedMatrix* q_ih = ih.quantized.get();
    if (q_ih && padded) {
      keep_quantized.push_back(pad_columns(*q_ih, in_padded));
      q_ih = &keep_quantized.back();
    }
    lp.push_back({wih, hh.data.data(), param(p, name + ".bias_ih_l" + k).data.data(),
                  param(p, name + ".bias_hh_l" + k).data.data(), q_ih, hh.quantized.get()});
  }
  return pack_gru(ctx, in_padded > in ? in_padded : in, hidden, lp);
}

}  // namespace casg::model
