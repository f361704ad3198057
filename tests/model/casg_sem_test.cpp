// The SEM: Vulkan against the CPU backend, a constructed round trip, its upsampling matrices.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "model/sem.hpp"
#include "tests/model/casg_helpers.hpp"

using namespace casg;
using namespace casg::model;
using casg::test::randn;

// The temporal SEM (two codes per window, two layers: h0 through the [B, L, H] transpose) and
// a version-1 single-code one.
TEST(CasgSem, VulkanMatchesCpu) {
  for (bool single_code : {false, true}) {
    ModelConfig cfg = test::tiny_config();
    cfg.sem_layers = 2;
    cfg.sem_single_code = single_code;
    if (single_code) cfg.sem_stride = cfg.sem_window;
    const CasgModel m = init_model(cfg, test::tiny_skeleton(4, 40, 5, 5), 5);
    const ModelConfig& c = m.config;
    const int64_t W = c.sem_window, B = 3, Dp = c.pose_dims();
    const auto x = randn(W * B * Dp, 9);
    std::vector<std::vector<float>> outs, idx;
    for (Context ctx : {Context::cpu(), Context::vulkan()}) {
      const SemWeights w = pack_sem(ctx, m.params, c);
      SemScratch s = sem_scratch(ctx, w, B);
      Tensor xt = ctx.from({W, B, Dp}, x), dec = ctx.zeros({W, B, Dp});
      sem_forward(ctx, w, xt, s, dec);
      outs.push_back(ctx.read(dec));
      idx.push_back(ctx.read(s.indices));
    }
    EXPECT_EQ(idx[0].size(), size_t(B * c.sem_codes_per_window()));
    EXPECT_EQ(idx[0], idx[1]) << single_code;
    EXPECT_LT(test::relative_error(outs[1], outs[0]), 1e-4) << single_code;
  }
}

// A window that is itself the decode of a code sequence comes back as that sequence and that
// window. The SEM is built so its decode is known: GRUs whose update gates are shut (z ≈ 0,
// recurrent weights 0) give h_t = tanh(W_in x_t), the codebook is 0.5 · one-hot, the encoder
// and decoder pass dimensions straight through. So frame t of a code sequence's decode is
// tanh(0.5 · Σ_s U[t, s] one-hot(code s)) (U the upsampling), and the encoder maps each r-frame
// segment of it back nearest to its own code (U weighs it most there): any slip in the pooling,
// the code layout [S·B] or the upsampling breaks it.
TEST(CasgSem, RoundTripsADecodedCodeSequence) {
  for (const std::string upsample : {"hold", "linear"}) {
    ModelConfig c = test::tiny_config();
    c.sem_upsample = upsample;
    c.sem_hidden = c.sem_latent = c.sem_codes = 4;
    c.sem_layers = 1;
    c.sem_window = 8;
    c.sem_stride = 2;
    CasgModel m = init_model(c, test::tiny_skeleton(4, 40, 5, 5), 5);
    c = m.config;  // the skeleton's joints
    const int64_t H = 4, Dp = c.pose_dims(), W = c.sem_window, r = c.sem_stride, S = W / r, B = 3;
    const auto set = [&](const std::string& name,
                         const std::function<float(int64_t, int64_t)>& value) {
      HostParam& p = m.params.at(name);
      const int64_t cols = p.shape.size() > 1 ? p.shape[1] : 1;
      for (int64_t i = 0; i < int64_t(p.data.size()); ++i)
        p.data[size_t(i)] = value(i / cols, i % cols);
    };
    const auto zero = [](int64_t, int64_t) { return 0.0f; };
    for (const std::string gru : {"sem.encoder.gru", "sem.decoder.gru"}) {
      set(gru + ".weight_ih_l0", [&](int64_t row, int64_t col) {
        return row >= 2 * H && row - 2 * H == col ? 1.0f : 0.0f;
      });
      set(gru + ".weight_hh_l0", zero);
      set(gru + ".bias_ih_l0",
          [&](int64_t row, int64_t) { return row >= H && row < 2 * H ? -30.0f : 0.0f; });
      set(gru + ".bias_hh_l0", zero);
    }
    for (const std::string lin : {"sem.encoder.latent", "sem.decoder.output"}) {
      set(lin + ".weight", [](int64_t row, int64_t col) { return row == col ? 1.0f : 0.0f; });
      set(lin + ".bias", zero);
    }
    set("sem.codebook", [](int64_t row, int64_t col) { return row == col ? 0.5f : 0.0f; });
    const std::vector<std::vector<int>> codes = {{0, 1, 2, 3}, {3, 3, 0, 1}, {2, 0, 0, 2}};
    const std::vector<float> U = sem_upsample_matrix(W, r, upsample == "linear");
    std::vector<float> window(size_t(W * B * Dp), 0.0f);
    for (int64_t b = 0; b < B; ++b)
      for (int64_t t = 0; t < W; ++t) {
        float* x = window.data() + (t * B + b) * Dp;
        for (int64_t k = 0; k < S; ++k)
          x[codes[size_t(b)][size_t(k)]] += 0.5f * U[size_t(t * S + k)];
        for (int64_t i = 0; i < H; ++i) x[i] = std::tanh(x[i]);
      }
    for (Context ctx : {Context::cpu(), Context::vulkan()}) {
      const SemWeights w = pack_sem(ctx, m.params, c);
      SemScratch s = sem_scratch(ctx, w, B);
      Tensor x = ctx.from({W, B, Dp}, window), dec = ctx.zeros({W, B, Dp});
      sem_forward(ctx, w, x, s, dec);
      const std::vector<float> idx = ctx.read(s.indices), y = ctx.read(dec);
      for (int64_t b = 0; b < B; ++b)
        for (int64_t k = 0; k < S; ++k)
          EXPECT_EQ(idx[size_t(k * B + b)], float(codes[size_t(b)][size_t(k)]))
              << upsample << " " << b << " " << k;
      EXPECT_LT(test::relative_error(y, window), 1e-5) << upsample;
    }
  }
}

// Rows sum to 1; hold is one-hot per segment; linear is 1 at each code's segment centre (r odd)
// and moves by 1 / r a frame between centres.
TEST(CasgSem, UpsampleMatrices) {
  for (int64_t r : {1, 2, 3, 4, 8}) {
    const int64_t W = 4 * r, S = 4;
    for (bool linear : {false, true}) {
      const std::vector<float> U = sem_upsample_matrix(W, r, linear);
      for (int64_t t = 0; t < W; ++t) {
        double sum = 0;
        for (int64_t s = 0; s < S; ++s) sum += U[size_t(t * S + s)];
        EXPECT_NEAR(sum, 1.0, 1e-6) << r << " " << t;
        if (!linear) EXPECT_EQ(U[size_t(t * S + t / r)], 1.0f);
      }
    }
    const std::vector<float> U = sem_upsample_matrix(W, r, true);
    if (r % 2 == 1)
      for (int64_t s = 0; s < S; ++s) EXPECT_NEAR(U[size_t((s * r + r / 2) * S + s)], 1.0f, 1e-6);
    for (int64_t t = r; t + 1 < W - r; ++t)  // between the first and last centres
      for (int64_t s = 0; s < S; ++s)
        EXPECT_LE(std::abs(U[size_t((t + 1) * S + s)] - U[size_t(t * S + s)]),
                  1.0f / float(r) + 1e-6);
  }
}
