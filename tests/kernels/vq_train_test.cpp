#include "kernels/vq_train.hpp"

#include <cmath>

#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

using test::Guarded;

std::vector<float> search_cpu(const std::vector<float>& z, const std::vector<float>& codes,
                              int64_t N, int64_t K, int64_t D) {
  Context cpu = Context::cpu();
  VqCodebook cb = pack_codebook(cpu, codes.data(), K, D);
  Tensor idx = cpu.zeros({N});
  vq_search(cpu, cpu.from({N, D}, z), cb, idx);
  return cpu.read(idx);
}

TEST(VqTrain, CpuMatchesFiniteDifferences) {
  const int64_t N = 7, K = 3, D = 4;
  auto zf = test::random_vector(N * D, 1), cf = test::random_vector(K * D, 2),
       Rf = test::random_vector(N * D, 3);
  const auto idx = search_cpu(zf, cf, N, K, D);
  VqTrainConfig cfg;
  cfg.beta = 0.3f;
  cfg.codebook_weight = 0.8f;
  Context cpu = Context::cpu();
  VqCodebook cb = pack_codebook(cpu, cf.data(), K, D);
  VqTrainState st = vq_train_state(cpu, cb, cfg);
  Tensor z = cpu.from({N, D}, zf), ti = cpu.from({N}, idx), dzq = cpu.from({N, D}, Rf);
  Tensor dz = cpu.zeros({N, D}), dc = cpu.zeros({K, D}), losses = cpu.zeros({2});
  vq_backward(cpu, cfg, z, cb, ti, dzq, dz, &dc, &losses, st);
  std::vector<double> zd(zf.begin(), zf.end()), cd(cf.begin(), cf.end());
  // Indices held fixed; z_q's straight-through part contributes R·z_e.
  auto mse = [&] {
    double s = 0;
    for (int64_t i = 0; i < N; ++i)
      for (int64_t d = 0; d < D; ++d) {
        const double diff = zd[i * D + d] - cd[int64_t(idx[i]) * D + d];
        s += diff * diff;
      }
    return s / (N * D);
  };
  auto loss_z = [&] {
    double s = 0;
    for (int64_t i = 0; i < N * D; ++i) s += Rf[i] * zd[i];
    return s + cfg.beta * mse();
  };
  auto loss_c = [&] { return cfg.codebook_weight * mse(); };
  test::expect_close(cpu.read(dz), test::central_differences(zd, loss_z), 1e-4, "vq dz_e");
  test::expect_close(cpu.read(dc), test::central_differences(cd, loss_c), 1e-4, "vq dcodes");
  const auto l = cpu.read(losses);
  EXPECT_NEAR(l[0], cfg.codebook_weight * mse(), 1e-6);
  EXPECT_NEAR(l[1], cfg.beta * mse(), 1e-6);
  const auto counts = cpu.read(st.counts);
  double total = 0;
  for (float c : counts) total += c;
  EXPECT_EQ(total, double(N));
}

TEST(VqTrain, VulkanMatchesCpu) {
  struct C {
    int64_t N, K, D;
  };
  uint32_t seed = 10;
  for (C c : {C{3000, 64, 40}, C{20000, 16, 8}, C{5, 130, 70}}) {
    auto z = test::random_vector(c.N * c.D, seed++), codes = test::random_vector(c.K * c.D, seed++);
    auto dzq = test::random_vector(c.N * c.D, seed++), dc0 = test::random_vector(c.K * c.D, seed++);
    const auto idx = search_cpu(z, codes, c.N, c.K, c.D);
    std::vector<std::vector<float>> res[2];
    for (int be = 0; be < 2; ++be) {
      Context ctx = be ? Context::vulkan() : Context::cpu();
      VqTrainConfig cfg;
      VqCodebook cb = pack_codebook(ctx, codes.data(), c.K, c.D);
      VqTrainState st = vq_train_state(ctx, cb, cfg);
      Tensor tz = ctx.from({c.N, c.D}, z), ti = ctx.from({c.N}, idx),
             tdq = ctx.from({c.N, c.D}, dzq);
      Guarded dz(ctx, {c.N, c.D}), dc(ctx, {c.K, c.D}, dc0);
      Tensor losses = ctx.zeros({2});
      vq_backward(ctx, cfg, tz, cb, ti, tdq, dz.tensor(), &dc.tensor(), &losses, st);
      res[be] = {dz.read(), dc.read(), ctx.read(losses), ctx.read(st.counts), ctx.read(st.sums)};
    }
    for (size_t i = 0; i < res[0].size(); ++i)
      test::expect_close(res[1][i], res[0][i], 1e-5,
                         "vq backward N" + std::to_string(c.N) + " out " + std::to_string(i));
  }
}

