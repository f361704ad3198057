#include "kernels/gru_backward.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>

#include "tests/kernels/gru_reference.hpp"
#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

using test::Guarded;

using Case = test::GruCase;
// Double for the finite-difference reference.
using Params = test::GruParams<double>;

std::vector<double> rnd(size_t n, uint32_t seed, double s = 1.0) {
  auto v = test::random_vector(n, seed, -float(s), float(s));
  return {v.begin(), v.end()};
}
std::vector<float> to_f(const std::vector<double>& v) { return {v.begin(), v.end()}; }

Params make_params(const Case& c, uint32_t seed) {
  Params p;
  const double s = 1.0 / std::sqrt(double(c.H)) + 0.3;
  for (int64_t l = 0; l < c.L; ++l) {
    const int64_t in = l == 0 ? c.In : c.H;
    p.w_ih.push_back(rnd(3 * c.H * in, seed + 10 * l, s));
    p.w_hh.push_back(rnd(3 * c.H * c.H, seed + 10 * l + 1, s));
    p.b_ih.push_back(rnd(3 * c.H, seed + 10 * l + 2, s));
    p.b_hh.push_back(rnd(3 * c.H, seed + 10 * l + 3, s));
  }
  return p;
}

// Σ out·R + Σ h_n·Rn of the PyTorch GRU equations in double.
double gru_loss(const Case& c, const Params& p, const std::vector<double>& x,
                const std::vector<double>& h0, const std::vector<double>& R,
                const std::vector<double>& Rn) {
  std::vector<double> h_n;
  const std::vector<double> out = test::naive_gru(c, p, x, h0, &h_n, nullptr);
  double loss = 0;
  for (size_t i = 0; i < h_n.size(); ++i) loss += h_n[i] * Rn[i];
  for (size_t i = 0; i < out.size(); ++i) loss += out[i] * R[i];
  return loss;
}

std::vector<GruLayerParams> views(const std::vector<std::vector<float>>& f) {
  std::vector<GruLayerParams> v;
  for (size_t l = 0; l < f.size() / 4; ++l)
    v.push_back({f[4 * l].data(), f[4 * l + 1].data(), f[4 * l + 2].data(), f[4 * l + 3].data()});
  return v;
}
std::vector<std::vector<float>> floats(const Params& p) {
  std::vector<std::vector<float>> f;
  for (size_t l = 0; l < p.w_ih.size(); ++l)
    for (auto* v : {&p.w_ih[l], &p.w_hh[l], &p.b_ih[l], &p.b_hh[l]}) f.push_back(to_f(*v));
  return f;
}

struct Result {
  std::vector<float> dx, dh0;
  std::vector<std::vector<float>> g;  // per layer w_ih, w_hh, b_ih, b_hh
};

// Forward (saving activations) and backward on one backend. grad0 seeds the accumulators.
Result run(Context& ctx, const Case& c, const Params& p, const std::vector<float>& x,
           const std::vector<float>& h0, const std::vector<float>& dout,
           const std::vector<float>& dhn, float grad0, bool guarded) {
  auto f = floats(p);
  GruWeights w = pack_gru(ctx, c.In, c.H, views(f));
  Tensor tx = ctx.from({c.T, c.B, c.In}, x);
  Tensor th0 = h0.empty() ? Tensor() : ctx.from({c.L, c.B, c.H}, h0);
  Tensor out = ctx.zeros({c.T, c.B, c.H});
  GruActivations acts = gru_activations(ctx, w, c.T, c.B);
  gru_forward(ctx, w, tx, th0, out, nullptr, &acts);
  Tensor tdo = ctx.from({c.T, c.B, c.H}, dout);
  Tensor tdhn = dhn.empty() ? Tensor() : ctx.from({c.L, c.B, c.H}, dhn);
  GruGrads grads;
  for (const GruLayer& L : w.layers) {
    auto fill = [&](Shape s) {
      return ctx.from(s, std::vector<float>(size_t(shape_numel(s)), grad0));
    };
    grads.layers.push_back(
        {fill({3 * c.H, L.in}), fill({3 * c.H, c.H}), fill({3 * c.H}), fill({3 * c.H})});
  }
  Guarded gdx(ctx, {c.T, c.B, c.In}), gdh0(ctx, {c.L, c.B, c.H});
  Tensor dx = guarded ? gdx.tensor() : ctx.zeros({c.T, c.B, c.In});
  Tensor dh0 = guarded ? gdh0.tensor() : ctx.zeros({c.L, c.B, c.H});
  gru_backward(ctx, w, tx, th0, acts, out, tdo, dhn.empty() ? nullptr : &tdhn, &dx, &dh0, grads);
  Result r;
  r.dx = guarded ? gdx.read() : ctx.read(dx);
  r.dh0 = guarded ? gdh0.read() : ctx.read(dh0);
  for (auto& L : grads.layers)
    for (Tensor* t : {&L.w_ih, &L.w_hh, &L.b_ih, &L.b_hh}) r.g.push_back(ctx.read(*t));
  return r;
}

