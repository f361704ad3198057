// Activations (kernels/activation.hpp): the forward on Vulkan against the CPU reference, the CPU
// reference against the textbook formula in double, and the backward on both backends against
// central differences of that formula, for every kind.
#include "kernels/activation.hpp"

#include <cmath>
#include <string>

#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

using test::Guarded;

const Activation kEvery[] = {Activation::none,    Activation::relu, Activation::leaky_relu,
                             Activation::elu,     Activation::gelu, Activation::quick_gelu,
                             Activation::sigmoid, Activation::tanh};
// Sizes around the elementwise kernel's 256-lane workgroups, primes among them.
const int64_t kSizes[] = {1, 2, 7, 97, 255, 256, 257, 1031, 10007};

std::string name(Activation act, int64_t n) {
  return "activation " + std::to_string(static_cast<uint32_t>(act)) + " n=" + std::to_string(n);
}

// Each activation written out in double, independently of kernels/activation.cpp.
double reference(double x, Activation act) {
  const auto sigmoid = [](double v) { return 1.0 / (1.0 + std::exp(-v)); };
  switch (act) {
    case Activation::none:
      return x;
    case Activation::relu:
      return std::max(x, 0.0);
    case Activation::leaky_relu:
      return x > 0 ? x : 0.01 * x;
    case Activation::elu:
      return x > 0 ? x : std::exp(x) - 1.0;
    case Activation::gelu:
      return 0.5 * x * (1.0 + std::erf(x / std::sqrt(2.0)));
    case Activation::quick_gelu:
      return x * sigmoid(1.702 * x);
    case Activation::sigmoid:
      return sigmoid(x);
    case Activation::tanh:
      return std::tanh(x);
  }
  return x;
}

// Random inputs in [-6, 6] kept 1e-3 away from 0, where ReLU, LeakyReLU and ELU have their kink
// and a central difference straddling it would be meaningless.
std::vector<float> inputs(int64_t n, uint32_t seed) {
  auto x = test::random_vector(size_t(n), seed, -6.0f, 6.0f);
  for (float& v : x)
    if (std::fabs(v) < 1e-3f) v = v < 0 ? -1e-3f : 1e-3f;
  return x;
}

TEST(Activation, CpuReferenceMatchesTheFormula) {
  const auto x = inputs(1001, 1);
  for (Activation act : kEvery) {
    std::vector<float> got(x.size()), want(x.size());
    for (size_t i = 0; i < x.size(); ++i) {
      got[i] = activate_cpu(x[i], act);
      want[i] = float(reference(x[i], act));
    }
    test::expect_close(got, want, 1e-6, name(act, 1001));
  }
}

TEST(Activation, ForwardMatchesReferenceOnBothBackends) {
  Context gpu = Context::vulkan(), cpu = Context::cpu();
  uint32_t seed = 10;
  for (Activation act : kEvery)
    for (int64_t n : kSizes) {
      const auto x = inputs(n, seed++);
      std::vector<float> want(x.size());
      for (size_t i = 0; i < x.size(); ++i) want[i] = activate_cpu(x[i], act);
      for (Context* ctx : {&gpu, &cpu}) {
        Guarded y(*ctx, {n});
        activation_forward(*ctx, ctx->from({n}, x), y.tensor(), act);
        test::expect_close(y.read(), want, 1e-6, name(act, n) + (ctx->is_cpu() ? " cpu" : ""));
      }
    }
}

