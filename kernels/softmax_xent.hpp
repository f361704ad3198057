#pragma once
// Softmax cross-entropy of logits against integer class targets (issue 30, 2 a: the generator's
// code logits against the codes the SEM encoder gives the recorded motion).
// shaders/softmax_xent.comp, with the CPU reference behind the same call.
//
//   loss[loss_index] += weight · mean over the N rows of −log softmax(logits_n)[target_n],
//   dlogits          += weight / N · (softmax(logits_n) − onehot(target_n))   (when given),
// the log-softmax taken from the row's maximum, so extreme logits give finite values. The loss
// is a per-row pass then reduce_sum (kernels/reduce.hpp): no float atomics, the same bits on
// every run.
//
// Targets are class indices stored as floats. One that is not an integer in [0, C) is refused
// on the CPU backend (an error naming the row); on Vulkan the dispatch cannot see the values
// without a read-back, so such a row adds NaN to the loss (a trainer's non-finite check then
// stops) and leaves its dlogits row untouched; no buffer is read out of bounds.
#include <cstdint>

#include "kernels/context.hpp"

namespace casg {

// logits [N, C], targets [N], loss a vector (loss_index inside it), dlogits [N, C] or null.
void softmax_xent(Context& ctx, const Tensor& logits, const Tensor& targets, float weight,
                  Tensor& loss, int64_t loss_index, Tensor* dlogits);

// The reference: returns the mean over rows of −log softmax[target] (not weighted) and, when
// dlogits is given, adds scale · (softmax − onehot) to it. Refuses a bad target as above.
double softmax_xent_cpu(const float* logits, const float* targets, int64_t N, int64_t C,
                        float scale, float* dlogits);

}  // namespace casg
