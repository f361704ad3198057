#include "kernels/attention.hpp"

#include <cmath>
#include <tuple>

#include "tests/kernels/attention_reference.hpp"
#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

using test::Guarded;

struct AttnCase {
  int64_t B, Tq, Tk, heads, dim;
};

TEST(Attention, MatchesNaiveLoop) {
  const AttnCase cases[] = {{1, 1, 1, 1, 1},     {2, 7, 7, 3, 5},    {1, 13, 29, 2, 17},
                            {3, 33, 33, 4, 8},   {1, 31, 9, 1, 100}, {2, 5, 67, 2, 3},
                            {1, 256, 256, 4, 64}};
  uint32_t seed = 1;
  for (const AttnCase& c : cases)
    for (int variant = 0; variant < 4; ++variant) {
      const bool with_bias = variant & 1, causal = variant & 2;
      if (c.Tq * c.Tk > 10000 && variant != 3) continue;  // the large case once, with everything
      const int64_t E = c.heads * c.dim;
      const auto q = test::random_vector(c.B * c.Tq * E, seed++, -2, 2);
      const auto k = test::random_vector(c.B * c.Tk * E, seed++, -2, 2);
      const auto v = test::random_vector(c.B * c.Tk * E, seed++);
      const auto bias = with_bias ? test::random_vector(c.heads * c.Tq * c.Tk, seed++, -3, 3)
                                  : std::vector<float>{};
      const auto want = test::naive_attention(q, k, v, bias, c.B, c.Tq, c.Tk, c.heads, E, causal);
      for (int backend = 0; backend < 2; ++backend) {
        Context ctx = backend ? Context::vulkan() : Context::cpu();
        Tensor tq = ctx.from({c.B, c.Tq, E}, q), tk = ctx.from({c.B, c.Tk, E}, k),
               tv = ctx.from({c.B, c.Tk, E}, v);
        Tensor tb = with_bias ? ctx.from({c.heads, c.Tq, c.Tk}, bias) : Tensor();
        Guarded out(ctx, {c.B, c.Tq, E});
        attention(ctx, tq, tk, tv, c.heads, tb, causal, out.tensor());
        test::expect_close(out.read(), want, 1e-4,
                           "attention B" + std::to_string(c.B) + " Tq" + std::to_string(c.Tq) +
                               " Tk" + std::to_string(c.Tk) + " h" + std::to_string(c.heads) +
                               " d" + std::to_string(c.dim) + (with_bias ? " bias" : "") +
                               (causal ? " causal" : "") + (backend ? " vulkan" : " cpu"));
      }
    }
}

// Every tile the tuner may choose (and 3 query rows, not a power of two) on Vulkan: query
// counts below, at and past a tile's rows, head dims that fill the lanes and that do not.
TEST(Attention, EveryTileMatchesTheNaiveLoop) {
  const AttnCase cases[] = {
      {1, 1, 1, 1, 1}, {2, 7, 11, 3, 5}, {1, 37, 37, 2, 64}, {1, 19, 40, 1, 130}};
  std::vector<TileVariant> tiles = attention_candidates();
  tiles.push_back({3, 32});
  Context ctx = Context::vulkan();
  uint32_t seed = 500;
  for (const AttnCase& c : cases)
    for (bool causal : {false, true}) {
      const int64_t E = c.heads * c.dim;
      const auto q = test::random_vector(c.B * c.Tq * E, seed++, -2, 2);
      const auto k = test::random_vector(c.B * c.Tk * E, seed++, -2, 2);
      const auto v = test::random_vector(c.B * c.Tk * E, seed++);
      const auto bias = test::random_vector(c.heads * c.Tq * c.Tk, seed++, -3, 3);
      const auto want = test::naive_attention(q, k, v, bias, c.B, c.Tq, c.Tk, c.heads, E, causal);
      Tensor tq = ctx.from({c.B, c.Tq, E}, q), tk = ctx.from({c.B, c.Tk, E}, k),
             tv = ctx.from({c.B, c.Tk, E}, v), tb = ctx.from({c.heads, c.Tq, c.Tk}, bias);
      for (const TileVariant& tile : tiles) {
        Guarded out(ctx, {c.B, c.Tq, E});
        attention(ctx, tq, tk, tv, c.heads, tb, causal, out.tensor(), 0.0f, tile);
        test::expect_close(out.read(), want, 1e-4,
                           "attention tile " + tile.name() + " Tq" + std::to_string(c.Tq) + " Tk" +
                               std::to_string(c.Tk) + " d" + std::to_string(c.dim) +
                               (causal ? " causal" : ""));
      }
    }
}

