#pragma once
// Every parameter of a CASG model by its tensor name (PyTorch state-dict style; docs/MODEL.md
// lists them), its shape, and a seeded initialisation like PyTorch's defaults, as each module's
// parameter list (model/params.hpp) declares them: Linear / Conv1d
// weights and biases uniform in +-1/sqrt(fan_in), GRU parameters uniform in +-1/sqrt(hidden),
// LayerNorm weight 1 / bias 0, the VQ codebook uniform in +-1/codes, normalisation statistics
// mean 0 / std 1 and the default style 0 until set from data.
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "kernels/weight_format.hpp"
#include "model/config.hpp"

namespace casg::model {

struct ParamSpec {
  enum class Init { Uniform, Ones, Zeros };
  std::string name;
  std::vector<int64_t> shape;
  Init init = Init::Uniform;
  double bound = 0;     // Uniform: values in [-bound, bound]
  bool trained = true;  // false: a statistic, set from data (model/statistics.hpp)
};

struct HostParam {
  std::vector<int64_t> shape;
  std::vector<float> data;
  // A weight stored in f16 or q8 (model/quantize.hpp): data then holds its dequantised values,
  // and the GEMV path reads it packed.
  std::shared_ptr<const QuantizedMatrix> quantized;
};
using HostParams = std::map<std::string, HostParam>;

std::vector<ParamSpec> parameter_specs(const ModelConfig& c);
// The same seed gives the same weights on every run (std::mt19937_64, tensors in spec order).
HostParams init_parameters(const ModelConfig& c, uint64_t seed);
// The same rule over any list (a module outside the model: the discriminator).
HostParams init_params(const std::vector<ParamSpec>& specs, uint64_t seed);
int64_t parameter_count(const ModelConfig& c);  // trainable parameters (statistics excluded)

}  // namespace casg::model
