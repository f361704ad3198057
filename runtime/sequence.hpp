#pragma once
// Sequence: dispatches recorded into one command buffer and submitted as one. A barrier is
// inserted only where a dispatch reads or writes a range that an earlier dispatch (since the
// last barrier) wrote, or writes a range that one read. A finished sequence can be submitted
// again and again without re-recording: autoregressive loops record once and re-submit.
#include <vulkan/vulkan.h>

#include <cstdint>
#include <initializer_list>
#include <string>
#include <vector>

#include "runtime/device.hpp"
#include "runtime/memory.hpp"

namespace casg::vk {

class Kernel;

enum class Access { read, write, read_write };

struct Arg {
  const Buffer* buffer;
  Access access;
};
inline Arg in(const Buffer& b) { return {&b, Access::read}; }
inline Arg out(const Buffer& b) { return {&b, Access::write}; }
inline Arg inout(const Buffer& b) { return {&b, Access::read_write}; }

// The work a dispatch does, for the profiler's GFLOP/s and GB/s.
struct Work {
  double flops = 0;
  double bytes = 0;
};

struct Groups {
  uint32_t x = 1, y = 1, z = 1;
};

struct DispatchTiming {
  std::string kernel;
  double microseconds;
  Work work;
};

class Sequence {
 public:
  explicit Sequence(Device& device = Device::get());
  ~Sequence();
  Sequence(const Sequence&) = delete;
  Sequence& operator=(const Sequence&) = delete;

  template <class Push>
  void dispatch(Kernel& kernel, std::initializer_list<Arg> args, const Push& push, Groups groups,
                Work work = {}) {
    dispatch_raw(kernel, args.begin(), args.size(), &push, sizeof(Push), groups, work);
  }
  void dispatch_raw(Kernel& kernel, const Arg* args, size_t arg_count, const void* push,
                    size_t push_bytes, Groups groups, Work work);

  // Ends the recording on first use, then runs the whole sequence to completion. Safe to call
  // again: the same commands run again on the buffers' current contents.
  void submit();
  // Forget the recording (and its descriptor sets) to record a new one.
  void reset();

  size_t dispatch_count() const { return dispatches_.size(); }
  size_t barrier_count() const { return barriers_; }
  size_t descriptor_pool_count() const { return pools_.size(); }
  bool recording() const { return state_ == State::recording; }
  // Per-dispatch GPU times of the last submit; empty unless profiling (CASG_PROFILE=1 or
  // enable_timing(true) before the first dispatch).
  const std::vector<DispatchTiming>& timings() const { return timings_; }
  void enable_timing(bool on);

 private:
  struct Range {
    uintptr_t block;
    VkDeviceSize begin, end;
    bool overlaps(const Range& o) const {
      return block == o.block && begin < o.end && o.begin < end;
    }
  };
  struct Recorded {
    std::string kernel;
    Work work;
  };
  enum class State { empty, recording, finished };

  void begin();
  // A set of `descriptors` storage buffers, from the current pool while it has room for both
  // the set and its descriptors, else from the next one.
  VkDescriptorSet allocate_set(VkDescriptorSetLayout layout, uint32_t descriptors);
  void barrier(VkCommandBuffer cmd);

  Device& device_;
  VkCommandBuffer cmd_ = VK_NULL_HANDLE;
  std::vector<VkDescriptorPool> pools_;
  size_t pool_index_ = 0;
  uint32_t sets_in_pool_ = 0, descriptors_in_pool_ = 0;
  VkQueryPool queries_ = VK_NULL_HANDLE;
  uint32_t query_capacity_ = 0;
  bool timing_ = false;
  State state_ = State::empty;
  std::vector<Range> written_, read_;
  std::vector<Recorded> dispatches_;
  std::vector<DispatchTiming> timings_;
  size_t barriers_ = 0;
};

}  // namespace casg::vk
