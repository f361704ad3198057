#pragma once
// Memory: buffers are sub-allocated from large blocks (one VkDeviceMemory + one VkBuffer each),
// so a model's hundreds of tensors cost a handful of allocations.
//
// Two ways for data to reach the host (MemoryPath). Where the device has host-visible
// device-local memory as its main heap (lavapipe, integrated GPUs, ReBAR) blocks are mapped and
// the host reads and writes them with memcpy. Elsewhere (discrete GPUs) blocks are device-local
// only, and data moves through host-visible staging buffers by copies recorded into a Sequence.
// CASG_VK_MEMORY=staging forces the second path on any device, so CI runs what a discrete GPU
// runs.
#include <vulkan/vulkan.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

namespace casg::vk {

class Device;
class Allocator;
struct Block;

enum class MemoryPath { mapped, staging };
// CASG_VK_MEMORY: unset or "auto" lets the device decide; "staging" forces staging; anything
// else is an error naming the variable.
bool staging_forced();
// The device's path: staging when forced or when no mappable device-local type lies on the
// largest device-local heap.
MemoryPath choose_memory_path(VkPhysicalDevice physical);

// A sub-allocated range of one block, returned to its allocator when the last Buffer that
// shares it goes.
struct Range {
  Allocator* allocator = nullptr;
  Block* block = nullptr;
  VkDeviceSize offset = 0, size = 0;
  ~Range();
};

// A handle to device memory. Copies share the range, and a view keeps its whole range alive:
// a Sequence holds a copy of every buffer it binds, so memory is never reused while recorded
// work may still touch it.
class Buffer {
 public:
  Buffer() = default;

  VkBuffer handle() const;
  VkDeviceSize offset() const { return offset_; }
  VkDeviceSize size() const { return size_; }
  bool valid() const { return range_ != nullptr; }
  bool mapped() const;
  // Identity for hazard tracking: the block this range lies in.
  uintptr_t block_id() const {
    return reinterpret_cast<uintptr_t>(range_ ? range_->block : nullptr);
  }

  // [offset, offset + bytes) of this buffer; offset aligned to the device's
  // minStorageBufferOffsetAlignment.
  Buffer view(size_t offset, size_t bytes) const;

  // Host access to mapped memory (MemoryPath::mapped and staging buffers); Context moves data
  // to the other kind through a Sequence.
  void upload(const void* src, size_t bytes, size_t dst_offset = 0) const;
  void download(void* dst, size_t bytes, size_t src_offset = 0) const;

 private:
  friend class Allocator;
  std::shared_ptr<Range> range_;
  VkDeviceSize offset_ = 0, size_ = 0;  // offset_ is within the block
  char* host() const;
};

class Allocator {
 public:
  enum class Purpose {
    storage,  // shader storage buffers, also copied to and from
    staging,  // host-visible transfer buffers for MemoryPath::staging
  };
  Allocator(Device& device, Purpose purpose, MemoryPath path);
  ~Allocator();
  Buffer allocate(size_t bytes);  // throws casg::Error on out of memory
  bool host_mapped() const { return host_mapped_; }
  size_t block_count() const { return blocks_.size(); }
  void free(Block* block, VkDeviceSize offset, VkDeviceSize size);

 private:
  Block* new_block(VkDeviceSize bytes, bool dedicated);
  Device& device_;
  VkBufferUsageFlags usage_ = 0;
  uint32_t memory_type_ = 0;
  uint32_t heap_ = 0;
  bool host_mapped_ = false;
  VkDeviceSize block_bytes_ = 0, alignment_ = 16;
  std::vector<std::unique_ptr<Block>> blocks_;
};

}  // namespace casg::vk
