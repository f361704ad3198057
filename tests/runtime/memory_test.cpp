// Memory's promises: sub-allocation with reuse, buffers held by the sequences that bind them,
// the staging path (CASG_VK_MEMORY=staging) with its transfers recorded into the sequence, and
// clear errors.
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "core/error.hpp"
#include "kernels/elementwise.hpp"
#include "runtime/memory.hpp"
#include "runtime/sequence.hpp"
#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

struct Placed {
  uintptr_t block;
  VkDeviceSize begin, end;
  bool overlaps(const vk::Buffer& b) const {
    return b.block_id() == block && b.offset() < end && begin < b.offset() + b.size();
  }
};
Placed placed(const Tensor& t) {
  const vk::Buffer& b = t.buffer();
  return {b.block_id(), b.offset(), b.offset() + b.size()};
}

TEST(Memory, SmallBuffersShareBlocksAndFreedRangesAreReused) {
  vk::Allocator& alloc = vk::Device::get().allocator();
  std::vector<vk::Buffer> buffers;
  const size_t blocks = alloc.block_count();
  for (int i = 0; i < 500; ++i) buffers.push_back(alloc.allocate(1000 + i));
  EXPECT_LE(alloc.block_count(), blocks + 1);
  const VkDeviceSize offset = buffers[10].offset();
  const uintptr_t block = buffers[10].block_id();
  buffers[10] = vk::Buffer();
  vk::Buffer again = alloc.allocate(1000);
  EXPECT_EQ(again.block_id(), block);
  EXPECT_EQ(again.offset(), offset);
}

TEST(Memory, CopiesAndViewsShareTheRange) {
  vk::Allocator& alloc = vk::Device::get().allocator();
  vk::Buffer a = alloc.allocate(4096);
  const uintptr_t block = a.block_id();
  const VkDeviceSize offset = a.offset();
  vk::Buffer view = a.view(256, 512);
  a = vk::Buffer();  // the view still holds the whole range
  vk::Buffer other = alloc.allocate(4096);
  EXPECT_FALSE(other.block_id() == block && other.offset() == offset);
  view = vk::Buffer();
  vk::Buffer again = alloc.allocate(4096);
  EXPECT_EQ(again.block_id(), block);
  EXPECT_EQ(again.offset(), offset);
}

// The case: every host handle to the work's tensors is dropped after recording, fresh
// allocations (which would take freed ranges) are scribbled over, and the recorded work still
// gives the right answer because the sequence holds what it binds.
TEST(Memory, ASequenceHoldsWhatItBindsUntilReset) {
  Context ctx = Context::vulkan();
  const auto x = test::random_vector(3001, 7);
  vk::Sequence seq;
  vk::Buffer result = vk::Device::get().staging_allocator().allocate(x.size() * 4);
  std::vector<Placed> dropped;
  ctx.record_into(&seq);
  {
    Tensor a = ctx.from({3001}, x), b = ctx.zeros({3001}), c = ctx.empty({3001});
    add(ctx, a, b, b);       // b = a (b was zero-filled in the sequence)
    scale(ctx, b, 2, 1, c);  // c = 2a + 1
    seq.copy(c.buffer(), result, x.size() * 4);
    for (const Tensor* t : {&a, &b, &c}) dropped.push_back(placed(*t));
  }
  ctx.record_into(nullptr);
  EXPECT_GE(seq.held_buffer_count(), 3u);

  std::vector<Tensor> others;
  for (int i = 0; i < 8; ++i) {
    others.push_back(ctx.from({3001}, std::vector<float>(3001, -1e9f)));
    for (const Placed& p : dropped) EXPECT_FALSE(p.overlaps(others.back().buffer())) << i;
  }
  ctx.run();
  seq.submit();
  std::vector<float> got(x.size()), want(x.size());
  result.download(got.data(), got.size() * 4);
  for (size_t i = 0; i < x.size(); ++i) want[i] = 2 * x[i] + 1;
  test::expect_close(got, want, 1e-6, "held buffers");

  // reset() lets go: the ranges go back to the allocator.
  seq.reset();
  EXPECT_EQ(seq.held_buffer_count(), 0u);
  others.clear();
  bool reused = false;
  for (int i = 0; i < 256 && !reused; ++i) {  // first fit takes older holes first
    others.push_back(ctx.empty({3001}));
    for (const Placed& p : dropped) reused |= p.overlaps(others.back().buffer());
  }
  EXPECT_TRUE(reused);
}

