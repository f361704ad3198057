#pragma once
// Memory: buffers are sub-allocated from large blocks (one VkDeviceMemory + one VkBuffer each),
// so a model's hundreds of tensors cost a handful of allocations. Where the device has
// host-visible device-local memory as its main heap (lavapipe, integrated GPUs, ReBAR) blocks
// are mapped and uploads are memcpy; elsewhere uploads and downloads go through staging.
#include <vulkan/vulkan.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

namespace casg::vk {

class Device;
struct Block;

// A range of device memory. Move-only; frees its range when destroyed.
class Buffer {
 public:
  Buffer() = default;
  ~Buffer();
  Buffer(Buffer&& other) noexcept;
  Buffer& operator=(Buffer&& other) noexcept;
  Buffer(const Buffer&) = delete;
  Buffer& operator=(const Buffer&) = delete;

  VkBuffer handle() const;
  VkDeviceSize offset() const { return offset_; }
  VkDeviceSize size() const { return size_; }
  bool valid() const { return block_ != nullptr; }
  // Identity for hazard tracking: the block's buffer plus this range.
  uintptr_t block_id() const { return reinterpret_cast<uintptr_t>(block_); }

  // A non-owning handle to [offset, offset + bytes) of this buffer (offset aligned to the
  // device's minStorageBufferOffsetAlignment); it must not outlive this buffer.
  Buffer view(size_t offset, size_t bytes) const;

  void upload(const void* src, size_t bytes, size_t dst_offset = 0);
  void download(void* dst, size_t bytes, size_t src_offset = 0) const;
  void fill_zero();

 private:
  friend class Allocator;
  Block* block_ = nullptr;
  VkDeviceSize offset_ = 0, size_ = 0;
  bool owner_ = true;
  void release();
};

class Allocator {
 public:
  explicit Allocator(Device& device);
  ~Allocator();
  Buffer allocate(size_t bytes);  // throws casg::Error on out of memory
  bool host_mapped() const { return host_mapped_; }
  size_t block_count() const { return blocks_.size(); }
  void free(Block* block, VkDeviceSize offset, VkDeviceSize size);

 private:
  Block* new_block(VkDeviceSize bytes, bool dedicated);
  Device& device_;
  uint32_t memory_type_ = 0;
  uint32_t heap_ = 0;
  bool host_mapped_ = false;
  VkDeviceSize block_bytes_ = 0, alignment_ = 16;
  std::vector<std::unique_ptr<Block>> blocks_;
};

}  // namespace casg::vk
