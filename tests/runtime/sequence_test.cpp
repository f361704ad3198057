// The runtime's promises: barriers only where needed, re-submission without re-recording,
// pipelines cached, sub-allocation, and clear errors.
#include <gtest/gtest.h>

#include <cstdlib>

#include "core/error.hpp"
#include "kernels/elementwise.hpp"
#include "kernels/vq.hpp"
#include "kernels/vq_train.hpp"
#include "runtime/kernel.hpp"
#include "runtime/sequence.hpp"
#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

TEST(Sequence, DependentChainInOneSubmissionEqualsSeparateSubmissions) {
  Context ctx = Context::vulkan();
  const auto x = test::random_vector(1000, 1);
  // y = ((x * 2 + 1) * 3 + 1) ..., each step reading the last one's output.
  auto chain = [&](bool one_submission) {
    Tensor a = ctx.from({1000}, x), b = ctx.zeros({1000});
    for (int i = 0; i < 6; ++i) {
      Tensor& src = i % 2 ? b : a;
      Tensor& dst = i % 2 ? a : b;
      scale(ctx, src, 2.0f + i, 1.0f, dst);
      if (!one_submission) ctx.run();
    }
    return ctx.read(a);
  };
  const auto together = chain(true), apart = chain(false);
  EXPECT_EQ(together, apart);
  std::vector<float> want(x);
  for (int i = 0; i < 6; ++i)
    for (float& v : want) v = v * (2.0f + i) + 1.0f;
  test::expect_close(together, want, 1e-6, "chain");
}

TEST(Sequence, BarriersOnlyOnHazards) {
  Context ctx = Context::vulkan();
  Tensor a = ctx.zeros({64}), b = ctx.zeros({64}), c = ctx.zeros({64}), d = ctx.zeros({64});
  vk::Sequence seq;
  ctx.record_into(&seq);
  scale(ctx, a, 1, 1, b);  // writes b
  scale(ctx, a, 1, 2, c);  // independent: reads a, writes c
  EXPECT_EQ(seq.barrier_count(), 0u);
  scale(ctx, b, 1, 3, d);  // reads b: read-after-write
  EXPECT_EQ(seq.barrier_count(), 1u);
  scale(ctx, c, 1, 4, a);  // writes a, which the first two read: write-after-read... but a
                           // barrier already separated them; c was written before it too
  EXPECT_EQ(seq.barrier_count(), 1u);
  scale(ctx, d, 1, 5, d);  // d written since the last barrier: a barrier
  EXPECT_EQ(seq.barrier_count(), 2u);
  ctx.record_into(nullptr);
  seq.submit();
  const auto dv = ctx.read(d);
  EXPECT_FLOAT_EQ(dv[0], 1 + 3 + 5);
}

// Pools are sized by descriptors, not sets: 200 dispatches of vq_train (13 buffers each, 2600
// descriptors) need two 2048-descriptor pools though 200 sets fit one; the results are right.
TEST(Sequence, DescriptorPoolsCountDescriptors) {
  Context ctx = Context::vulkan();
  const int64_t K = 5, D = 3;
  const auto codes = test::random_vector(K * D, 4);
  VqCodebook cb = pack_codebook(ctx, codes.data(), K, D);
  vk::Sequence seq;
  ctx.record_into(&seq);
  for (int i = 0; i < 200; ++i) vq_refresh_codebook(ctx, cb);
  ctx.record_into(nullptr);
  EXPECT_EQ(seq.dispatch_count(), 200u);
  EXPECT_EQ(seq.descriptor_pool_count(), 2u);
  seq.submit();
  const std::vector<float> norms = ctx.read(cb.norms);
  for (int64_t k = 0; k < K; ++k) {
    double n = 0;
    for (int64_t d = 0; d < D; ++d)
      n += double(codes[size_t(k * D + d)]) * codes[size_t(k * D + d)];
    EXPECT_NEAR(norms[size_t(k)], n, 1e-5 * (1 + n)) << k;
  }
}

