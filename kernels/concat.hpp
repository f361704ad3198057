#pragma once
// Concatenation and slicing along any dim (negative dims count from the end), one strided-copy
// dispatch per input (shaders/strided_copy.comp). Each is the other's backward:
//   concat's backward: slice dy into each input's range (concat_backward);
//   slice's backward: add dy into dx's range (slice_backward).
#include <vector>

#include "kernels/context.hpp"

namespace casg {

// out = cat(inputs, dim); every input matches out's shape except along dim, whose sizes sum to
// out's.
void concat(Context& ctx, const std::vector<Tensor>& inputs, int dim, Tensor& out);
// out = x.narrow(dim, start, length); out's shape is x's with dim = length.
void slice(Context& ctx, const Tensor& x, int dim, int64_t start, int64_t length, Tensor& out);

// *dxs[i] = dy's slice for input i (overwritten); every entry must be given (its size along
// dim says where its slice starts).
void concat_backward(Context& ctx, const Tensor& dy, int dim, const std::vector<Tensor*>& dxs);
// dx[.., start : start + dy.dim(dim), ..] += dy; the rest of dx is left as it is.
void slice_backward(Context& ctx, const Tensor& dy, int dim, int64_t start, Tensor& dx);

namespace detail {
// The shared strided copy (or add): `outer` blocks of `chunk` floats.
void strided_copy_cpu(const float* src, float* dst, int64_t outer, int64_t chunk,
                      int64_t src_stride, int64_t dst_stride, bool accumulate);
}  // namespace detail

}  // namespace casg
