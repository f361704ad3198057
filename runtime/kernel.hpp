#pragma once
// Kernel: one compute pipeline = an embedded shader variant + specialization constants.
// Its buffers are bindings 0..N-1 of set 0, storage buffers or uniform texel buffers (N, each
// one's kind, and which the shader declares readonly or writeonly, read from the SPIR-V); its
// shape parameters travel as push constants
// (at most 128 bytes, the minimum every device offers).
#include <vulkan/vulkan.h>

#include <cstdint>
#include <string>
#include <vector>

#include "runtime/spirv.hpp"

namespace casg::vk {

class Device;

class Kernel {
 public:
  Kernel(Device& device, std::string name, std::vector<uint32_t> spec);
  ~Kernel();
  Kernel(const Kernel&) = delete;
  Kernel& operator=(const Kernel&) = delete;

  const std::string& name() const { return name_; }
  uint32_t binding_count() const { return bindings_; }
  // What the shader declares of binding b (b < binding_count()); Sequence checks each
  // argument's in / out / inout against it.
  const BindingAccess& access(uint32_t b) const { return access_[b]; }
  uint32_t push_constant_bytes() const { return push_bytes_; }
  VkPipeline pipeline() const { return pipeline_; }
  VkPipelineLayout layout() const { return layout_; }
  VkDescriptorSetLayout set_layout() const { return set_layout_; }

 private:
  Device& device_;
  std::string name_;
  uint32_t bindings_ = 0, push_bytes_ = 0;
  std::vector<BindingAccess> access_;
  VkShaderModule module_ = VK_NULL_HANDLE;
  VkDescriptorSetLayout set_layout_ = VK_NULL_HANDLE;
  VkPipelineLayout layout_ = VK_NULL_HANDLE;
  VkPipeline pipeline_ = VK_NULL_HANDLE;
};

}  // namespace casg::vk
