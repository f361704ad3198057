#pragma once
// SEM codes as tokens (issue 30, 2 a): per item, choose one code of an N-code codebook from the
// generator's logits over it, and copy that code's row of the codebook (the SEM decoder's
// input), in a recorded submission (record many frames, then run once; `frame` is a push
// constant). shaders/token_sample.comp, with the CPU reference behind the same call.
//
// The choice, per item:
//   temperature 0:  the first largest logit (the most likely code);
//   temperature T:  a draw from softmax(logits / T) restricted to the top_k largest logits
//                   (top_k 0 or >= N: all of them; a tie at the k-th place goes to the lower
//                   index), with one Philox uniform u: word 0 of the counter {frame, 0, stream,
//                   RngPurpose::token} (kernels/philox.hpp).
// The draw is the first code whose running sum of w_i = exp((l_i - max) / T) (0 outside the top
// k) passes u · Σ w. Its float sums are taken in a fixed order of kTokenChunks contiguous chunks
// (the shader's lanes): each chunk's sum in index order, the chunk sums in chunk order, then the
// running sum chunk by chunk and within the passing chunk code by code. The CPU does the same
// float operations, so both backends choose alike but where u falls within the device's exp
// rounding of a boundary.
#include <cstdint>

#include "kernels/context.hpp"

namespace casg {

// The chunks of a draw's sums: the shader's workgroup width.
constexpr int64_t kTokenChunks = 64;

// logits [B, N], keys [B, 4] (philox_keys), table [N, D]; indices [B] gets each item's code as
// a float (exact: N < 2²⁴), rows [B, D] that code's row of table.
void token_sample(Context& ctx, const Tensor& logits, const Tensor& keys, const Tensor& table,
                  uint32_t frame, float temperature, int64_t top_k, Tensor& indices, Tensor& rows);

// The reference: the same choice and copy on host arrays.
void token_sample_cpu(const float* logits, const float* keys, const float* table, int64_t B,
                      int64_t N, int64_t D, uint32_t frame, float temperature, int64_t top_k,
                      float* indices, float* rows);

}  // namespace casg
