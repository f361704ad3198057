#include "runtime/memory.hpp"

#include <algorithm>
#include <cstring>
#include <iterator>
#include <map>

#include "core/error.hpp"
#include "runtime/device.hpp"
#include "runtime/vk_check.hpp"

namespace casg::vk {

struct Block {
  Allocator* owner = nullptr;
  VkDeviceMemory memory = VK_NULL_HANDLE;
  VkBuffer buffer = VK_NULL_HANDLE;
  VkDeviceSize size = 0;
  void* mapped = nullptr;
  std::map<VkDeviceSize, VkDeviceSize> free_ranges;  // offset -> size, coalesced
};

namespace {

constexpr VkDeviceSize kBlockBytes = 64ull << 20;
constexpr VkBufferUsageFlags kUsage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT |
                                      VK_BUFFER_USAGE_TRANSFER_SRC_BIT |
                                      VK_BUFFER_USAGE_TRANSFER_DST_BIT;

VkDeviceSize align_up(VkDeviceSize v, VkDeviceSize a) { return (v + a - 1) / a * a; }

std::string mib(VkDeviceSize bytes) {
  return std::to_string((bytes + (1 << 20) - 1) >> 20) + " MiB";
}

uint32_t find_memory_type(const VkPhysicalDeviceMemoryProperties& mem, uint32_t type_bits,
                          VkMemoryPropertyFlags want) {
  for (uint32_t i = 0; i < mem.memoryTypeCount; ++i)
    if ((type_bits & (1u << i)) && (mem.memoryTypes[i].propertyFlags & want) == want) return i;
  return UINT32_MAX;
}

// A temporary host-visible buffer for transfers to memory the host cannot map.
struct Staging {
  Device& device;
  VkBuffer buffer = VK_NULL_HANDLE;
  VkDeviceMemory memory = VK_NULL_HANDLE;
  void* mapped = nullptr;

