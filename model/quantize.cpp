#include "model/quantize.hpp"

#include <memory>

namespace casg::model {

namespace {

bool ends_with(const std::string& s, const std::string& tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

}  // namespace

bool quantizable(const std::string& name, const HostParam& p) {
  // Attention's projections (in_proj_weight, out_proj.weight) run at many rows, never as GEMVs.
  const bool linear = ends_with(name, ".weight") && name.find("proj") == std::string::npos;
  const bool gru = name.find(".weight_ih_l") != std::string::npos ||
                   name.find(".weight_hh_l") != std::string::npos;
  return (linear || gru) && p.shape.size() == 2 && p.shape[1] >= 1;
}

int quantize_params(HostParams& params, WeightFormat format) {
  if (format == WeightFormat::f32) return 0;
  int count = 0;
  for (auto& [name, p] : params) {
    if (!quantizable(name, p)) continue;
    auto q = std::make_shared<QuantizedMatrix>(quantize(p.data.data(), p.shape[0], p.shape[1], format));
    p.data = dequantize(*q);
    p.quantized = std::move(q);
    ++count;
  }
  return count;
}

}  // namespace casg::model
