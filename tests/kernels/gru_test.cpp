#include "kernels/gru.hpp"

#include <cmath>

#include "tests/kernels/gru_reference.hpp"
#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

using test::Guarded;

using test::GruCase;
using Params = test::GruParams<float>;

Params make_params(const GruCase& c, uint32_t seed) {
  Params p;
  const float s = 1.0f / std::sqrt(float(c.H));  // PyTorch's init range
  for (int64_t l = 0; l < c.L; ++l) {
    const int64_t in = l == 0 ? c.In : c.H;
    p.w_ih.push_back(test::random_vector(3 * c.H * in, seed + 10 * l, -s, s));
    p.w_hh.push_back(test::random_vector(3 * c.H * c.H, seed + 10 * l + 1, -s, s));
    p.b_ih.push_back(test::random_vector(3 * c.H, seed + 10 * l + 2, -s, s));
    p.b_hh.push_back(test::random_vector(3 * c.H, seed + 10 * l + 3, -s, s));
  }
  return p;
}

std::string name(const GruCase& c) {
  return "T" + std::to_string(c.T) + " B" + std::to_string(c.B) + " In" + std::to_string(c.In) +
         " H" + std::to_string(c.H) + " L" + std::to_string(c.L);
}

// Sequence mode on both backends against the naive loop: out, h_n and saved gates.
void check_sequence(const GruCase& c, uint32_t seed, bool with_h0) {
  const Params p = make_params(c, seed);
  const auto x = test::random_vector(c.T * c.B * c.In, seed + 100);
  const auto h0 = with_h0 ? test::random_vector(c.L * c.B * c.H, seed + 101) : std::vector<float>{};
  std::vector<float> want_hn;
  std::vector<std::vector<float>> want_gates;
  const auto want = test::naive_gru(c, p, x, h0, &want_hn, &want_gates);
  for (int backend = 0; backend < 2; ++backend) {
    Context ctx = backend ? Context::vulkan() : Context::cpu();
    const std::string what = name(c) + (backend ? " vulkan" : " cpu") + (with_h0 ? " h0" : "");
    GruWeights w = pack_gru(ctx, c.In, c.H, test::gru_views(p));
    Tensor tx = ctx.from({c.T, c.B, c.In}, x);
    Tensor th0 = with_h0 ? ctx.from({c.L, c.B, c.H}, h0) : Tensor();
    Guarded out(ctx, {c.T, c.B, c.H}), hn(ctx, {c.L, c.B, c.H});
    GruActivations acts = gru_activations(ctx, w, c.T, c.B);
    gru_forward(ctx, w, tx, th0, out.tensor(), &hn.tensor(), &acts);
    test::expect_close(out.read(), want, 1e-4, what + " out");
    test::expect_close(hn.read(), want_hn, 1e-4, what + " h_n");
    for (int64_t l = 0; l < c.L; ++l)
      test::expect_close(ctx.read(acts.gates[l]), want_gates[l], 1e-4, what + " gates");
    // Without activations every layer shares `out`: same result.
    Guarded out2(ctx, {c.T, c.B, c.H});
    gru_forward(ctx, w, tx, th0, out2.tensor());
    test::expect_close(out2.read(), want, 1e-4, what + " out (no activations)");
  }
}

TEST(Gru, SequenceMatchesNaiveLoop) {
  const GruCase cases[] = {{1, 1, 1, 1, 1},  {5, 3, 7, 13, 2},  {4, 2, 33, 17, 1},
                           {3, 9, 8, 40, 3}, {7, 5, 11, 31, 2}, {2, 1, 3, 8, 1}};
  uint32_t seed = 1;
  for (const GruCase& c : cases) {
    check_sequence(c, seed, false);
    check_sequence(c, seed + 1, true);
    seed += 1000;
  }
}

TEST(Gru, LargeHidden) { check_sequence({2, 1, 64, 1024, 1}, 77, true); }

