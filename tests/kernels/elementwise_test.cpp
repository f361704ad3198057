// Elementwise arithmetic (kernels/elementwise.hpp) on both backends against a naive loop:
// every op, broadcast second operands, sizes around the 256-lane workgroups and past the
// 65535-workgroup row of the dispatch grid.
#include "kernels/elementwise.hpp"

#include <functional>
#include <string>

#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

using test::Guarded;

struct Op {
  const char* name;
  bool binary;  // reads x1
  std::function<void(Context&, const Tensor&, const Tensor&, Tensor&)> run;
  std::function<float(float, float)> want;  // of x0[i], x1[i % period]
};

const std::vector<Op>& ops() {
  static const std::vector<Op> all{
      {"add", true,
       [](Context& c, const Tensor& a, const Tensor& b, Tensor& y) { add(c, a, b, y); },
       [](float a, float b) { return a + b; }},
      {"axpby", true,
       [](Context& c, const Tensor& a, const Tensor& b, Tensor& y) {
         axpby(c, 0.3f, a, -1.7f, b, y);
       },
       [](float a, float b) { return 0.3f * a + -1.7f * b; }},
      {"mul", true,
       [](Context& c, const Tensor& a, const Tensor& b, Tensor& y) { mul(c, a, b, y); },
       [](float a, float b) { return a * b; }},
      {"scale", false,
       [](Context& c, const Tensor& a, const Tensor&, Tensor& y) { scale(c, a, 2.5f, -0.25f, y); },
       [](float a, float) { return 2.5f * a + -0.25f; }},
  };
  return all;
}

void check_op(Context& ctx, const Op& op, int64_t n, int64_t period, uint32_t seed) {
  const std::string what = std::string(op.name) + " n=" + std::to_string(n) +
                           " period=" + std::to_string(period) + (ctx.is_cpu() ? " cpu" : "");
  const auto x0 = test::random_vector(size_t(n), seed),
             x1 = test::random_vector(size_t(period), seed + 1);
  std::vector<float> want(x0.size());
  for (int64_t i = 0; i < n; ++i) want[size_t(i)] = op.want(x0[size_t(i)], x1[size_t(i % period)]);
  Guarded y(ctx, {n});
  const Tensor t1 = op.binary ? ctx.from({period}, x1) : Tensor();
  op.run(ctx, ctx.from({n}, x0), t1, y.tensor());
  test::expect_close(y.read(), want, 1e-6, what);
}

TEST(Elementwise, EveryOpMatchesTheNaiveLoop) {
  Context gpu = Context::vulkan(), cpu = Context::cpu();
  uint32_t seed = 1;
  for (const Op& op : ops())
    for (int64_t n : {1, 2, 13, 255, 256, 257, 4099})
      for (Context* ctx : {&gpu, &cpu}) check_op(*ctx, op, n, n, seed += 2);
}

// x1 shorter than x0 repeats: a bias row added to every row, a per-channel gain.
TEST(Elementwise, ShortSecondOperandsBroadcast) {
  Context gpu = Context::vulkan(), cpu = Context::cpu();
  uint32_t seed = 50;
  for (const Op& op : ops())
    for (auto [n, period] :
         {std::pair<int64_t, int64_t>{7, 1}, {3 * 37, 37}, {5 * 256, 256}, {11 * 257, 257}})
      for (Context* ctx : {&gpu, &cpu}) check_op(*ctx, op, n, period, seed += 2);
}

// More than 65535 workgroups of 256: the grid's second row (gl_NumWorkGroups.x) in the index.
TEST(Elementwise, LargeTensorsUseTheSecondGridRow) {
  Context gpu = Context::vulkan();
  const int64_t period = 3 * 5 * 7, n = period * 159800;  // 16779000 > 65535 * 256
  check_op(gpu, ops()[1], n, period, 99);
}

TEST(Elementwise, EmptyTensorsAreANoOp) {
  for (Context ctx : {Context::cpu(), Context::vulkan()}) {
    Tensor a = ctx.zeros({0}), y = ctx.zeros({0});
    EXPECT_NO_THROW(scale(ctx, a, 2.0f, 1.0f, y));
    EXPECT_NO_THROW(ctx.read(y));
  }
}

TEST(Elementwise, RejectsOperandsThatDoNotTile) {
  for (Context ctx : {Context::cpu(), Context::vulkan()}) {
    Tensor a = ctx.zeros({12}), b = ctx.zeros({5}), y = ctx.zeros({12}), short_y = ctx.zeros({11});
    EXPECT_THROW(add(ctx, a, b, y), Error);
    EXPECT_THROW(mul(ctx, a, Tensor(), y), Error);
    EXPECT_THROW(scale(ctx, a, 1.0f, 0.0f, short_y), Error);
    EXPECT_NO_THROW(add(ctx, a, ctx.zeros({4}), y));
  }
}

}  // namespace
}  // namespace casg
