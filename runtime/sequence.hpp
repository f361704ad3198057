#pragma once
// Sequence: dispatches, fills and copies recorded into one command buffer and submitted as one.
// A barrier is inserted only where a command reads or writes a range that an earlier command
// (since the last barrier) wrote, or writes a range that one read. A finished sequence can be
// submitted again and again without re-recording: autoregressive loops record once and
// re-submit.
//
// A sequence holds a share of every buffer it binds until reset() or destruction, so a caller
// may drop its tensors as soon as the work is recorded: the memory is not reused before the
// recorded work stops touching it.
#include <vulkan/vulkan.h>

#include <cstdint>
#include <initializer_list>
#include <string>
#include <vector>

#include "runtime/device.hpp"
#include "runtime/memory.hpp"

namespace casg::vk {

class Kernel;

// How a dispatch uses a binding; each is checked against the shader's readonly / writeonly
// declarations (Sequence::check_declared_access) except the last two.
//   mode_read: a binding the shader writes in another mode (a forward mode writes what the
//              backward mode reads), read here: tracked as a read.
//   unused:    a placeholder this mode of the kernel never touches (the context's dummy buffer
//              for an absent tensor): bound, not tracked.
enum class Access { read, write, read_write, mode_read, unused };

struct Arg {
  Buffer buffer;  // a share of the buffer, held by the sequence
  Access access;
};
inline Arg in(const Buffer& b) { return {b, Access::read}; }
inline Arg out(const Buffer& b) { return {b, Access::write}; }
inline Arg inout(const Buffer& b) { return {b, Access::read_write}; }
inline Arg mode_read(const Buffer& b) { return {b, Access::mode_read}; }
inline Arg unused(const Buffer& b) { return {b, Access::unused}; }

// The work a dispatch does, for the profiler's GFLOP/s and GB/s.
struct Work {
  double flops = 0;
  double bytes = 0;
};

struct Groups {
  uint32_t x = 1, y = 1, z = 1;
};

// One recorded command of a submission as the GPU timed it: a kernel's name, or "fill" / "copy".
struct DispatchTiming {
  std::string kernel;
  double start_us;      // the device's timestamp clock, in microseconds
  double microseconds;  // duration
  Work work;
  uint64_t sequence;  // Sequence::id() of the sequence that ran it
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
  // Set every 4-byte word of the buffer to `word` (vkCmdFillBuffer; a whole number of words).
  void fill(const Buffer& dst, uint32_t word = 0);
  // Copy `bytes` from src at src_offset to dst at dst_offset (vkCmdCopyBuffer).
  void copy(const Buffer& src, const Buffer& dst, size_t bytes, size_t src_offset = 0,
            size_t dst_offset = 0);

  // Ends the recording on first use, then runs the whole sequence to completion. Safe to call
  // again: the same commands run again on the buffers' current contents.
  void submit();
  // Forget the recording (and its descriptor sets) to record a new one.
  void reset();

  size_t dispatch_count() const { return dispatches_; }
  size_t command_count() const { return commands_.size(); }  // dispatches, fills and copies
  size_t held_buffer_count() const { return held_.size(); }
  uint64_t id() const { return id_; }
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
    std::string name;
    Work work;
  };
  enum class State { empty, recording, finished };

  // Opens the recording (and the timestamp pool) before the first command.
  void begin(const char* what, const std::string& kernel = {});
  // Inserts a barrier if the arguments conflict with what ran since the last one, then takes
  // a share of each buffer.
  void order_after_hazards(const Arg* args, size_t count);
  static void check_declared_access(const Kernel& kernel, uint32_t binding, Access access);
  // After a command: its record and, when timing, its end timestamp.
  void recorded(std::string name, Work work, VkPipelineStageFlagBits stage);
  // A set of `descriptors` descriptors, from the current pool while it has room for both
  // the set and its descriptors, else from the next one.
  VkDescriptorSet allocate_set(VkDescriptorSetLayout layout, uint32_t descriptors);
  void check_texels(const Kernel& kernel, size_t binding, const Buffer& b) const;
  VkBufferView texel_view(const Buffer& b);  // held until reset()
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
  std::vector<Buffer> held_;
  std::vector<VkBufferView> views_;
  std::vector<Recorded> commands_;
  std::vector<DispatchTiming> timings_;
  size_t dispatches_ = 0, barriers_ = 0;
  uint64_t id_;
};

}  // namespace casg::vk
