#include "train/forward_kinematics.hpp"

#include <filesystem>

#include "model/hf_config.hpp"
#include "motion/rotations.hpp"
#include "tests/kernels/harness.hpp"

namespace casg::train {
namespace {

using test::Guarded;

// Random prediction rows whose 2-axis parts are well away from degenerate.
std::vector<float> random_rows(const motion::FeatureLayout& l, int64_t N, uint32_t seed) {
  auto v = test::random_vector(size_t(N * l.dims), seed, -2.0f, 2.0f);
  for (int64_t n = 0; n < N; ++n)
    for (int j = 0; j < l.joints; ++j) {
      float* r = v.data() + n * l.dims + l.rotation(j);
      r[0] += 0.5f, r[4] += 0.5f;  // away from a and b on one line
    }
  return v;
}

std::vector<int> random_parents(int J, uint32_t seed) {
  std::mt19937 rng(seed);
  std::vector<int> p(size_t(J), -1);
  for (int i = 1; i < J; ++i) p[size_t(i)] = int(rng() % uint32_t(i));
  return p;
}

// The forward in double, written independently from the op: matrices from motion/rotations'
// two_axis_to_matrix (the decoder's own), glm products.
std::vector<double> naive_fk(const motion::FeatureLayout& l, const std::vector<int>& parents,
                             const std::vector<double>& x, int64_t N) {
  const int J = l.joints;
  std::vector<double> out(size_t(N * J * kFkWidth));
  for (int64_t n = 0; n < N; ++n) {
    const double* r = x.data() + n * l.dims;
    const size_t joints = size_t(J);
    std::vector<glm::dmat3> R(joints);
    std::vector<glm::dvec3> X(joints), Wv(joints), V(joints);
    for (int i = 0; i < J; ++i) {
      const glm::dmat3 L = motion::two_axis_to_matrix(r + l.rotation(i));
      const glm::dvec3 lp(r[l.position(i)], r[l.position(i) + 1], r[l.position(i) + 2]);
      const glm::dvec3 lw(r[l.angular_velocity(i)], r[l.angular_velocity(i) + 1],
                          r[l.angular_velocity(i) + 2]);
      const glm::dvec3 lv(r[l.velocity(i)], r[l.velocity(i) + 1], r[l.velocity(i) + 2]);
      const int p = parents[size_t(i)];
      if (p < 0) {
        R[i] = L, X[i] = lp, Wv[i] = lw, V[i] = lv;
      } else {
        R[i] = R[p] * L;
        X[i] = X[p] + R[p] * lp;
        Wv[i] = Wv[p] + R[p] * lw;
        V[i] = V[p] + R[p] * lv + glm::cross(Wv[p], R[p] * lp);
      }
      double* o = out.data() + (n * J + i) * kFkWidth;
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) o[kFkRotation + 3 * a + b] = R[i][b][a];  // glm: [column][row]
      for (int a = 0; a < 3; ++a)
        o[kFkPosition + a] = X[i][a], o[kFkAngularVelocity + a] = Wv[i][a],
                        o[kFkVelocity + a] = V[i][a];
    }
  }
  return out;
}

TEST(ForwardKinematics, MatchesZeroEggsAndItsAutogradGradients) {
  const auto j =
      model::read_json_file(std::filesystem::path(CASG_TEST_DATA) / "train/fk_zeggs.json");
  const std::vector<int> parents = j.at("parents").get<std::vector<int>>();
  const int64_t N = j.at("rows").get<int64_t>(), J = int64_t(parents.size());
  const motion::FeatureLayout l = motion::FeatureLayout::prediction(int(J));
  const auto col = [&](const char* key, int width, int (motion::FeatureLayout::*at)(int) const,
                       std::vector<float>& rows) {
    const auto v = j.at(key).get<std::vector<double>>();
    ASSERT_EQ(int64_t(v.size()), N * J * width) << key;
    for (int64_t n = 0; n < N; ++n)
      for (int64_t i = 0; i < J; ++i)
        for (int e = 0; e < width; ++e)
          rows[size_t(n * l.dims + (l.*at)(int(i)) + e)] =
              float(v[size_t((n * J + i) * width + e)]);
  };
  std::vector<float> x(size_t(N * l.dims), 0.5f), want_grad(x.size(), 0.0f);
  col("positions", 3, &motion::FeatureLayout::position, x);
  col("rotations", 6, &motion::FeatureLayout::rotation, x);
  col("velocities", 3, &motion::FeatureLayout::velocity, x);
  col("angular_velocities", 3, &motion::FeatureLayout::angular_velocity, x);
  col("d_positions", 3, &motion::FeatureLayout::position, want_grad);
  col("d_rotations", 6, &motion::FeatureLayout::rotation, want_grad);
  col("d_velocities", 3, &motion::FeatureLayout::velocity, want_grad);
  col("d_angular_velocities", 3, &motion::FeatureLayout::angular_velocity, want_grad);
  const auto want_fk = j.at("fk").get<std::vector<float>>(),
             dfk_v = j.at("dfk").get<std::vector<float>>();
  for (bool gpu : {false, true}) {
    Context ctx = gpu ? Context::vulkan() : Context::cpu();
    const ForwardKinematics k = make_forward_kinematics(ctx, l, parents);
    Tensor pred = ctx.from({N, l.dims}, x), fk = ctx.zeros({N, J, kFkWidth});
    Tensor dfk = ctx.from({N, J, kFkWidth}, dfk_v), dpred = ctx.zeros({N, l.dims});
    forward_kinematics(ctx, k, pred, fk);
    forward_kinematics_backward(ctx, k, pred, fk, dfk, dpred);
    test::expect_close(ctx.read(fk), want_fk, 1e-5, gpu ? "vulkan fk" : "cpu fk");
    test::expect_close(ctx.read(dpred), want_grad, 1e-4, gpu ? "vulkan grad" : "cpu grad");
  }
}

TEST(ForwardKinematics, CpuMatchesDefinitionAndFiniteDifferences) {
  Context cpu = Context::cpu();
  for (int J : {1, 2, 5}) {
    const motion::FeatureLayout l = motion::FeatureLayout::prediction(J);
    const std::vector<int> parents = random_parents(J, uint32_t(J));
    const int64_t N = 2;
    const auto xf = random_rows(l, N, uint32_t(10 + J));
    std::vector<double> x(xf.begin(), xf.end());
    const ForwardKinematics k = make_forward_kinematics(cpu, l, parents);
    Tensor pred = cpu.from({N, l.dims}, xf), fk = cpu.zeros({N, J, kFkWidth});
    forward_kinematics(cpu, k, pred, fk);
    const auto want = naive_fk(l, parents, x, N);
    test::expect_close(cpu.read(fk), std::vector<float>(want.begin(), want.end()), 1e-5,
                       "fk J=" + std::to_string(J));
    const auto df = test::random_vector(size_t(N * J * kFkWidth), uint32_t(20 + J));
    const auto g0 = test::random_vector(xf.size(), uint32_t(30 + J));
    Tensor dfk = cpu.from({N, J, kFkWidth}, df), dpred = cpu.from({N, l.dims}, g0);
    forward_kinematics_backward(cpu, k, pred, fk, dfk, dpred);
    auto got = cpu.read(dpred);
    for (size_t i = 0; i < got.size(); ++i) got[i] -= g0[i];  // it accumulates
    const auto fd = test::central_differences(x, [&] {
      const auto o = naive_fk(l, parents, x, N);
      double s = 0;
      for (size_t i = 0; i < o.size(); ++i) s += o[i] * df[i];
      return s;
    });
    test::expect_close(got, fd, 1e-4, "grad J=" + std::to_string(J));
  }
}

TEST(ForwardKinematics, VulkanMatchesCpu) {
  Context cpu = Context::cpu(), gpu = Context::vulkan();
  struct Case {
    int J;
    Shape rows;
  };
  // One row; a prime count; the main job's 75 joints over a [T, B] block not a multiple of 64.
  for (const Case& c : {Case{1, {1}}, Case{7, {13}}, Case{75, {9, 17}}}) {
    const motion::FeatureLayout l = motion::FeatureLayout::prediction(c.J);
    const std::vector<int> parents = random_parents(c.J, uint32_t(c.J) + 3);
    const int64_t N = shape_numel(c.rows);
    Shape ps = c.rows, fs = c.rows;
    ps.push_back(l.dims);
    const auto x = random_rows(l, N, uint32_t(c.J) + 40);
    const auto df = test::random_vector(size_t(N * c.J * kFkWidth), uint32_t(c.J) + 50);
    const auto g0 = test::random_vector(x.size(), uint32_t(c.J) + 60);
    std::vector<float> fks[2], grads[2];
    for (int b = 0; b < 2; ++b) {
      Context& ctx = b ? gpu : cpu;
      const ForwardKinematics k = make_forward_kinematics(ctx, l, parents);
      Tensor pred = ctx.from(ps, x), dfk = ctx.from({N, c.J, kFkWidth}, df);
      Guarded fk(ctx, {N, c.J, kFkWidth}), dpred(ctx, ps, g0);
      forward_kinematics(ctx, k, pred, fk.tensor());
      forward_kinematics_backward(ctx, k, pred, fk.tensor(), dfk, dpred.tensor());
      fks[b] = fk.read();
      grads[b] = dpred.read();
    }
    const std::string what = "J=" + std::to_string(c.J) + " N=" + std::to_string(N);
    EXPECT_FALSE(test::has_nan(fks[1]) || test::has_nan(grads[1])) << what;
    test::expect_close(fks[1], fks[0], 1e-5, what + " fk");
    test::expect_close(grads[1], grads[0], 1e-5, what + " grad");
  }
}

TEST(ForwardKinematics, RefusesBadSkeletonsAndShapes) {
  Context cpu = Context::cpu();
  const motion::FeatureLayout l = motion::FeatureLayout::prediction(3);
  EXPECT_THROW(make_forward_kinematics(cpu, l, {-1, 0}), Error);
  EXPECT_THROW(make_forward_kinematics(cpu, l, {-1, 2, 0}), Error);
  EXPECT_THROW(make_forward_kinematics(cpu, l, {0, 0, 1}), Error);
  const ForwardKinematics k = make_forward_kinematics(cpu, l, {-1, 0, 1});
  Tensor pred = cpu.zeros({2, l.dims}), fk = cpu.zeros({2, 3, kFkWidth}),
         bad = cpu.zeros({2, 2, kFkWidth});
  EXPECT_THROW(forward_kinematics(cpu, k, cpu.zeros({2, l.dims + 1}), fk), Error);
  EXPECT_THROW(forward_kinematics(cpu, k, pred, bad), Error);
}

}  // namespace
}  // namespace casg::train