// Inputs far into the tails: saturating kinds give their limits, none gives NaN or Inf.
TEST(Activation, TailsStayFinite) {
  const std::vector<float> x{-80.0f, -30.0f, -15.0f, 15.0f, 30.0f, 80.0f};
  const int64_t n = int64_t(x.size());
  Context gpu = Context::vulkan();
  for (Activation act : kEvery) {
    std::vector<float> want(x.size());
    for (size_t i = 0; i < x.size(); ++i) want[i] = float(reference(x[i], act));
    Guarded y(gpu, {n}), dx(gpu, {n});
    const Tensor tx = gpu.from({n}, x);
    activation_forward(gpu, tx, y.tensor(), act);
    activation_backward(gpu, tx, gpu.from({n}, std::vector<float>(x.size(), 1.0f)), dx.tensor(),
                        act);
    test::expect_close(y.read(), want, 1e-6, name(act, n) + " tails");
    EXPECT_FALSE(test::has_nan(dx.read())) << name(act, n) << " tails backward";
  }
}

TEST(Activation, InPlaceEqualsOutOfPlace) {
  const auto x = inputs(257, 3);
  for (Context ctx : {Context::cpu(), Context::vulkan()}) {
    Tensor t = ctx.from({257}, x), y = ctx.empty({257});
    activation_forward(ctx, t, y, Activation::gelu);
    activation_forward(ctx, t, t, Activation::gelu);
    EXPECT_EQ(ctx.read(t), ctx.read(y));
  }
}

// Each dx[i] within 1e-5 of the reference relative, plus 1e-6 of |dy[i]|: in the tails act' is
// a difference of nearly equal floats (1 - tanh², GELU's Φ(x) + x φ(x) for x < 0), whose error
// is a float epsilon of the terms, not of the result.
void expect_gradient(const std::vector<float>& got, const std::vector<float>& want,
                     const std::vector<float>& dy, const std::string& what) {
  ASSERT_EQ(got.size(), want.size()) << what;
  EXPECT_FALSE(test::has_nan(got)) << what;
  for (size_t i = 0; i < got.size(); ++i)
    ASSERT_NEAR(got[i], want[i], 1e-5 * std::fabs(want[i]) + 1e-6 * std::fabs(dy[i]))
        << what << " element " << i;
}

// activation_backward gives dx = dy * act'(x): the gradient of Σ dy · act(x), which central
// differences of the double formula give independently of activate_grad on either backend.
TEST(Activation, BackwardMatchesFiniteDifferencesForEveryKind) {
  Context gpu = Context::vulkan(), cpu = Context::cpu();
  uint32_t seed = 100;
  for (Activation act : kEvery)
    for (int64_t n : {int64_t(1), int64_t(31), int64_t(257)}) {
      const auto x = inputs(n, seed++), dy = test::random_vector(size_t(n), seed++);
      // Element by element: act is elementwise, and a difference of the whole sum would bury
      // small gradients under the sum's rounding (a double epsilon of Σ |dy act| / h).
      std::vector<float> want(x.size());
      for (size_t i = 0; i < x.size(); ++i) {
        std::vector<double> xi{double(x[i])};
        want[i] =
            test::central_differences(xi, [&] { return double(dy[i]) * reference(xi[0], act); })[0];
      }
      std::vector<float> grad(x.size());
      for (size_t i = 0; i < x.size(); ++i) grad[i] = dy[i] * activate_grad_cpu(x[i], act);
      expect_gradient(grad, want, dy, name(act, n) + " activate_grad_cpu");
      for (Context* ctx : {&gpu, &cpu}) {
        Guarded dx(*ctx, {n});
        activation_backward(*ctx, ctx->from({n}, x), ctx->from({n}, dy), dx.tensor(), act);
        expect_gradient(dx.read(), want, dy,
                        name(act, n) + " backward" + (ctx->is_cpu() ? " cpu" : ""));
      }
    }
}

TEST(Activation, RejectsMismatchedShapes) {
  for (Context ctx : {Context::cpu(), Context::vulkan()}) {
    Tensor x = ctx.zeros({2, 5}), y = ctx.zeros({9}), dy = ctx.zeros({3});
    EXPECT_THROW(activation_forward(ctx, x, y, Activation::relu), Error);
    EXPECT_THROW(activation_backward(ctx, x, dy, x, Activation::relu), Error);
  }
}

}  // namespace
}  // namespace casg
