#include "runtime/memory.hpp"

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <iterator>
#include <map>

#include "core/error.hpp"
#include "runtime/device.hpp"
#include "runtime/vk_check.hpp"

namespace casg::vk {

struct Block {
  VkDeviceMemory memory = VK_NULL_HANDLE;
  VkBuffer buffer = VK_NULL_HANDLE;
  VkDeviceSize size = 0;
  void* mapped = nullptr;
  std::map<VkDeviceSize, VkDeviceSize> free_ranges;  // offset -> size, coalesced
};

namespace {

constexpr VkDeviceSize kBlockBytes = 64ull << 20;
constexpr VkDeviceSize kStagingBlockBytes = 16ull << 20;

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

}  // namespace

bool staging_forced() {
  const char* v = std::getenv("CASG_VK_MEMORY");
  if (!v || !*v || std::strcmp(v, "auto") == 0) return false;
  if (std::strcmp(v, "staging") == 0) return true;
  fail(std::string("CASG_VK_MEMORY=") + v + ": expected auto or staging");
}

// ---- Range, Buffer ----

Range::~Range() {
  if (allocator) allocator->free(block, offset, size);
}

VkBuffer Buffer::handle() const { return range_ ? range_->block->buffer : VK_NULL_HANDLE; }
bool Buffer::mapped() const { return range_ && range_->block->mapped; }
char* Buffer::host() const { return static_cast<char*>(range_->block->mapped) + offset_; }

Buffer Buffer::view(size_t offset, size_t bytes) const {
  check(range_ && offset + bytes <= size_, "Buffer::view: range outside the buffer");
  check(offset % Device::get().limits().minStorageBufferOffsetAlignment == 0, [&] {
    return "Buffer::view: offset " + std::to_string(offset) + " is not aligned for storage buffers";
  });
  Buffer v = *this;
  v.offset_ = offset_ + offset;
  v.size_ = bytes;
  return v;
}

void Buffer::upload(const void* src, size_t bytes, size_t dst_offset) const {
  check(range_ && dst_offset + bytes <= size_, [&] {
    return "Buffer::upload: " + std::to_string(bytes) + " bytes at offset " +
           std::to_string(dst_offset) + " exceed the buffer's " + std::to_string(size_);
  });
  check(mapped(), "Buffer::upload: the buffer is not host-mapped (copy through a Sequence)");
  if (bytes) std::memcpy(host() + dst_offset, src, bytes);
}

void Buffer::download(void* dst, size_t bytes, size_t src_offset) const {
  check(range_ && src_offset + bytes <= size_, [&] {
    return "Buffer::download: " + std::to_string(bytes) + " bytes at offset " +
           std::to_string(src_offset) + " exceed the buffer's " + std::to_string(size_);
  });
  check(mapped(), "Buffer::download: the buffer is not host-mapped (copy through a Sequence)");
  if (bytes) std::memcpy(dst, host() + src_offset, bytes);
}

// ---- Allocator ----

Allocator::Allocator(Device& device, Purpose purpose, MemoryPath path) : device_(device) {
  usage_ = VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT;
  // Any storage buffer may also be read as texels (a weight a kernel reads with texelFetch).
  if (purpose == Purpose::storage)
    usage_ |= VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT;
  VkPhysicalDeviceMemoryProperties mem;
  vkGetPhysicalDeviceMemoryProperties(device.physical(), &mem);
  // Probe which memory types such a buffer may use.
  VkBufferCreateInfo bi{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  bi.size = 256;
  bi.usage = usage_;
  VkBuffer probe;
  vk_check(vkCreateBuffer(device.handle(), &bi, nullptr, &probe), "vkCreateBuffer");
  VkMemoryRequirements req;
  vkGetBufferMemoryRequirements(device.handle(), probe, &req);
  vkDestroyBuffer(device.handle(), probe, nullptr);

  constexpr VkMemoryPropertyFlags kHost =
      VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
  if (purpose == Purpose::staging) {
    // Cached memory where there is some: downloads read it back on the CPU.
    memory_type_ =
        find_memory_type(mem, req.memoryTypeBits, kHost | VK_MEMORY_PROPERTY_HOST_CACHED_BIT);
    if (memory_type_ == UINT32_MAX) memory_type_ = find_memory_type(mem, req.memoryTypeBits, kHost);
    check(memory_type_ != UINT32_MAX, "Vulkan: no host-visible memory for staging");
    host_mapped_ = true;
  } else {
    memory_type_ = find_memory_type(mem, req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
    check(memory_type_ != UINT32_MAX, "Vulkan: no device-local memory type for storage buffers");
    if (path == MemoryPath::mapped) {
      const uint32_t mapped =
          find_memory_type(mem, req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT | kHost);
      check(mapped != UINT32_MAX, "Vulkan: no host-visible device-local memory to map");
      memory_type_ = mapped;
      host_mapped_ = true;
    }
  }
  heap_ = mem.memoryTypes[memory_type_].heapIndex;
  const auto& info = device.info();
  block_bytes_ =
      std::min<VkDeviceSize>({purpose == Purpose::staging ? kStagingBlockBytes : kBlockBytes,
                              info.max_allocation_bytes, info.max_storage_buffer_range});
  alignment_ =
      std::max<VkDeviceSize>({16, device.limits().minStorageBufferOffsetAlignment, req.alignment});
}

MemoryPath choose_memory_path(VkPhysicalDevice physical) {
  if (staging_forced()) return MemoryPath::staging;
  VkPhysicalDeviceMemoryProperties mem;
  vkGetPhysicalDeviceMemoryProperties(physical, &mem);
  // Map directly only where a host-visible device-local type lives on the largest device-local
  // heap: on discrete GPUs the small BAR window would run out.
  VkDeviceSize largest = 0;
  for (uint32_t h = 0; h < mem.memoryHeapCount; ++h)
    if (mem.memoryHeaps[h].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT)
      largest = std::max(largest, mem.memoryHeaps[h].size);
  constexpr VkMemoryPropertyFlags kMappable = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT |
                                              VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT |
                                              VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
  for (uint32_t i = 0; i < mem.memoryTypeCount; ++i)
    if ((mem.memoryTypes[i].propertyFlags & kMappable) == kMappable &&
        mem.memoryHeaps[mem.memoryTypes[i].heapIndex].size >= largest)
      return MemoryPath::mapped;
  return MemoryPath::staging;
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
  block->size = bytes;
  VkBufferCreateInfo bi{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  bi.size = bytes;
  bi.usage = usage_;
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
  auto range = std::make_shared<Range>();
  auto place = [&](Block* block, VkDeviceSize offset) {
    range->block = block;
    range->offset = offset;
    range->size = bytes;
    range->allocator = this;  // set last: a range that was never placed frees nothing
    Buffer buf;
    buf.range_ = std::move(range);
    buf.offset_ = offset;
    buf.size_ = bytes;
    return buf;
  };
  if (size > block_bytes_) return place(new_block(size, true), 0);  // a large tensor: its own block
  for (auto& block : blocks_) {
    for (auto it = block->free_ranges.begin(); it != block->free_ranges.end(); ++it) {
      if (it->second < size) continue;
      const VkDeviceSize offset = it->first, rest = it->second - size;
      block->free_ranges.erase(it);
      if (rest) block->free_ranges[offset + size] = rest;
      return place(block.get(), offset);
    }
  }
  Block* block = new_block(block_bytes_, false);
  block->free_ranges.clear();
  if (block_bytes_ > size) block->free_ranges[size] = block_bytes_ - size;
  return place(block, 0);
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
