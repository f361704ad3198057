#pragma once
// Device: the Vulkan instance, the chosen physical device, one compute queue, and the caches
// that hang off it (memory blocks, pipelines). One Device serves the whole process.
//
// Choice: discrete > integrated > virtual > CPU (lavapipe); CASG_DEVICE=<index|name substring>
// overrides. CASG_VALIDATE=1 enables VK_LAYER_KHRONOS_validation and turns every validation
// error into a casg::Error at the next submit.
#include <vulkan/vulkan.h>

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "runtime/memory.hpp"

namespace casg::vk {

class Kernel;

struct MemoryHeapInfo {
  uint64_t bytes;
  bool device_local;
};

struct DeviceInfo {
  uint32_t index;
  std::string name;
  std::string type;  // "discrete", "integrated", "virtual", "cpu", "other"
  uint32_t api_version;
  uint32_t driver_version;  // vendor-encoded
  std::string uuid;         // deviceUUID, 32 hex digits
  uint32_t shared_memory_bytes;
  uint32_t subgroup_size;               // the default lanes per subgroup
  uint32_t subgroup_min, subgroup_max;  // the sizes a compute shader may get (min = max if fixed)
  bool subgroup_ops;  // basic, arithmetic and shuffle operations in compute shaders
  // VK_EXT_subgroup_size_control for compute: a pipeline can require its subgroup size and full
  // subgroups (the extension's subgroupSizeControl and computeFullSubgroups features).
  bool subgroup_size_control;
  bool fp16, int8;
  uint64_t max_allocation_bytes;
  uint64_t max_storage_buffer_range;
  uint32_t max_workgroup_invocations;
  std::vector<MemoryHeapInfo> heaps;
  MemoryPath memory_path;  // how buffers reach the host (CASG_VK_MEMORY counts)
};

// What a texel binding (BindingAccess::texels) sees of its buffer: 16-byte texels of four
// 32-bit words, read as uvec4 (GLSL usamplerBuffer; uintBitsToFloat recovers floats).
constexpr VkFormat kTexelFormat = VK_FORMAT_R32G32B32A32_UINT;
constexpr VkDeviceSize kTexelBytes = 16;

std::vector<DeviceInfo> list_devices();  // every Vulkan device, in enumeration order

class Device {
 public:
  // The process-wide device, created on first use and announced once on stderr.
  static Device& get();
  // The device get() will make, by list_devices() index, chosen by a program (the C API) rather
  // than CASG_DEVICE, which it overrides. Before the device exists it only records the choice
  // (an index out of range fails here); afterwards it checks that the index is the one in
  // use, and fails naming both otherwise. Not synchronised with a get() running at the same time.
  static void use(uint32_t index);
  ~Device();
  Device(const Device&) = delete;
  Device& operator=(const Device&) = delete;

  const DeviceInfo& info() const { return info_; }
  VkDevice handle() const { return device_; }
  VkPhysicalDevice physical() const { return physical_; }
  VkQueue queue() const { return queue_; }
  uint32_t queue_family() const { return queue_family_; }
  VkCommandPool command_pool() const { return command_pool_; }
  const VkPhysicalDeviceLimits& limits() const { return limits_; }
  // Why a kernel cannot read b as texels (kTexelFormat) on this device: not whole
  // texels, off minTexelBufferOffsetAlignment, or over maxTexelBufferElements; null if it can.
  const char* texel_problem(const Buffer& b) const;
  bool timestamps_supported() const { return timestamps_; }
  // The lanes of every subgroup kernel: its workgroup is exactly one subgroup of this many
  // invocations (specialization constant 0 and local_size_x_id = 0 of those shaders). Throws a
  // casg::Error on a device that lacks the subgroup operations they use, or whose subgroup size
  // varies without a way to fix it.
  uint32_t subgroup_lanes() const;

  // Storage buffers for kernels; host-visible staging buffers (MemoryPath::staging only).
  Allocator& allocator() { return *allocator_; }
  Allocator& staging_allocator() { return *staging_; }
  MemoryPath memory_path() const { return info_.memory_path; }
  // Pipelines are created once per (kernel name, specialization constants) and kept.
  Kernel& kernel(const std::string& name, const std::vector<uint32_t>& spec = {});
  size_t kernel_count() const { return kernels_.size(); }

  // Throws if the validation layer reported an error since the last call.
  void check_validation();
  // Submit one command buffer and block until it completes.
  void submit_and_wait(VkCommandBuffer cmd);

 private:
  Device();
  VkInstance instance_ = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
  VkPhysicalDevice physical_ = VK_NULL_HANDLE;
  VkDevice device_ = VK_NULL_HANDLE;
  VkQueue queue_ = VK_NULL_HANDLE;
  uint32_t queue_family_ = 0;
  VkCommandPool command_pool_ = VK_NULL_HANDLE;
  VkFence fence_ = VK_NULL_HANDLE;
  VkPhysicalDeviceLimits limits_{};
  bool timestamps_ = false;
  DeviceInfo info_;
  std::unique_ptr<Allocator> allocator_, staging_;
  std::map<std::pair<std::string, std::vector<uint32_t>>, std::unique_ptr<Kernel>> kernels_;
};

}  // namespace casg::vk