TEST(Sequence, ResubmittingRunsTheRecordingAgain) {
  Context ctx = Context::vulkan();
  Tensor x = ctx.from({37}, std::vector<float>(37, 1.0f));
  vk::Sequence seq;
  ctx.record_into(&seq);
  scale(ctx, x, 2.0f, 0.0f, x);  // in place: each submission doubles x
  ctx.record_into(nullptr);
  for (int i = 0; i < 5; ++i) seq.submit();
  EXPECT_EQ(ctx.read(x), std::vector<float>(37, 32.0f));
  EXPECT_EQ(seq.dispatch_count(), 1u);
}

TEST(Sequence, DispatchAfterSubmitNeedsReset) {
  Context ctx = Context::vulkan();
  Tensor x = ctx.zeros({4});
  vk::Sequence seq;
  ctx.record_into(&seq);
  scale(ctx, x, 1, 1, x);
  seq.submit();
  EXPECT_THROW(scale(ctx, x, 1, 1, x), Error);
  seq.reset();
  scale(ctx, x, 1, 1, x);
  seq.submit();
  ctx.record_into(nullptr);
  EXPECT_EQ(ctx.read(x), std::vector<float>(4, 2.0f));
}

TEST(Kernel, PipelinesAreCreatedOncePerSpecialization) {
  vk::Device& dev = vk::Device::get();
  vk::Kernel& a = dev.kernel("elementwise");
  const size_t count = dev.kernel_count();
  EXPECT_EQ(&dev.kernel("elementwise"), &a);
  EXPECT_EQ(dev.kernel_count(), count);
  vk::Kernel& b = dev.kernel("gemm", {8});
  EXPECT_NE(&dev.kernel("gemm", {16}), &b);
  EXPECT_EQ(dev.kernel_count(), count + 2);
}

TEST(Kernel, DeclaredAccessComesFromTheSpirv) {
  vk::Device& dev = vk::Device::get();
  const vk::Kernel& ew = dev.kernel("elementwise");
  ASSERT_EQ(ew.binding_count(), 3u);
  EXPECT_TRUE(ew.access(0).non_writable);  // readonly inputs
  EXPECT_TRUE(ew.access(1).non_writable);
  EXPECT_FALSE(ew.access(2).non_writable);  // the output
  const vk::Kernel& vq = dev.kernel("vq_search", {dev.subgroup_lanes(), 8, 4});
  ASSERT_EQ(vq.binding_count(), 6u);
  EXPECT_TRUE(vq.access(4).non_readable);  // writeonly indices
  EXPECT_FALSE(vq.access(4).non_writable);
  const vk::Kernel &update = dev.kernel("adam_update"), &coef = dev.kernel("adam");
  EXPECT_TRUE(update.access(4).non_writable);  // the variant that only reads the coefficient
  EXPECT_FALSE(coef.access(4).non_writable);
}