// Large logits: the streaming softmax must stay finite and exact.
TEST(Attention, LargeScoresStayStable) {
  const int64_t B = 1, T = 40, heads = 2, dim = 16, E = heads * dim;
  const auto q = test::random_vector(B * T * E, 3, -30, 30),
             k = test::random_vector(B * T * E, 4, -30, 30);
  const auto v = test::random_vector(B * T * E, 5);
  const auto want = test::naive_attention(q, k, v, {}, B, T, T, heads, E, true);
  Context ctx = Context::vulkan();
  Guarded out(ctx, {B, T, E});
  attention(ctx, ctx.from({B, T, E}, q), ctx.from({B, T, E}, k), ctx.from({B, T, E}, v), heads,
            Tensor(), true, out.tensor());
  test::expect_close(out.read(), want, 1e-4, "attention large scores");
}

TEST(Attention, BlockMatchesComposition) {
  for (auto [B, T, heads, dim] :
       {std::tuple{1, 1, 1, 4}, std::tuple{2, 19, 4, 8}, std::tuple{1, 37, 3, 7}}) {
    const int64_t E = heads * dim;
    const auto x = test::random_vector(B * T * E, 21);
    const auto w_in = test::random_vector(3 * E * E, 22, -0.3f, 0.3f),
               b_in = test::random_vector(3 * E, 23);
    const auto w_out = test::random_vector(E * E, 24, -0.3f, 0.3f),
               b_out = test::random_vector(E, 25);
    const auto bias = test::random_vector(heads * T * T, 26);
    // Naive: projections, attention, output projection.
    std::vector<float> q(B * T * E), k(B * T * E), v(B * T * E);
    for (int64_t r = 0; r < B * T; ++r)
      for (int64_t o = 0; o < 3 * E; ++o) {
        double s = b_in[o];
        for (int64_t i = 0; i < E; ++i) s += double(w_in[o * E + i]) * x[r * E + i];
        (o < E ? q : o < 2 * E ? k : v)[r * E + o % E] = float(s);
      }
    for (bool causal : {false, true}) {
      const auto att = test::naive_attention(q, k, v, bias, B, T, T, heads, E, causal);
      std::vector<float> want(B * T * E);
      for (int64_t r = 0; r < B * T; ++r)
        for (int64_t o = 0; o < E; ++o) {
          double s = b_out[o];
          for (int64_t i = 0; i < E; ++i) s += double(w_out[o * E + i]) * att[r * E + i];
          want[r * E + o] = float(s);
        }
      for (int backend = 0; backend < 2; ++backend) {
        Context ctx = backend ? Context::vulkan() : Context::cpu();
        AttentionWeights w =
            pack_attention(ctx, w_in.data(), b_in.data(), w_out.data(), b_out.data(), E);
        Guarded out(ctx, {B, T, E});
        attention_block(ctx, ctx.from({B, T, E}, x), w, heads, ctx.from({heads, T, T}, bias),
                        causal, out.tensor());
        test::expect_close(
            out.read(), want, 1e-4,
            "attention_block T" + std::to_string(T) + (backend ? " vulkan" : " cpu"));
      }
    }
  }
}

TEST(Attention, RejectsBadShapes) {
  Context ctx = Context::vulkan();
  Tensor q = ctx.zeros({2, 5, 8}), k = ctx.zeros({2, 6, 8}), v = ctx.zeros({2, 6, 8});
  Tensor out = ctx.zeros({2, 5, 8});
  EXPECT_THROW(attention(ctx, q, k, v, 3, Tensor(), false, out), Error);  // 8 % 3
  EXPECT_THROW(attention(ctx, q, ctx.zeros({2, 6, 4}), v, 2, Tensor(), false, out), Error);
  EXPECT_THROW(attention(ctx, q, k, ctx.zeros({2, 5, 8}), 2, Tensor(), false, out), Error);
  EXPECT_THROW(attention(ctx, q, k, v, 2, Tensor(), false, k), Error);
  EXPECT_THROW(attention(ctx, q, k, v, 2, ctx.zeros({2, 5, 5}), false, out), Error);
  std::vector<float> w(3 * 8 * 8, 0.0f);
  AttentionWeights aw = pack_attention(ctx, w.data(), nullptr, w.data(), nullptr, 8);
  EXPECT_THROW(attention_block(ctx, q, aw, 3, Tensor(), false, out), Error);
  EXPECT_THROW(attention_block(ctx, ctx.zeros({2, 5, 4}), aw, 2, Tensor(), false, out), Error);
  EXPECT_THROW(attention_block(ctx, q, aw, 2, Tensor(), false, k), Error);
}

}  // namespace
}  // namespace casg