TEST(GruBackward, CpuMatchesFiniteDifferences) {
  for (bool with_h0 : {true, false}) {
    const Case c{3, 2, 3, 4, 2};
    Params p = make_params(c, 11);
    auto x = rnd(c.T * c.B * c.In, 1),
         h0 = with_h0 ? rnd(c.L * c.B * c.H, 2) : std::vector<double>();
    auto R = rnd(c.T * c.B * c.H, 3), Rn = rnd(c.L * c.B * c.H, 4);
    Context cpu = Context::cpu();
    Result got = run(cpu, c, p, to_f(x), to_f(h0), to_f(R), to_f(Rn), 0.0f, false);
    auto loss = [&] { return gru_loss(c, p, x, h0, R, Rn); };
    auto fd = [&](std::vector<double>& v) { return test::central_differences(v, loss, 1e-6); };
    const std::string what = with_h0 ? "gru fd (h0)" : "gru fd (no h0)";
    test::expect_close(got.dx, fd(x), 1e-4, what + " dx");
    if (with_h0) test::expect_close(got.dh0, fd(h0), 1e-4, what + " dh0");
    for (int64_t l = 0; l < c.L; ++l) {
      test::expect_close(got.g[4 * l + 0], fd(p.w_ih[l]), 1e-4,
                         what + " dW_ih l" + std::to_string(l));
      test::expect_close(got.g[4 * l + 1], fd(p.w_hh[l]), 1e-4,
                         what + " dW_hh l" + std::to_string(l));
      test::expect_close(got.g[4 * l + 2], fd(p.b_ih[l]), 1e-4,
                         what + " db_ih l" + std::to_string(l));
      test::expect_close(got.g[4 * l + 3], fd(p.b_hh[l]), 1e-4,
                         what + " db_hh l" + std::to_string(l));
    }
  }
}

TEST(GruBackward, VulkanMatchesCpu) {
  Context cpu = Context::cpu(), gpu = Context::vulkan();
  uint32_t seed = 100;
  for (Case c : {Case{1, 3, 5, 8, 1}, Case{17, 5, 12, 32, 2}, Case{9, 12, 20, 48, 3}}) {
    for (bool extras : {true, false}) {
      Params p = make_params(c, seed++);
      auto x = to_f(rnd(c.T * c.B * c.In, seed++));
      auto h0 = extras ? to_f(rnd(c.L * c.B * c.H, seed++)) : std::vector<float>();
      auto dout = to_f(rnd(c.T * c.B * c.H, seed++));
      auto dhn = extras ? to_f(rnd(c.L * c.B * c.H, seed++)) : std::vector<float>();
      Result want = run(cpu, c, p, x, h0, dout, dhn, 0.5f, false);
      Result got = run(gpu, c, p, x, h0, dout, dhn, 0.5f, true);
      const std::string what = "gru backward T" + std::to_string(c.T) + " B" + std::to_string(c.B) +
                               " H" + std::to_string(c.H) + " L" + std::to_string(c.L);
      test::expect_close(got.dx, want.dx, 1e-4, what + " dx");
      test::expect_close(got.dh0, want.dh0, 1e-4, what + " dh0");
      for (size_t i = 0; i < want.g.size(); ++i)
        test::expect_close(got.g[i], want.g[i], 1e-4, what + " grad " + std::to_string(i));
    }
  }
}

}  // namespace
}  // namespace casg