// Repeated gru_step equals sequence mode; a step recorded once and re-submitted T times too.
TEST(Gru, StepModesMatchSequence) {
  for (const GruCase c : {GruCase{6, 3, 10, 21, 2}, GruCase{4, 1, 5, 64, 3}}) {
    const Params p = make_params(c, 5);
    const auto x = test::random_vector(c.T * c.B * c.In, 6);
    const auto h0 = test::random_vector(c.L * c.B * c.H, 7);
    std::vector<float> want_hn;
    const auto want = test::naive_gru(c, p, x, h0, &want_hn, nullptr);
    for (int backend = 0; backend < 2; ++backend) {
      Context ctx = backend ? Context::vulkan() : Context::cpu();
      const std::string what = name(c) + (backend ? " vulkan" : " cpu");
      GruWeights w = pack_gru(ctx, c.In, c.H, test::gru_views(p));
      Tensor tx = ctx.from({c.T, c.B, c.In}, x), th0 = ctx.from({c.L, c.B, c.H}, h0);
      Tensor seq_out = ctx.zeros({c.T, c.B, c.H}), seq_hn = ctx.zeros({c.L, c.B, c.H});
      gru_forward(ctx, w, tx, th0, seq_out, &seq_hn);
      const auto seq_o = ctx.read(seq_out);
      test::expect_close(seq_o, want, 1e-4, what + " sequence");

      // Repeated single steps, on one workspace.
      Tensor products = gru_step_products(ctx, w, c.B);
      Guarded h(ctx, {c.L, c.B, c.H}, h0);
      std::vector<float> steps;
      for (int64_t t = 0; t < c.T; ++t) {
        Tensor xt = ctx.from({c.B, c.In}, x.data() + t * c.B * c.In);
        gru_step(ctx, w, xt, h.tensor(), products);
        const auto hv = h.read();
        steps.insert(steps.end(), hv.end() - c.B * c.H, hv.end());
      }
      test::expect_close(steps, seq_o, 1e-5, what + " steps vs sequence");
      test::expect_close(h.read(), ctx.read(seq_hn), 1e-5, what + " steps h_n");

      if (!backend) continue;
      // Record once, re-submit per frame with new input.
      Tensor xt = ctx.zeros({c.B, c.In});
      Guarded h2(ctx, {c.L, c.B, c.H}, h0);
      vk::Sequence recorded;
      ctx.record_into(&recorded);
      gru_step(ctx, w, xt, h2.tensor(), products);
      ctx.record_into(nullptr);
      EXPECT_EQ(recorded.dispatch_count(), size_t(3 * c.L));  // per layer: two GEMVs + gates
      std::vector<float> frames;
      for (int64_t t = 0; t < c.T; ++t) {
        ctx.write(xt, x.data() + t * c.B * c.In);
        recorded.submit();
        const auto hv = h2.read();
        frames.insert(frames.end(), hv.end() - c.B * c.H, hv.end());
      }
      test::expect_close(frames, seq_o, 1e-5, what + " re-submitted step vs sequence");
    }
  }
}

TEST(Gru, RejectsBadShapes) {
  Context ctx = Context::vulkan();
  const GruCase c{3, 2, 4, 5, 2};
  const Params p = make_params(c, 9);
  GruWeights w = pack_gru(ctx, c.In, c.H, test::gru_views(p));
  Tensor x = ctx.zeros({3, 2, 4}), out = ctx.zeros({3, 2, 5}), h = ctx.zeros({2, 2, 5});
  Tensor bad_x = ctx.zeros({3, 2, 6}), bad_out = ctx.zeros({3, 2, 4}), bad_h = ctx.zeros({1, 2, 5});
  EXPECT_THROW(gru_forward(ctx, w, bad_x, Tensor(), out), Error);
  EXPECT_THROW(gru_forward(ctx, w, x, Tensor(), bad_out), Error);
  EXPECT_THROW(gru_forward(ctx, w, x, bad_h, out), Error);
  EXPECT_THROW(gru_forward(ctx, w, x, Tensor(), out, &bad_h), Error);
  EXPECT_THROW(gru_forward(ctx, w, ctx.zeros({0, 2, 4}), Tensor(), out), Error);
  Tensor products = gru_step_products(ctx, w, 2);
  EXPECT_THROW(gru_step(ctx, w, ctx.zeros({2, 3}), h, products), Error);
  EXPECT_THROW(gru_step(ctx, w, ctx.zeros({2, 4}), bad_h, products), Error);
  Tensor wrong = gru_step_products(ctx, w, 3);
  EXPECT_THROW(gru_step(ctx, w, ctx.zeros({2, 4}), h, wrong), Error);
  GruActivations acts = gru_activations(ctx, w, 4, 2);  // wrong T
  EXPECT_THROW(gru_forward(ctx, w, x, Tensor(), out, nullptr, &acts), Error);
  EXPECT_THROW(pack_gru(ctx, 0, 5, test::gru_views(p)), Error);
}

}  // namespace
}  // namespace casg