// An output labelled `in` would lose its barrier: the next reader would race with the write.
// The labels are checked against the shader's declarations at every dispatch.
TEST(Sequence, AMislabelledArgumentIsAnError) {
  vk::Device& dev = vk::Device::get();
  Context ctx = Context::vulkan();
  Tensor x = ctx.zeros({4}), y = ctx.zeros({4});
  struct Push {
    uint32_t n, op, act;
    float alpha, beta;
    uint32_t period;
  } push{4, 4, 0, 2.0f, 1.0f, 0};
  vk::Sequence seq;
  auto message = [&](std::initializer_list<vk::Arg> args) {
    try {
      seq.dispatch(dev.kernel("elementwise"), args, push, {1, 1, 1});
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message({vk::in(x.buffer()), vk::in(x.buffer()), vk::in(y.buffer())}),
            "kernel elementwise: buffer 2 is bound as in, but the shader may write it (declare it "
            "readonly, or bind it out)");
  EXPECT_EQ(message({vk::out(x.buffer()), vk::in(x.buffer()), vk::out(y.buffer())}),
            "kernel elementwise: buffer 0 is bound as out, but the shader declares it readonly");
  EXPECT_EQ(seq.dispatch_count(), 0u);
  seq.dispatch(dev.kernel("elementwise"),
               {vk::in(x.buffer()), vk::in(x.buffer()), vk::out(y.buffer())}, push, {1, 1, 1});
  EXPECT_EQ(seq.dispatch_count(), 1u);
}

// gemv_texels_m1 reads its weight (binding 1) with texelFetch: a uniform texel buffer, read-only
// by nature; gemv_m1 reads the same binding with storage loads.
TEST(Kernel, TexelBindingsComeFromTheSpirv) {
  vk::Device& dev = vk::Device::get();
  const vk::Kernel& texels = dev.kernel("gemv_texels_m1", {dev.subgroup_lanes(), 8});
  ASSERT_EQ(texels.binding_count(), 4u);
  EXPECT_TRUE(texels.access(1).texels);
  EXPECT_TRUE(texels.access(1).non_writable);
  for (uint32_t b : {0u, 2u, 3u}) EXPECT_FALSE(texels.access(b).texels) << b;
  EXPECT_FALSE(dev.kernel("gemv_m1", {dev.subgroup_lanes(), 8}).access(1).texels);
}

// A texel binding is read through a view of whole 16-byte texels, bound `in`; anything else is
// an error naming the kernel and the binding, before anything is recorded.
TEST(Sequence, TexelBindingsAreCheckedBeforeRecording) {
  vk::Device& dev = vk::Device::get();
  Context ctx = Context::vulkan();
  Tensor x = ctx.zeros({8}), w = ctx.zeros({8}), ragged = ctx.zeros({6}), y = ctx.zeros({2});
  struct Push {
    uint32_t M, N, K, a_off, b_off, bias_off, c_off, has_bias;
    float alpha, beta;
    uint32_t act, ldc, lda, ldb;
  } push{1, 2, 4, 0, 0, 0, 0, 0, 1.0f, 0.0f, 0, 2, 4, 4};
  vk::Sequence seq;
  vk::Kernel& kernel = dev.kernel("gemv_texels_m1", {dev.subgroup_lanes(), 8});
  auto message = [&](const vk::Arg& weight) {
    try {
      seq.dispatch(kernel,
                   {vk::in(x.buffer()), weight, vk::unused(ctx.dummy()), vk::out(y.buffer())}, push,
                   {1, 1, 1});
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message(vk::out(w.buffer())),
            "kernel gemv_texels_m1: buffer 1 is a texel buffer, which is read only: bind it in");
  const std::string ragged_message = message(vk::in(ragged.buffer()));
  EXPECT_NE(ragged_message.find("kernel gemv_texels_m1: texel buffer 1 (24 bytes at offset "),
            std::string::npos)
      << ragged_message;
  EXPECT_NE(ragged_message.find(") is not whole 16-byte texels"), std::string::npos);
  EXPECT_EQ(seq.dispatch_count(), 0u);
  EXPECT_EQ(message(vk::in(w.buffer())), "no error");
  EXPECT_EQ(seq.dispatch_count(), 1u);
}

TEST(Kernel, BadArgumentsAreClearErrors) {
  vk::Device& dev = vk::Device::get();
  EXPECT_THROW(dev.kernel("no_such_kernel"), Error);
  Context ctx = Context::vulkan();
  Tensor x = ctx.zeros({4});
  struct Push {
    uint32_t n;
  };
  vk::Sequence seq;
  // elementwise takes three buffers.
  EXPECT_THROW(seq.dispatch(dev.kernel("elementwise"), {vk::in(x.buffer())}, Push{4}, {1, 1, 1}),
               Error);
  Tensor small = ctx.zeros({3}), y = ctx.zeros({4});
  EXPECT_THROW(add(ctx, x, small, y), Error);  // 3 does not tile 4
}

}  // namespace
}  // namespace casg
