#include "model/params.hpp"

#include <cmath>

#include "core/error.hpp"

namespace casg::model {

void visit_conv(ParamVisitor& v, const std::string& name, int64_t out, int64_t in, int64_t k,
                Tensor& w, Tensor& b, Tensor& gw, Tensor& gb) {
  const double bound = 1.0 / std::sqrt(double(in * k));
  v.tensor(name + ".weight", {out, in, k}, Init::Uniform, bound, w, gw);
  v.tensor(name + ".bias", {out}, Init::Uniform, bound, b, gb);
}

void visit_layer_norm(ParamVisitor& v, const std::string& name, int64_t d, Tensor& g, Tensor& b,
                      Tensor& gg, Tensor& gb) {
  v.tensor(name + ".weight", {d}, Init::Ones, 0, g, gg);
  v.tensor(name + ".bias", {d}, Init::Zeros, 0, b, gb);
}

namespace {

const HostParam& param(const HostParams& p, const std::string& name) {
  auto it = p.find(name);
  check(it != p.end(), "model: missing tensor '" + name + "'");
  return it->second;
}

// [rows, cols] -> [rows, padded] with zero columns appended.
std::vector<float> zero_padded_columns(const float* w, int64_t rows, int64_t cols, int64_t padded) {
  std::vector<float> out(static_cast<size_t>(rows * padded), 0.0f);
  for (int64_t r = 0; r < rows; ++r) std::copy(w + r * cols, w + (r + 1) * cols, &out[r * padded]);
  return out;
}

}  // namespace

// Shapes are load_model's to check (against parameter_specs, the same lists): packing trusts them.
void PackVisitor::tensor(const std::string& name, const std::vector<int64_t>&, Init, double,
                         Tensor& t, Tensor&) {
  const HostParam& h = param(p_, name);
  t = ctx_.from(Shape(h.shape.begin(), h.shape.end()), h.data);
}

void PackVisitor::linear(const std::string& name, int64_t out, int64_t in, int64_t in_padded,
                         LinearWeights& lw, LinearGrads&) {
  const HostParam& w = param(p_, name + ".weight");
  const HostParam& b = param(p_, name + ".bias");
  const bool padded = in_padded > in;
  if (w.quantized) {
    lw = pack_linear_quantized(
        ctx_, padded ? casg::pad_columns(*w.quantized, in_padded) : *w.quantized, b.data.data());
  } else if (padded) {
    const std::vector<float> wide = zero_padded_columns(w.data.data(), out, in, in_padded);
    lw = pack_linear(ctx_, wide.data(), b.data.data(), out, in_padded);
  } else {
    lw = pack_linear(ctx_, w.data.data(), b.data.data(), out, in);
  }
}

void PackVisitor::gru(const std::string& name, int64_t in, int64_t hidden, int layers,
                      int64_t in_padded, GruWeights& w, GruGrads&) {
  std::vector<GruLayerParams> lp;
  std::vector<std::vector<float>> keep;
  std::vector<QuantizedMatrix> keep_quantized;
  keep_quantized.reserve(static_cast<size_t>(layers));  // pointers into it stay valid
  const bool pad = in_padded > in;
  for (int l = 0; l < layers; ++l) {
    const std::string k = std::to_string(l);
    const HostParam& ih = param(p_, name + ".weight_ih_l" + k);
    const HostParam& hh = param(p_, name + ".weight_hh_l" + k);
    const float* wih = ih.data.data();
    const bool padded = l == 0 && pad;
    if (padded) {
      keep.push_back(zero_padded_columns(wih, 3 * hidden, in, in_padded));
      wih = keep.back().data();
    }
    const QuantizedMatrix* q_ih = ih.quantized.get();
    if (q_ih && padded) {
      keep_quantized.push_back(casg::pad_columns(*q_ih, in_padded));
      q_ih = &keep_quantized.back();
    }
    lp.push_back({wih, hh.data.data(), param(p_, name + ".bias_ih_l" + k).data.data(),
                  param(p_, name + ".bias_hh_l" + k).data.data(), q_ih, hh.quantized.get()});
  }
  w = pack_gru(ctx_, pad ? in_padded : in, hidden, lp);
}

void PackVisitor::attention(const std::string& name, int64_t embed, AttentionWeights& w,
                            AttentionGrads&) {
  w = pack_attention(ctx_, param(p_, name + ".in_proj_weight").data.data(),
                     param(p_, name + ".in_proj_bias").data.data(),
                     param(p_, name + ".out_proj.weight").data.data(),
                     param(p_, name + ".out_proj.bias").data.data(), embed);
}

void PackVisitor::codebook(const std::string& name, int64_t codes, int64_t dim, VqCodebook& cb,
                           Tensor&) {
  const HostParam& h = param(p_, name);
  cb = pack_codebook(ctx_, h.data.data(), codes, dim);
}

void PackVisitor::statistic(const std::string& name, int64_t, Init, std::vector<float>& v) {
  v = param(p_, name).data;
}

}  // namespace casg::model
