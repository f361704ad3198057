#pragma once
#include <vulkan/vulkan.h>

#include <string>

namespace casg::vk {

const char* result_name(VkResult r);
void vk_check(VkResult r, const char* what);  // throws casg::Error naming the call and result

}  // namespace casg::vk
