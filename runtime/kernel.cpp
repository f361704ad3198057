#include "runtime/kernel.hpp"

#include "core/error.hpp"
#include "runtime/device.hpp"
#include "runtime/shader_registry.hpp"
#include "runtime/spirv.hpp"
#include "runtime/vk_check.hpp"

namespace casg::vk {
Kernel::Kernel(Device& device, std::string name, std::vector<uint32_t> spec)
    : device_(device), name_(std::move(name)) {
  const EmbeddedShader& shader = find_shader(name_);
  const ShaderInterface interface = reflect(shader.words, shader.word_count);
  access_ = interface.bindings;
  bindings_ = static_cast<uint32_t>(access_.size());
  push_bytes_ = 128;
  VkDevice dev = device.handle();

  VkShaderModuleCreateInfo mi{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
  mi.codeSize = shader.word_count * 4;
  mi.pCode = shader.words;
  vk_check(vkCreateShaderModule(dev, &mi, nullptr, &module_), "vkCreateShaderModule");

  std::vector<VkDescriptorSetLayoutBinding> bindings(bindings_);
  for (uint32_t b = 0; b < bindings_; ++b)
    bindings[b] = {b,
                   access_[b].texels ? VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER
                                     : VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,
                   1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr};
  VkDescriptorSetLayoutCreateInfo li{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
  li.bindingCount = bindings_;
  li.pBindings = bindings.data();
  vk_check(vkCreateDescriptorSetLayout(dev, &li, nullptr, &set_layout_),
           "vkCreateDescriptorSetLayout");

  VkPushConstantRange range{VK_SHADER_STAGE_COMPUTE_BIT, 0, push_bytes_};
  VkPipelineLayoutCreateInfo pli{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
  pli.setLayoutCount = 1;
  pli.pSetLayouts = &set_layout_;
  pli.pushConstantRangeCount = 1;
  pli.pPushConstantRanges = &range;
  vk_check(vkCreatePipelineLayout(dev, &pli, nullptr, &layout_), "vkCreatePipelineLayout");

  std::vector<VkSpecializationMapEntry> entries(spec.size());
  for (uint32_t i = 0; i < spec.size(); ++i) entries[i] = {i, i * 4, 4};
  VkSpecializationInfo si{static_cast<uint32_t>(entries.size()), entries.data(), spec.size() * 4,
                          spec.data()};
  VkComputePipelineCreateInfo ci{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
  ci.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO};
  ci.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
  ci.stage.module = module_;
  ci.stage.pName = "main";
  ci.stage.pSpecializationInfo = spec.empty() ? nullptr : &si;
  // Every subgroup shader is written as one workgroup = one subgroup of SG lanes (constant 0,
  // local_size_x_id = 0). Devices whose subgroup size varies (Intel 8 to 32, AMD 32 or 64) may
  // otherwise compile it for another size, or split the workgroup: require SG, in full subgroups.
  VkPipelineShaderStageRequiredSubgroupSizeCreateInfoEXT required{
      VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_REQUIRED_SUBGROUP_SIZE_CREATE_INFO_EXT};
  if (interface.subgroups) {
    const uint32_t lanes = device.subgroup_lanes();
    check(!spec.empty() && spec[0] == lanes, [&] {
      return name_ + ": a subgroup kernel's constant 0 must be the device's " +
             std::to_string(lanes) + " lanes, got " +
             (spec.empty() ? std::string("none") : std::to_string(spec[0]));
    });
    if (device.info().subgroup_size_control) {
      required.requiredSubgroupSize = lanes;
      ci.stage.pNext = &required;
      ci.stage.flags = VK_PIPELINE_SHADER_STAGE_CREATE_REQUIRE_FULL_SUBGROUPS_BIT_EXT;
    }
  }
  ci.layout = layout_;
  vk_check(vkCreateComputePipelines(dev, VK_NULL_HANDLE, 1, &ci, nullptr, &pipeline_),
           ("vkCreateComputePipelines (" + name_ + ")").c_str());
}

Kernel::~Kernel() {
  VkDevice dev = device_.handle();
  vkDestroyPipeline(dev, pipeline_, nullptr);
  vkDestroyPipelineLayout(dev, layout_, nullptr);
  vkDestroyDescriptorSetLayout(dev, set_layout_, nullptr);
  vkDestroyShaderModule(dev, module_, nullptr);
}

}  // namespace casg::vk
