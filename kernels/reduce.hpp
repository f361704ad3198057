#pragma once
// Sum reductions on the device into a small buffer (loss values, gradient norms): two passes of
// shaders/reduce.comp, fixed order, so a result is bitwise reproducible on one backend. The
// result stays on the device (ctx.read it when needed); the CPU reference sums in double.
#include <vector>

#include "kernels/context.hpp"

namespace casg {

// out[out_index] = scale * Σ x (squares: Σ x²); with accumulate, out[out_index] += that.
void reduce_sum(Context& ctx, const Tensor& x, Tensor& out, int64_t out_index = 0,
                float scale = 1.0f, bool squares = false, bool accumulate = false);

// out[out_index] (+)= scale * Σ over every tensor of Σ x² (global gradient norm²), one pass-1
// dispatch per tensor into one partials buffer and one pass 2.
void sum_of_squares(Context& ctx, const std::vector<const Tensor*>& xs, Tensor& out,
                    int64_t out_index = 0, float scale = 1.0f, bool accumulate = false);

}  // namespace casg
