#include "model/one_step_error.hpp"

#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "kernels/ar_feedback.hpp"
#include "kernels/concat.hpp"
#include "kernels/elementwise.hpp"
#include "kernels/mdn.hpp"
#include "model/generator.hpp"
#include "model/quantize.hpp"

namespace casg::model {

OneStepError one_step_error(Context& ctx, const PackedModel& reference, const PackedModel& other,
                            const std::vector<float>& samples, int64_t max_frames,
                            const GenerateOptions& opt) {
  const ModelConfig& c = reference.model->config;
  GenerateOptions no_sem = opt;
  no_sem.sem = false;
  const EncodedInputs e =
      encode_inputs(ctx, reference, {{samples, nullptr, "one_step_error"}}, no_sem);
  const int64_t T = std::min(e.frames[0], max_frames);
  check(T >= 1, "one_step_error: no frames to compare");
  Tensor seed = ctx.zeros({1, c.pose_dims()});
  ArSession s = ar_begin(ctx, reference.generator, nullptr, c, reference.stats,
                         {float(e.frames[0])}, e.z, seed, T, false);
  // ar_run's loop with the whole clip's audio, the other model stepping first from the same
  // state: x_in and the tail of gru_in (the GRU's input [ELU(Linear(x)) | x]) as ar_assemble /
  // ar_step wrote them, and a copy of h. Each frame's two predictions are kept in rows of
  // [T, Dout], so the whole loop is one submission and one read. An mdn head's outputs are its
  // mixtures; the loop goes on from their most likely frame (temperature 0).
  s.buf.audio = e.audio;
  s.dims.Ta = e.audio.dim(2);
  s.dims.audio_base = 0;
  ar_assemble(ctx, s.dims, s.buf, &s.seed, 0);
  const bool mdn = reference.generator.K > 0;
  const int64_t Dout = reference.generator.Dout;
  Tensor h = ctx.zeros(s.h.shape()), out = ctx.zeros({1, Dout});
  Tensor& want_out = mdn ? s.head : s.pred;
  Tensor products = gru_step_products(ctx, other.generator.gru, 1);
  Tensor want_rows = ctx.zeros({T, Dout}), got_rows = ctx.zeros({T, Dout});
  for (int64_t t = 0; t < T; ++t) {
    scale(ctx, s.h, 1.0f, 0.0f, h);
    generator_frame(ctx, other.generator, s.buf.x_in, s.buf.gru_in, h, products, out);
    generator_frame(ctx, reference.generator, s.buf.x_in, s.buf.gru_in, s.h, s.gru_products,
                    want_out);
    slice_backward(ctx, out, 0, t, got_rows);  // into zeros: a copy
    slice_backward(ctx, want_out, 0, t, want_rows);
    if (mdn)
      mdn_sample(ctx, s.head, s.keys, reference.generator.K, MdnLimits{}, uint32_t(t), 0.0f,
                 s.pred);
    ar_step(ctx, s.dims, s.buf, s.pred, t);
  }
  ctx.run();
  const std::vector<float> want = ctx.read(want_rows), got = ctx.read(got_rows);
  OneStepError err;
  const size_t D = size_t(Dout);
  for (int64_t t = 0; t < T; ++t) {
    const double rel = relative_error(got.data() + size_t(t) * D, want.data() + size_t(t) * D, D);
    err.mean += rel;
    err.max = std::max(err.max, rel);
  }
  err.frames = T;
  err.mean /= double(T);
  return err;
}

}  // namespace casg::model
