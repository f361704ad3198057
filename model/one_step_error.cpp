#include "model/one_step_error.hpp"

#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "kernels/ar_feedback.hpp"
#include "kernels/elementwise.hpp"
#include "model/generator.hpp"

namespace casg::model {

OneStepError one_step_error(Context& ctx, const PackedModel& reference, const PackedModel& other,
                            const std::vector<float>& samples, int64_t max_frames,
                            const GenerateOptions& opt) {
  const ModelConfig& c = reference.model->config;
  GenerateOptions no_sem = opt;
  no_sem.sem = false;
  const EncodedInputs e = encode_inputs(ctx, reference, {{samples, nullptr, "one_step_error"}}, no_sem);
  ctx.run();
  const int64_t A = e.audio.dim(1), Ta = e.audio.dim(2), T = std::min(e.frames[0], max_frames);
  check(T >= 1, "one_step_error: no frames to compare");
  const std::vector<float> audio = ctx.read(e.audio);  // [1, A, Ta]
  Tensor seed = ctx.zeros({1, c.pose_dims()});
  ArSession s = ar_begin(ctx, reference.generator, nullptr, c, reference.stats, {float(e.frames[0])}, e.z,
                         seed, T, false);
  Tensor h = ctx.zeros(s.h.shape()), pred = ctx.zeros(s.pred.shape());
  Tensor products = gru_step_products(ctx, other.generator.gru, 1);
  OneStepError err;
  std::vector<float> column(static_cast<size_t>(A));
  for (int64_t t = 0; t < T; ++t) {
    for (int64_t a = 0; a < A; ++a) column[size_t(a)] = audio[size_t(a * Ta + t)];
    const Tensor chunk = ctx.from({1, A, 1}, column);
    // Frame t's input as ar_run assembles it (into x_in and the tail of gru_in, the GRU's input
    // [ELU(Linear(x)) | x]), for the other model to step from first; ar_run then rewrites the
    // head of gru_in with the reference's Linear.
    s.buf.audio = chunk;
    s.dims.Ta = 1;
    s.dims.audio_base = t;
    ar_assemble(ctx, s.dims, s.buf, t == 0 ? &s.seed : nullptr, t);
    scale(ctx, s.h, 1.0f, 0.0f, h);
    generator_frame(ctx, other.generator, s.buf.x_in, s.buf.gru_in, h, products, pred);
    ar_run(ctx, reference.generator, nullptr, s, chunk);
    ctx.run();
    const std::vector<float> want = ctx.read(s.pred), got = ctx.read(pred);
    double diff = 0, norm = 0;
    for (size_t i = 0; i < want.size(); ++i) {
      diff += double(got[i] - want[i]) * double(got[i] - want[i]);
      norm += double(want[i]) * double(want[i]);
    }
    const double rel = std::sqrt(diff / std::max(norm, 1e-30));
    err.mean += rel;
    err.max = std::max(err.max, rel);
  }
  err.frames = T;
  err.mean /= double(T);
  return err;
}

}  // namespace casg::model
