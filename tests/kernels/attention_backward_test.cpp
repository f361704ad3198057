#include "kernels/attention_backward.hpp"

#include <cmath>
#include <functional>

#include "tests/kernels/attention_reference.hpp"
#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

using test::Guarded;
using test::naive_attention;
using Vec = std::vector<double>;

Vec rnd(size_t n, uint32_t seed, double s = 1.0) {
  auto v = test::random_vector(n, seed, -float(s), float(s));
  return {v.begin(), v.end()};
}
std::vector<float> to_f(const Vec& v) { return {v.begin(), v.end()}; }

double dot(const Vec& a, const Vec& b) {
  double s = 0;
  for (size_t i = 0; i < a.size(); ++i) s += a[i] * b[i];
  return s;
}

std::vector<float> fd(Vec& v, const std::function<double()>& loss) {
  return test::central_differences(v, loss);
}

TEST(AttentionBackward, CpuMatchesFiniteDifferences) {
  struct C {
    int64_t B, Tq, Tk, heads, dim;
    bool bias, causal;
  };
  for (C c : {C{2, 3, 3, 2, 2, true, true}, C{1, 3, 4, 2, 3, true, false},
              C{2, 4, 4, 1, 4, false, true}}) {
    const int64_t E = c.heads * c.dim;
    Vec q = rnd(c.B * c.Tq * E, 1, 1.5), k = rnd(c.B * c.Tk * E, 2, 1.5),
        v = rnd(c.B * c.Tk * E, 3);
    Vec bias = c.bias ? rnd(c.heads * c.Tq * c.Tk, 4) : Vec(), R = rnd(c.B * c.Tq * E, 5);
    Context cpu = Context::cpu();
    Tensor tq = cpu.from({c.B, c.Tq, E}, to_f(q)), tk = cpu.from({c.B, c.Tk, E}, to_f(k));
    Tensor tv = cpu.from({c.B, c.Tk, E}, to_f(v)), tdo = cpu.from({c.B, c.Tq, E}, to_f(R));
    Tensor tb = c.bias ? cpu.from({c.heads, c.Tq, c.Tk}, to_f(bias)) : Tensor();
    Tensor dq = cpu.zeros(tq.shape()), dk = cpu.zeros(tk.shape()), dv = cpu.zeros(tv.shape());
    Tensor db = cpu.zeros({c.heads, c.Tq, c.Tk});
    attention_backward(cpu, tq, tk, tv, c.heads, tb, c.causal, tdo, &dq, &dk, &dv,
                       c.bias ? &db : nullptr);
    auto loss = [&] {
      return dot(naive_attention(q, k, v, bias, c.B, c.Tq, c.Tk, c.heads, E, c.causal), R);
    };
    test::expect_close(cpu.read(dq), fd(q, loss), 1e-4, "attention dq");
    test::expect_close(cpu.read(dk), fd(k, loss), 1e-4, "attention dk");
    test::expect_close(cpu.read(dv), fd(v, loss), 1e-4, "attention dv");
    if (c.bias) test::expect_close(cpu.read(db), fd(bias, loss), 1e-4, "attention dbias");
  }
}

TEST(AttentionBackward, BlockCpuMatchesFiniteDifferences) {
  const int64_t B = 2, T = 3, E = 4, heads = 2;
  Vec x = rnd(B * T * E, 1), wi = rnd(3 * E * E, 2), bi = rnd(3 * E, 3), wo = rnd(E * E, 4);
  Vec bo = rnd(E, 5), bias = rnd(heads * T * T, 6), R = rnd(B * T * E, 7);
  auto forward = [&] {
    Vec qkv(B * T * 3 * E);
    for (int64_t r = 0; r < B * T; ++r)
      for (int64_t o = 0; o < 3 * E; ++o) {
        double s = bi[o];
        for (int64_t c = 0; c < E; ++c) s += x[r * E + c] * wi[o * E + c];
        qkv[r * 3 * E + o] = s;
      }
    Vec q(B * T * E), k(B * T * E), v(B * T * E);
    for (int64_t r = 0; r < B * T; ++r)
      for (int64_t c = 0; c < E; ++c) {
        q[r * E + c] = qkv[r * 3 * E + c];
        k[r * E + c] = qkv[r * 3 * E + E + c];
        v[r * E + c] = qkv[r * 3 * E + 2 * E + c];
      }
    Vec a = naive_attention(q, k, v, bias, B, T, T, heads, E, true), out(B * T * E);
    for (int64_t r = 0; r < B * T; ++r)
      for (int64_t o = 0; o < E; ++o) {
        double s = bo[o];
        for (int64_t c = 0; c < E; ++c) s += a[r * E + c] * wo[o * E + c];
        out[r * E + o] = s;
      }
    return dot(out, R);
  };
  Context cpu = Context::cpu();
  auto f = [](const Vec& v) { return to_f(v); };
  auto wif = f(wi), bif = f(bi), wof = f(wo), bof = f(bo);
  AttentionWeights w = pack_attention(cpu, wif.data(), bif.data(), wof.data(), bof.data(), E);
  Tensor tx = cpu.from({B, T, E}, f(x)), tb = cpu.from({heads, T, T}, f(bias));
  Tensor tdo = cpu.from({B, T, E}, f(R)), dx = cpu.zeros({B, T, E}), db = cpu.zeros({heads, T, T});
  AttentionGrads g = attention_grads(cpu, w);
  attention_block_backward(cpu, tx, w, heads, tb, true, tdo, &dx, g, &db);
  auto transpose = [](const std::vector<float>& a, int64_t rows, int64_t cols) {
    std::vector<float> t(a.size());
    for (int64_t r = 0; r < rows; ++r)
      for (int64_t c = 0; c < cols; ++c) t[c * rows + r] = a[r * cols + c];
    return t;
  };
  test::expect_close(cpu.read(dx), fd(x, forward), 1e-4, "block dx");
  test::expect_close(transpose(cpu.read(g.in_w_t), E, 3 * E), fd(wi, forward), 1e-4,
                     "block d in_w");
  test::expect_close(cpu.read(g.in_b), fd(bi, forward), 1e-4, "block d in_b");
  test::expect_close(transpose(cpu.read(g.out_w_t), E, E), fd(wo, forward), 1e-4, "block d out_w");
  test::expect_close(cpu.read(g.out_b), fd(bo, forward), 1e-4, "block d out_b");
  test::expect_close(cpu.read(db), fd(bias, forward), 1e-4, "block dbias");
}

