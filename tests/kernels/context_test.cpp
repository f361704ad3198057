// Context (kernels/context.hpp) as the kernels see it, on both backends: zeros, uploads and
// reads, writes after pending work, the cached ones, counts of dispatches and submissions, and
// the errors of the CPU backend. The memory paths underneath (mapped and staging, one
// submission for many transfers, record_into) are tests/runtime/memory_test.cpp's.
#include "kernels/context.hpp"

#include <cmath>
#include <cstdlib>
#include <string>

#include "kernels/elementwise.hpp"
#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

TEST(Context, ZerosUploadsAndReadsRoundTrip) {
  for (Context ctx : {Context::cpu(), Context::vulkan()}) {
    SCOPED_TRACE(ctx.is_cpu() ? "cpu" : "vulkan");
    for (int64_t n : {1, 3, 257, 100003}) {
      const auto v = test::random_vector(size_t(n), uint32_t(n));
      EXPECT_EQ(ctx.read(ctx.from({n}, v)), v);
      EXPECT_EQ(ctx.read(ctx.zeros({n})), std::vector<float>(size_t(n), 0.0f));
    }
    EXPECT_THROW(ctx.from({2, 2}, std::vector<float>(3)), Error);
  }
}

// A write lands after the work recorded before it and before the work recorded after it.
TEST(Context, WritesAreOrderedWithRecordedWork) {
  for (Context ctx : {Context::cpu(), Context::vulkan()}) {
    Tensor x = ctx.from({4}, std::vector<float>{1, 2, 3, 4}), y = ctx.zeros({4});
    scale(ctx, x, 2.0f, 0.0f, y);  // y = 2x, recorded (or run) before the write to x
    const std::vector<float> v{10, 20, 30, 40};
    ctx.write(x, v.data());
    Tensor y2 = ctx.zeros({4});
    scale(ctx, x, 1.0f, 1.0f, y2);  // y2 = x + 1, after it
    const auto both = ctx.read({&y, &y2});
    EXPECT_EQ(both[0], (std::vector<float>{2, 4, 6, 8}));
    EXPECT_EQ(both[1], (std::vector<float>{11, 21, 31, 41}));
  }
}

// empty() promises nothing; with CASG_POISON_EMPTY=1 (as ctest runs) Vulkan fills it with NaN,
// so a kernel that leaves an output element unwritten is caught.
TEST(Context, EmptyIsPoisonedWhenAsked) {
  const char* poison = std::getenv("CASG_POISON_EMPTY");
  if (!poison || std::string(poison) != "1") GTEST_SKIP() << "CASG_POISON_EMPTY is not 1";
  Context gpu = Context::vulkan();
  for (float v : gpu.read(gpu.empty({37}))) EXPECT_TRUE(std::isnan(v));
}

TEST(Context, OnesAreCachedAndGrow) {
  for (Context ctx : {Context::cpu(), Context::vulkan()}) {
    const Tensor a = ctx.ones(5), b = ctx.ones(3), c = ctx.ones(9);
    EXPECT_EQ(ctx.read(a), std::vector<float>(5, 1.0f));
    EXPECT_EQ(b.numel(), 5);  // the cached tensor: at least n ones
    EXPECT_EQ(ctx.read(c), std::vector<float>(9, 1.0f));
  }
}

TEST(Context, CountsDispatchesAndSubmissions) {
  Context gpu = Context::vulkan();
  Tensor x = gpu.from({8}, std::vector<float>(8, 1.0f)), y = gpu.zeros({8});
  gpu.run();
  const size_t d0 = gpu.dispatched(), s0 = gpu.submitted();
  for (int i = 0; i < 3; ++i) scale(gpu, x, 1.0f, float(i), y);
  gpu.run();
  EXPECT_EQ(gpu.dispatched() - d0, 3u);
  EXPECT_EQ(gpu.submitted() - s0, 1u);
  gpu.run();  // nothing recorded: nothing submitted
  EXPECT_EQ(gpu.submitted() - s0, 1u);
  Context cpu = Context::cpu();
  Tensor out = cpu.zeros({2});
  scale(cpu, cpu.zeros({2}), 1.0f, 0.0f, out);
  EXPECT_EQ(cpu.dispatched(), 0u);
}

TEST(Context, TheCpuBackendHasNoDevice) {
  Context cpu = Context::cpu();
  EXPECT_TRUE(cpu.is_cpu());
  EXPECT_EQ(cpu.backend(), Backend::cpu);
  EXPECT_THROW(cpu.device(), Error);
  EXPECT_THROW(cpu.sequence(), Error);
  EXPECT_EQ(Context::vulkan().backend(), Backend::vulkan);
}

}  // namespace
}  // namespace casg
