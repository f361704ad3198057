#include "train/root_integration_backward.hpp"

#include <cmath>

#include "motion/features.hpp"
#include "tests/kernels/harness.hpp"

namespace casg::train {
namespace {

using test::Guarded;

// The yaw-only integrator in double; returns pos [T,B,3] | rot6 [T,B,6] concatenated.
std::vector<double> naive(const std::vector<double>& pred, int64_t T, int64_t B, int64_t C,
                          int64_t vc, int64_t wc, double dt) {
  std::vector<double> out(T * B * 9);
  for (int64_t b = 0; b < B; ++b) {
    double x[3] = {0, 0, 0}, th = 0;
    for (int64_t t = 0; t < T; ++t) {
      const double* r = pred.data() + (t * B + b) * C;
      if (t > 0) {
        const double c = std::cos(th), s = std::sin(th);
        x[0] += (c * r[vc] + s * r[vc + 2]) * dt;
        x[1] += r[vc + 1] * dt;
        x[2] += (-s * r[vc] + c * r[vc + 2]) * dt;
        th += r[wc + 1] * dt;
      }
      const int64_t o = t * B + b;
      for (int k = 0; k < 3; ++k) out[3 * o + k] = x[k];
      const double six[6] = {std::cos(th), 0, -std::sin(th), 0, 1, 0};
      for (int k = 0; k < 6; ++k) out[3 * T * B + 6 * o + k] = six[k];
    }
  }
  return out;
}

TEST(RootIntegration, ForwardMatchesIntegrateRoot) {
  const int64_t T = 20, B = 2, C = 15;
  auto p = test::random_vector(T * B * C, 1, -3, 3);
  for (int64_t i = 0; i < T * B; ++i) p[i * C + 12] = p[i * C + 14] = 0.0f;  // a ground root
  Context cpu = Context::cpu();
  Tensor pred = cpu.from({T, B, C}, p), pos = cpu.zeros({T, B, 3}), rot = cpu.zeros({T, B, 6});
  root_integrate(cpu, pred, 9, 12, 1.0f / 30, pos, rot);
  const auto P = cpu.read(pos), R = cpu.read(rot);
  for (int64_t b = 0; b < B; ++b) {
    motion::RootState s;
    for (int64_t t = 0; t < T; ++t) {
      const float* r = p.data() + (t * B + b) * C;
      if (t > 0)
        s = motion::integrate_root(s, {r[9], r[10], r[11]}, {r[12], r[13], r[14]}, 1.0 / 30);
      const glm::dvec3 fwd =
          s.rotation * glm::dvec3(1, 0, 0);  // R·x = the 2-axis form's first half
      for (int k = 0; k < 3; ++k) {
        EXPECT_NEAR(P[(t * B + b) * 3 + k], s.position[k], 1e-4) << t;
        EXPECT_NEAR(R[(t * B + b) * 6 + k], fwd[k], 1e-5) << t;
      }
    }
  }
}

TEST(RootIntegration, BackwardCpuMatchesFiniteDifferences) {
  const int64_t T = 5, B = 2, C = 16, vc = 9, wc = 12;
  const double dt = 0.1;
  auto pf = test::random_vector(T * B * C, 1, -3, 3), rf = test::random_vector(T * B * 9, 2);
  std::vector<double> p(pf.begin(), pf.end());
  Context cpu = Context::cpu();
  Tensor pred = cpu.from({T, B, C}, pf), pos = cpu.zeros({T, B, 3}), rot = cpu.zeros({T, B, 6});
  root_integrate(cpu, pred, vc, wc, float(dt), pos, rot);
  std::vector<float> dp(rf.begin(), rf.begin() + T * B * 3), dr(rf.begin() + T * B * 3, rf.end());
  Tensor tdp = cpu.from({T, B, 3}, dp), tdr = cpu.from({T, B, 6}, dr);
  auto g0 = test::random_vector(T * B * C, 3);
  Tensor dpred = cpu.from({T, B, C}, g0);
  root_integrate_backward(cpu, pred, vc, wc, float(dt), rot, &tdp, &tdr, dpred);
  auto got = cpu.read(dpred);
  for (size_t i = 0; i < got.size(); ++i) got[i] -= g0[i];
  auto loss = [&] {
    auto o = naive(p, T, B, C, vc, wc, dt);
    double s = 0;
    for (size_t j = 0; j < o.size(); ++j) s += o[j] * rf[j];
    return s;
  };
  test::expect_close(got, test::central_differences(p, loss), 1e-4,
                     "root integration backward vs fd");
}

TEST(RootIntegration, VulkanMatchesCpu) {
  const int64_t T = 128, B = 70, C = 20, vc = 3, wc = 7;
  auto p = test::random_vector(T * B * C, 1, -2, 2), dp = test::random_vector(T * B * 3, 2);
  auto dr = test::random_vector(T * B * 6, 3), g0 = test::random_vector(T * B * C, 4);
  std::vector<float> res[2][3];
  for (int be = 0; be < 2; ++be) {
    Context ctx = be ? Context::vulkan() : Context::cpu();
    Tensor pred = ctx.from({T, B, C}, p);
    Guarded pos(ctx, {T, B, 3}), rot(ctx, {T, B, 6}), dpred(ctx, {T, B, C}, g0);
    root_integrate(ctx, pred, vc, wc, 1.0f / 30, pos.tensor(), rot.tensor());
    Tensor tdp = ctx.from({T, B, 3}, dp), tdr = ctx.from({T, B, 6}, dr);
    root_integrate_backward(ctx, pred, vc, wc, 1.0f / 30, rot.tensor(), &tdp, &tdr, dpred.tensor());
    res[be][0] = pos.read();
    res[be][1] = rot.read();
    res[be][2] = dpred.read();
  }
  for (int i = 0; i < 3; ++i)
    test::expect_close(res[1][i], res[0][i], 1e-4, "root integration " + std::to_string(i));
}

}  // namespace
}  // namespace casg::train