TEST(VqTrain, EmaUpdateMatchesFormulaAndBackends) {
  const int64_t N = 500, K = 12, D = 6;
  auto codes = test::random_vector(K * D, 1);
  std::vector<std::vector<float>> zs, idxs;
  for (int s = 0; s < 3; ++s) {
    zs.push_back(test::random_vector(N * D, 20 + s));
    idxs.push_back(search_cpu(zs.back(), codes, N, K, D));
  }
  // The formula by hand, one step from cs = 1, ea = codes.
  VqTrainConfig cfg;
  cfg.ema = true;
  cfg.decay = 0.9f;
  std::vector<double> cs(K, 1.0), ea(codes.begin(), codes.end()), cnt(K, 0.0), sum(K * D, 0.0);
  for (int64_t i = 0; i < N; ++i) {
    const int64_t k = int64_t(idxs[0][i]);
    cnt[k] += 1;
    for (int64_t d = 0; d < D; ++d) sum[k * D + d] += zs[0][i * D + d];
  }
  double n = 0;
  for (int64_t k = 0; k < K; ++k) n += cs[k] = 0.9 * cs[k] + 0.1 * cnt[k];
  std::vector<float> want(K * D);
  for (int64_t e = 0; e < K * D; ++e) {
    ea[e] = 0.9 * ea[e] + 0.1 * sum[e];
    want[e] = float(ea[e] / ((cs[e / D] + cfg.eps) / (n + K * cfg.eps) * n));
  }
  std::vector<float> after1[2], final_codes[2], final_t[2], final_norms[2];
  for (int be = 0; be < 2; ++be) {
    Context ctx = be ? Context::vulkan() : Context::cpu();
    VqCodebook cb = pack_codebook(ctx, codes.data(), K, D);
    VqTrainState st = vq_train_state(ctx, cb, cfg);
    for (int s = 0; s < 3; ++s) {
      Tensor tz = ctx.from({N, D}, zs[s]), ti = ctx.from({N}, idxs[s]), dz = ctx.zeros({N, D});
      vq_backward(ctx, cfg, tz, cb, ti, ctx.zeros({N, D}), dz, nullptr, nullptr, st);
      if (s == 0) after1[be] = ctx.read(cb.codes);
      ctx.run();  // the step's inputs are freed at the end of the iteration
    }
    final_codes[be] = ctx.read(cb.codes);
    final_t[be] = ctx.read(cb.codes_t);
    final_norms[be] = ctx.read(cb.norms);
  }
  test::expect_close(after1[0], want, 1e-5, "ema one step cpu vs formula");
  test::expect_close(after1[1], want, 1e-5, "ema one step vulkan vs formula");
  test::expect_close(final_codes[1], final_codes[0], 1e-5, "ema codes");
  test::expect_close(final_t[1], final_t[0], 1e-5, "ema codes_t");
  test::expect_close(final_norms[1], final_norms[0], 1e-5, "ema norms");
  for (int64_t k = 0; k < K; ++k)
    for (int64_t d = 0; d < D; ++d) EXPECT_EQ(final_t[1][d * K + k], final_codes[1][k * D + d]);
}

TEST(VqTrain, DeadCodesAreReseededAndUsageReported) {
  const int64_t N = 64, K = 8, D = 3;
  // Codes 0..3 near the data, 4..7 far away: never chosen.
  std::vector<float> codes(K * D);
  for (int64_t k = 0; k < K; ++k)
    for (int64_t d = 0; d < D; ++d) codes[k * D + d] = k < 4 ? 0.1f * float(k + d) : 100.0f + k;
  auto z = test::random_vector(N * D, 3, 0.0f, 0.5f);
  const auto idx = search_cpu(z, codes, N, K, D);
  std::vector<float> reseeded[2];
  for (int be = 0; be < 2; ++be) {
    Context ctx = be ? Context::vulkan() : Context::cpu();
    VqTrainConfig cfg;
    cfg.dead_after = 2;
    cfg.seed = 7;
    VqCodebook cb = pack_codebook(ctx, codes.data(), K, D);
    VqTrainState st = vq_train_state(ctx, cb, cfg);
    Tensor tz = ctx.from({N, D}, z), ti = ctx.from({N}, idx), dz = ctx.zeros({N, D});
    vq_backward(ctx, cfg, tz, cb, ti, ctx.zeros({N, D}), dz, nullptr, nullptr, st);
    VqUsage u = vq_usage(ctx, st);
    EXPECT_LE(u.used, 4);
    EXPECT_EQ(u.dead, K - u.used);
    EXPECT_GE(u.perplexity, 1.0);
    EXPECT_LE(u.perplexity, double(u.used) + 1e-9);
    EXPECT_EQ(vq_reseed_dead(ctx, cfg, st, cb, tz), 0);  // unused for one step only
    const int64_t n = vq_reseed_dead(ctx, cfg, st, cb, tz);
    EXPECT_GE(n, 4);
    reseeded[be] = ctx.read(cb.codes);
    const auto ct = ctx.read(cb.codes_t), norms = ctx.read(cb.norms);
    for (int64_t k = 4; k < K; ++k) {  // each far code is now some row of z
      bool found = false;
      for (int64_t i = 0; i < N && !found; ++i) {
        found = true;
        for (int64_t d = 0; d < D; ++d) found = found && reseeded[be][k * D + d] == z[i * D + d];
      }
      EXPECT_TRUE(found) << "code " << k;
      float s = 0;
      for (int64_t d = 0; d < D; ++d) {
        EXPECT_EQ(ct[d * K + k], reseeded[be][k * D + d]);
        s += reseeded[be][k * D + d] * reseeded[be][k * D + d];
      }
      EXPECT_NEAR(norms[k], s, 1e-6);
    }
  }
  EXPECT_EQ(reseeded[0], reseeded[1]);  // same seed, same rows on both backends
}

}  // namespace
}  // namespace casg
