#pragma once
// Model weights in f16 or q8 (kernels/weight_format.hpp) for the products that stream them, and
// how a model file stores them (docs/MODEL.md, "Quantised weights"):
//   f16: the weight as an F16 tensor of its shape;
//   q8:  the weight as an I8 tensor of its shape, and "<name>.scale", F32 [rows, ⌈cols / 32⌉]:
//        weight[r, c] = I8[r, c] * scale[r, c / 32].
// Every other tensor stays F32.
#include <string>

#include "io/safetensors_writer.hpp"
#include "io/weights.hpp"
#include "kernels/weight_format.hpp"
#include "model/weights_init.hpp"

namespace casg::model {

// Whether a parameter is a weight the GEMV path streams, so storing it packed pays: a Linear's
// "<name>.weight" or a GRU's "<name>.weight_ih_l<k>" / "<name>.weight_hh_l<k>", rank 2.
// Convolutions, norms, attention projections, codebooks, biases and statistics stay f32. (A layer
// whose input is not a multiple of 4 wide runs its products on the dequantised values in f32,
// unless the model pads the input, as the generator does: kernels/linear.hpp.)
bool quantizable(const std::string& name, const HostParam& p);

// Stores every quantizable parameter in `format` (f32 restores nothing: it is a no-op): each
// keeps its QuantizedMatrix and its data becomes the dequantised values, so every consumer, on
// either backend, sees the same weights. Returns how many were quantised.
int quantize_params(HostParams& params, WeightFormat format);

// The format the params' quantised weights are in (f32 when none is); one model holds one.
WeightFormat params_format(const HostParams& params);

// Params in `format`: unchanged when they are in it, quantised when they are f32; anything else
// (q8 to f16, or back to f32) is refused, naming `what`: a second rounding would compound the
// first, so only the f32 model converts.
void convert_params(HostParams& params, WeightFormat format, const std::string& what);

// ||approx - exact|| / ||exact|| over n values (0 when both are zero): a quantised weight's error,
// or a prediction's (model/one_step_error.hpp).
double relative_error(const float* approx, const float* exact, size_t n);

// The bytes write_param stores for a quantised weight (its values and, q8, its scales).
int64_t stored_bytes(const QuantizedMatrix& q);

// One parameter of `spec`'s name and shape from a model file, quantised where the file stores it
// so (F16 on a quantizable weight, or I8 with its scale); F32 and the float dtypes otherwise.
// Errors name the file and the tensor.
HostParam read_param(const io::WeightFile& file, const ParamSpec& spec);
// The parameter as read_param reads it back: its quantised form if it has one, else F32.
void write_param(io::SafetensorsWriter& w, const std::string& name, const HostParam& p);

}  // namespace casg::model
