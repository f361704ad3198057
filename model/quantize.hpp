#pragma once
// Model weights in f16 or q8 (kernels/weight_format.hpp) for the products that stream them.
#include <string>

#include "kernels/weight_format.hpp"
#include "model/weights_init.hpp"

namespace casg::model {

// Whether a parameter is a weight the GEMV path streams, so storing it packed pays: a Linear's
// "<name>.weight" or a GRU's "<name>.weight_ih_l<k>" / "<name>.weight_hh_l<k>", rank 2.
// Convolutions, norms, attention projections, codebooks, biases and statistics stay f32. (A layer
// whose input is not a multiple of 4 wide runs its few-row products on the dequantised values in
// f32, unless the model pads the input, as the generator does: kernels/linear.cpp.)
bool quantizable(const std::string& name, const HostParam& p);

// Stores every quantizable parameter in `format` (f32 restores nothing: it is a no-op): each
// keeps its QuantizedMatrix and its data becomes the dequantised values, so every consumer, on
// either backend, sees the same weights. Returns how many were quantised.
int quantize_params(HostParams& params, WeightFormat format);

}  // namespace casg::model