TEST(AttentionBackward, VulkanMatchesCpu) {
  struct C {
    int64_t B, Tq, Tk, heads, dim;
    bool bias, causal;
  };
  Context cpu = Context::cpu(), gpu = Context::vulkan();
  uint32_t seed = 50;
  for (C c : {C{2, 37, 37, 4, 16, true, true}, C{3, 20, 70, 2, 32, false, false},
              C{1, 65, 129, 1, 80, true, false}, C{1, 128, 128, 2, 64, false, true}}) {
    const int64_t E = c.heads * c.dim;
    auto q = test::random_vector(c.B * c.Tq * E, seed++),
         k = test::random_vector(c.B * c.Tk * E, seed++);
    auto v = test::random_vector(c.B * c.Tk * E, seed++),
         R = test::random_vector(c.B * c.Tq * E, seed++);
    auto bias = test::random_vector(c.heads * c.Tq * c.Tk, seed++),
         db0 = test::random_vector(bias.size(), seed++);
    std::vector<float> got[4], want[4];
    for (int be = 0; be < 2; ++be) {
      Context& ctx = be ? gpu : cpu;
      Tensor tq = ctx.from({c.B, c.Tq, E}, q), tk = ctx.from({c.B, c.Tk, E}, k);
      Tensor tv = ctx.from({c.B, c.Tk, E}, v), tdo = ctx.from({c.B, c.Tq, E}, R);
      Tensor tb = c.bias ? ctx.from({c.heads, c.Tq, c.Tk}, bias) : Tensor();
      Guarded dq(ctx, tq.shape()), dk(ctx, tk.shape()), dv(ctx, tv.shape());
      Guarded db(ctx, {c.heads, c.Tq, c.Tk}, db0);
      attention_backward(ctx, tq, tk, tv, c.heads, tb, c.causal, tdo, &dq.tensor(), &dk.tensor(),
                         &dv.tensor(), c.bias ? &db.tensor() : nullptr);
      auto& dst = be ? got : want;
      dst[0] = dq.read();
      dst[1] = dk.read();
      dst[2] = dv.read();
      dst[3] = db.read();
    }
    const std::string what = "attention backward B" + std::to_string(c.B) + " Tq" +
                             std::to_string(c.Tq) + " Tk" + std::to_string(c.Tk);
    for (int i = 0; i < 4; ++i)
      test::expect_close(got[i], want[i], 1e-4, what + " out " + std::to_string(i));
  }
}

TEST(AttentionBackward, BlockVulkanMatchesCpu) {
  const int64_t B = 2, T = 50, E = 64, heads = 4;
  auto wi = test::random_vector(3 * E * E, 1, -0.2f, 0.2f), bi = test::random_vector(3 * E, 2);
  auto wo = test::random_vector(E * E, 3, -0.2f, 0.2f), bo = test::random_vector(E, 4);
  auto x = test::random_vector(B * T * E, 5), R = test::random_vector(B * T * E, 6);
  auto bias = test::random_vector(heads * T * T, 7);
  std::vector<std::vector<float>> res[2];
  for (int be = 0; be < 2; ++be) {
    Context ctx = be ? Context::vulkan() : Context::cpu();
    AttentionWeights w = pack_attention(ctx, wi.data(), bi.data(), wo.data(), bo.data(), E);
    Tensor tx = ctx.from({B, T, E}, x), tdo = ctx.from({B, T, E}, R),
           tb = ctx.from({heads, T, T}, bias);
    Guarded dx(ctx, {B, T, E});
    Tensor db = ctx.zeros({heads, T, T});
    AttentionGrads g = attention_grads(ctx, w);
    attention_block_backward(ctx, tx, w, heads, tb, false, tdo, &dx.tensor(), g, &db);
    res[be] = {dx.read(),           ctx.read(g.in_w_t), ctx.read(g.in_b),
               ctx.read(g.out_w_t), ctx.read(g.out_b),  ctx.read(db)};
  }
  for (size_t i = 0; i < res[0].size(); ++i)
    test::expect_close(res[1][i], res[0][i], 1e-4, "attention block backward " + std::to_string(i));
}

TEST(AttentionBackward, RejectsBadShapes) {
  Context gpu = Context::vulkan();
  Tensor q = gpu.zeros({1, 4, 8}), k = gpu.zeros({1, 5, 8}), bad = gpu.zeros({1, 4, 8});
  EXPECT_THROW(attention_backward(gpu, q, k, bad, 2, Tensor(), false, q, nullptr, nullptr, nullptr),
               Error);
  Tensor db = gpu.zeros({2, 4, 5});
  EXPECT_THROW(
      attention_backward(gpu, q, k, k, 2, Tensor(), false, q, nullptr, nullptr, nullptr, &db),
      Error);
}

}  // namespace
}  // namespace casg