  Staging(Device& d, VkDeviceSize bytes) : device(d) {
    VkBufferCreateInfo bi{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
    bi.size = bytes;
    bi.usage = VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT;
    vk_check(vkCreateBuffer(d.handle(), &bi, nullptr, &buffer), "vkCreateBuffer (staging)");
    VkMemoryRequirements req;
    vkGetBufferMemoryRequirements(d.handle(), buffer, &req);
    VkPhysicalDeviceMemoryProperties mem;
    vkGetPhysicalDeviceMemoryProperties(d.physical(), &mem);
    uint32_t type = find_memory_type(mem, req.memoryTypeBits,
                                     VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT |
                                         VK_MEMORY_PROPERTY_HOST_COHERENT_BIT);
    check(type != UINT32_MAX, "Vulkan: no host-visible memory for staging");
    VkMemoryAllocateInfo ai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
    ai.allocationSize = req.size;
    ai.memoryTypeIndex = type;
    vk_check(vkAllocateMemory(d.handle(), &ai, nullptr, &memory), "vkAllocateMemory (staging)");
    vk_check(vkBindBufferMemory(d.handle(), buffer, memory, 0), "vkBindBufferMemory");
    vk_check(vkMapMemory(d.handle(), memory, 0, VK_WHOLE_SIZE, 0, &mapped), "vkMapMemory");
  }
  ~Staging() {
    vkDestroyBuffer(device.handle(), buffer, nullptr);
    vkFreeMemory(device.handle(), memory, nullptr);
  }
};

void copy_buffer(Device& d, VkBuffer src, VkDeviceSize src_off, VkBuffer dst,
                 VkDeviceSize dst_off, VkDeviceSize bytes) {
  VkCommandBufferAllocateInfo ai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  ai.commandPool = d.command_pool();
  ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  ai.commandBufferCount = 1;
  VkCommandBuffer cmd;
  vk_check(vkAllocateCommandBuffers(d.handle(), &ai, &cmd), "vkAllocateCommandBuffers");
  VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  vkBeginCommandBuffer(cmd, &bi);
  VkBufferCopy region{src_off, dst_off, bytes};
  vkCmdCopyBuffer(cmd, src, dst, 1, &region);
  VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  mb.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
  mb.dstAccessMask = VK_ACCESS_HOST_READ_BIT | VK_ACCESS_SHADER_READ_BIT;
  vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT,
                       VK_PIPELINE_STAGE_HOST_BIT | VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 1, &mb,
                       0, nullptr, 0, nullptr);
  vk_check(vkEndCommandBuffer(cmd), "vkEndCommandBuffer");
  d.submit_and_wait(cmd);
  vkFreeCommandBuffers(d.handle(), d.command_pool(), 1, &cmd);
}

}  // namespace

// ---- Buffer ----

Buffer::~Buffer() { release(); }
Buffer::Buffer(Buffer&& o) noexcept
    : block_(o.block_), offset_(o.offset_), size_(o.size_), owner_(o.owner_) {
  o.block_ = nullptr;
}
Buffer& Buffer::operator=(Buffer&& o) noexcept {
  if (this != &o) {
    release();
    block_ = o.block_;
    offset_ = o.offset_;
    size_ = o.size_;
    owner_ = o.owner_;
    o.block_ = nullptr;
  }
  return *this;
}
void Buffer::release() {
  if (block_ && owner_) block_->owner->free(block_, offset_, size_);
  block_ = nullptr;
}
Buffer Buffer::view(size_t offset, size_t bytes) const {
  check(block_ && offset + bytes <= size_, "Buffer::view: range outside the buffer");
  check(offset % Device::get().limits().minStorageBufferOffsetAlignment == 0,
        "Buffer::view: offset " + std::to_string(offset) + " is not aligned for storage buffers");
  Buffer v;
  v.block_ = block_;
  v.offset_ = offset_ + offset;
  v.size_ = bytes;
  v.owner_ = false;
  return v;
}

VkBuffer Buffer::handle() const { return block_ ? block_->buffer : VK_NULL_HANDLE; }

void Buffer::upload(const void* src, size_t bytes, size_t dst_offset) {
  check(block_ && dst_offset + bytes <= size_, "Buffer::upload: " + std::to_string(bytes) +
                                                   " bytes at offset " + std::to_string(dst_offset) +
                                                   " exceed the buffer's " + std::to_string(size_));
  if (bytes == 0) return;
  if (block_->mapped) {
    std::memcpy(static_cast<char*>(block_->mapped) + offset_ + dst_offset, src, bytes);
    return;
  }
  Device& d = Device::get();
  Staging staging(d, bytes);
  std::memcpy(staging.mapped, src, bytes);
  copy_buffer(d, staging.buffer, 0, block_->buffer, offset_ + dst_offset, bytes);
}

void Buffer::download(void* dst, size_t bytes, size_t src_offset) const {
  check(block_ && src_offset + bytes <= size_,
        "Buffer::download: " + std::to_string(bytes) + " bytes at offset " +
            std::to_string(src_offset) + " exceed the buffer's " + std::to_string(size_));
  if (bytes == 0) return;
  if (block_->mapped) {
    std::memcpy(dst, static_cast<const char*>(block_->mapped) + offset_ + src_offset, bytes);
    return;
  }
  Device& d = Device::get();
  Staging staging(d, bytes);
  copy_buffer(d, block_->buffer, offset_ + src_offset, staging.buffer, 0, bytes);
  std::memcpy(dst, staging.mapped, bytes);
}

void Buffer::fill_zero() {
  std::vector<char> zeros(size_, 0);
  upload(zeros.data(), zeros.size());
}

// ---- Allocator ----

Allocator::Allocator(Device& device) : device_(device) {
  VkPhysicalDeviceMemoryProperties mem;
  vkGetPhysicalDeviceMemoryProperties(device.physical(), &mem);
  // Probe which memory types a storage buffer may use.
  VkBufferCreateInfo bi{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  bi.size = 256;
  bi.usage = kUsage;
  VkBuffer probe;
  vk_check(vkCreateBuffer(device.handle(), &bi, nullptr, &probe), "vkCreateBuffer");
  VkMemoryRequirements req;
  vkGetBufferMemoryRequirements(device.handle(), probe, &req);
  vkDestroyBuffer(device.handle(), probe, nullptr);

  uint32_t local = find_memory_type(mem, req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
  check(local != UINT32_MAX, "Vulkan: no device-local memory type for storage buffers");
  memory_type_ = local;
  // Map directly only where the host-visible device-local type lives on the largest
  // device-local heap: on discrete GPUs the small BAR window would run out.
  uint32_t mapped = find_memory_type(mem, req.memoryTypeBits,
                                     VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT |
                                         VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT |
                                         VK_MEMORY_PROPERTY_HOST_COHERENT_BIT);
  VkDeviceSize largest = 0;
  for (uint32_t h = 0; h < mem.memoryHeapCount; ++h)
    if (mem.memoryHeaps[h].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT)
      largest = std::max(largest, mem.memoryHeaps[h].size);
  if (mapped != UINT32_MAX && mem.memoryHeaps[mem.memoryTypes[mapped].heapIndex].size >= largest) {
    memory_type_ = mapped;
    host_mapped_ = true;
  }
  heap_ = mem.memoryTypes[memory_type_].heapIndex;
  const auto& info = device.info();
  block_bytes_ = std::min<VkDeviceSize>({kBlockBytes, info.max_allocation_bytes,
                                         info.max_storage_buffer_range});
  alignment_ = std::max<VkDeviceSize>({16, device.limits().minStorageBufferOffsetAlignment,
                                       req.alignment});
}

Allocator::~Allocator() {
  for (auto& b : blocks_) {
    vkDestroyBuffer(device_.handle(), b->buffer, nullptr);
    vkFreeMemory(device_.handle(), b->memory, nullptr);
  }
}

Block* Allocator::new_block(VkDeviceSize bytes, bool dedicated) {
  const auto& info = device_.info();
  check(bytes <= info.max_allocation_bytes,
        "Vulkan: a " + mib(bytes) + " buffer exceeds the device's maxMemoryAllocationSize (" +
            mib(info.max_allocation_bytes) + ")");
  auto block = std::make_unique<Block>();
  block->owner = this;
  block->size = bytes;
  VkBufferCreateInfo bi{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  bi.size = bytes;
  bi.usage = kUsage;
  vk_check(vkCreateBuffer(device_.handle(), &bi, nullptr, &block->buffer), "vkCreateBuffer");
  VkMemoryRequirements req;
  vkGetBufferMemoryRequirements(device_.handle(), block->buffer, &req);
  VkMemoryAllocateInfo ai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
  ai.allocationSize = req.size;
  ai.memoryTypeIndex = memory_type_;
  VkResult r = vkAllocateMemory(device_.handle(), &ai, nullptr, &block->memory);
  if (r == VK_ERROR_OUT_OF_DEVICE_MEMORY || r == VK_ERROR_OUT_OF_HOST_MEMORY) {
    vkDestroyBuffer(device_.handle(), block->buffer, nullptr);
    fail("Vulkan: out of device memory allocating " + mib(bytes) + " (heap " +
         std::to_string(heap_) + " holds " + mib(info.heaps[heap_].bytes) + ")");
  }
  vk_check(r, "vkAllocateMemory");
  vk_check(vkBindBufferMemory(device_.handle(), block->buffer, block->memory, 0),
           "vkBindBufferMemory");
  if (host_mapped_)
    vk_check(vkMapMemory(device_.handle(), block->memory, 0, VK_WHOLE_SIZE, 0, &block->mapped),
             "vkMapMemory");
  if (!dedicated) block->free_ranges[0] = bytes;
  blocks_.push_back(std::move(block));
  return blocks_.back().get();
}

Buffer Allocator::allocate(size_t bytes) {
  const VkDeviceSize size = align_up(std::max<size_t>(bytes, 4), alignment_);
  Buffer buf;
  buf.size_ = bytes;
  if (size > block_bytes_) {  // a large tensor gets a block of its own
    buf.block_ = new_block(size, true);
    buf.offset_ = 0;
    return buf;
  }
  for (auto& block : blocks_) {
    for (auto it = block->free_ranges.begin(); it != block->free_ranges.end(); ++it) {
      if (it->second < size) continue;
      buf.block_ = block.get();
      buf.offset_ = it->first;
      VkDeviceSize rest = it->second - size, at = it->first + size;
      block->free_ranges.erase(it);
      if (rest) block->free_ranges[at] = rest;
      return buf;
    }
  }
  Block* block = new_block(block_bytes_, false);
  buf.block_ = block;
  buf.offset_ = 0;
  block->free_ranges.clear();
  if (block_bytes_ > size) block->free_ranges[size] = block_bytes_ - size;
  return buf;
}

void Allocator::free(Block* block, VkDeviceSize offset, VkDeviceSize bytes) {
  if (block->free_ranges.empty() && offset == 0 && align_up(bytes, alignment_) >= block->size &&
      block->size > block_bytes_) {
    // A dedicated block goes back to the driver at once.
    auto it = std::find_if(blocks_.begin(), blocks_.end(),
                           [&](const auto& b) { return b.get() == block; });
    vkDestroyBuffer(device_.handle(), block->buffer, nullptr);
    vkFreeMemory(device_.handle(), block->memory, nullptr);
    blocks_.erase(it);
    return;
  }
  VkDeviceSize size = align_up(std::max<VkDeviceSize>(bytes, 4), alignment_);
  auto& ranges = block->free_ranges;
  auto it = ranges.emplace(offset, size).first;
  auto next = std::next(it);
  if (next != ranges.end() && it->first + it->second == next->first) {
    it->second += next->second;
    ranges.erase(next);
  }
  if (it != ranges.begin()) {
    auto prev = std::prev(it);
    if (prev->first + prev->second == it->first) {
      prev->second += it->second;
      ranges.erase(it);
    }
  }
}

}  // namespace casg::vk