TEST(Memory, FillsAndCopiesAreOrderedWithDispatches) {
  Context ctx = Context::vulkan();
  const auto x = test::random_vector(777, 3);
  Tensor a = ctx.from({777}, x), b = ctx.empty({777});
  scale(ctx, a, 3, 0, b);                                // b = 3a
  ctx.sequence().copy(b.buffer(), a.buffer(), 777 * 4);  // a = b: after the write, before the fill
  ctx.sequence().fill(b.buffer());                       // b = 0
  add(ctx, a, b, b);                                     // b = 3x
  const auto got = ctx.read(b);
  std::vector<float> want(x);
  for (float& v : want) v *= 3;
  test::expect_close(got, want, 1e-6, "fill and copy order");
  vk::Sequence seq;
  EXPECT_THROW(seq.copy(a.buffer(), b.buffer(), 778 * 4), Error);  // past the end: one line
}

TEST(Memory, UploadsAndDownloadsRideInOneSubmission) {
  Context ctx = Context::vulkan();
  ctx.run();
  const size_t before = ctx.submitted();
  Tensor a = ctx.from({100}, test::random_vector(100, 1)), b = ctx.zeros({100});
  scale(ctx, a, 2, 0, b);
  ctx.read(b);
  EXPECT_EQ(ctx.submitted(), before + 1);
}

// Data-parallel training writes every averaged gradient back at once (train/data_parallel.cpp):
// one submission with the pending work, every value in place, on both memory paths and the CPU.
TEST(Memory, SeveralWritesRideInOneSubmission) {
  for (Context ctx : {Context::vulkan(), Context::cpu()}) {
    ctx.run();
    const size_t before = ctx.submitted();
    Tensor a = ctx.zeros({1}), b = ctx.zeros({97}), c = ctx.zeros({4099});
    const auto va = test::random_vector(1, 2), vb = test::random_vector(97, 3),
               vc = test::random_vector(4099, 4);
    scale(ctx, b, 2, 1, b);  // pending work on b, which the write must follow
    ctx.write({{&a, va.data()}, {&b, vb.data()}, {&c, vc.data()}});
    if (!ctx.is_cpu()) {
      EXPECT_EQ(ctx.submitted(), before + 1);
    }
    const auto r = ctx.read({&a, &b, &c});
    EXPECT_EQ(r[0], va);
    EXPECT_EQ(r[1], vb);
    EXPECT_EQ(r[2], vc);
  }
}

// tools/test.sh runs the runtime, kernel and model tests again with CASG_VK_MEMORY=staging:
// this makes sure that run really takes the staging path.
TEST(Memory, TheStagingPathIsTakenWhenForced) {
  vk::Device& dev = vk::Device::get();
  Context ctx = Context::vulkan();
  Tensor t = ctx.zeros({16});
  if (vk::staging_forced()) {
    EXPECT_EQ(dev.memory_path(), vk::MemoryPath::staging);
    EXPECT_FALSE(t.buffer().mapped());
    EXPECT_THROW(t.buffer().download(nullptr, 4), Error);  // host access is refused, by name
  }
  EXPECT_EQ(t.buffer().mapped(), dev.memory_path() == vk::MemoryPath::mapped);
  EXPECT_EQ(ctx.read(t), std::vector<float>(16, 0.0f));
}

TEST(Memory, AnUnknownMemoryModeIsRefused) {
  const char* was = std::getenv("CASG_VK_MEMORY");
  const std::string saved = was ? was : "";
  setenv("CASG_VK_MEMORY", "device-local", 1);
  try {
    vk::staging_forced();
    ADD_FAILURE() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("CASG_VK_MEMORY=device-local: expected auto or staging"),
              std::string::npos)
        << e.what();
  }
  if (was)
    setenv("CASG_VK_MEMORY", saved.c_str(), 1);
  else
    unsetenv("CASG_VK_MEMORY");
}

TEST(Memory, LargeBuffersAndOutOfMemory) {
  vk::Device& dev = vk::Device::get();
  vk::Buffer big = dev.allocator().allocate(100u << 20);  // above the block size: its own
  const size_t at = (100u << 20) - 4000;
  std::vector<float> v(1000, 3.0f), back(1000);
  vk::Buffer up = dev.staging_allocator().allocate(4000),
             down = dev.staging_allocator().allocate(4000);
  up.upload(v.data(), 4000);
  vk::Sequence seq;
  seq.copy(up, big, 4000, 0, at);
  seq.copy(big, down, 4000, at, 0);
  seq.submit();
  down.download(back.data(), 4000);
  EXPECT_EQ(v, back);
  try {
    dev.allocator().allocate(size_t(1) << 46);  // 64 TiB
    FAIL() << "expected an out-of-memory error";
  } catch (const Error& e) {
    // Refused against the device's limit before Vulkan is asked (the size and limit named).
    EXPECT_NE(
        std::string(e.what()).find("MiB buffer exceeds the device's maxMemoryAllocationSize ("),
        std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace casg
