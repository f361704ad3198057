#include "runtime/device.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <optional>

#include "core/env.hpp"
#include "core/error.hpp"
#include "runtime/kernel.hpp"
#include "runtime/memory.hpp"
#include "runtime/vk_check.hpp"

namespace casg::vk {
namespace {

std::mutex g_validation_mutex;
std::vector<std::string> g_validation_errors;

// Device::use: the index a program chose through an API (casg.h), and the device once made.
std::mutex g_choice_mutex;
std::optional<uint32_t> g_choice;
const Device* g_created = nullptr;

VKAPI_ATTR VkBool32 VKAPI_CALL on_validation_message(
    VkDebugUtilsMessageSeverityFlagBitsEXT severity, VkDebugUtilsMessageTypeFlagsEXT,
    const VkDebugUtilsMessengerCallbackDataEXT* data, void*) {
  if (severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT) {
    std::fprintf(stderr, "casg: validation error: %s\n", data->pMessage);
    std::lock_guard<std::mutex> lock(g_validation_mutex);
    g_validation_errors.emplace_back(data->pMessage);
  }
  return VK_FALSE;
}

bool layer_available(const char* name) {
  uint32_t count = 0;
  vkEnumerateInstanceLayerProperties(&count, nullptr);
  std::vector<VkLayerProperties> layers(count);
  vkEnumerateInstanceLayerProperties(&count, layers.data());
  return std::any_of(layers.begin(), layers.end(), [&](const VkLayerProperties& l) {
    return std::strcmp(l.layerName, name) == 0;
  });
}

VkInstance create_instance(bool validate) {
  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "casg";
  app.apiVersion = VK_API_VERSION_1_1;
  std::vector<const char*> layers, extensions;
  if (validate) {
    const char* layer = "VK_LAYER_KHRONOS_validation";
    check(layer_available(layer),
          "CASG_VALIDATE=1 but VK_LAYER_KHRONOS_validation is not installed "
          "(apt-get install vulkan-validationlayers)");
    layers.push_back(layer);
    extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
  }
  VkInstanceCreateInfo ci{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  ci.pApplicationInfo = &app;
  ci.enabledLayerCount = static_cast<uint32_t>(layers.size());
  ci.ppEnabledLayerNames = layers.data();
  ci.enabledExtensionCount = static_cast<uint32_t>(extensions.size());
  ci.ppEnabledExtensionNames = extensions.data();
  VkInstance instance = VK_NULL_HANDLE;
  VkResult r = vkCreateInstance(&ci, nullptr, &instance);
  if (r == VK_ERROR_INCOMPATIBLE_DRIVER)
    fail("no Vulkan driver found (install mesa-vulkan-drivers for the lavapipe CPU device)");
  vk_check(r, "vkCreateInstance");
  return instance;
}

std::vector<VkPhysicalDevice> physical_devices(VkInstance instance) {
  uint32_t count = 0;
  vk_check(vkEnumeratePhysicalDevices(instance, &count, nullptr), "vkEnumeratePhysicalDevices");
  std::vector<VkPhysicalDevice> devices(count);
  vk_check(vkEnumeratePhysicalDevices(instance, &count, devices.data()),
           "vkEnumeratePhysicalDevices");
  return devices;
}

const char* type_name(VkPhysicalDeviceType t) {
  switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU:
      return "discrete";
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU:
      return "integrated";
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU:
      return "virtual";
    case VK_PHYSICAL_DEVICE_TYPE_CPU:
      return "cpu";
    default:
      return "other";
  }
}

int type_rank(VkPhysicalDeviceType t) {  // higher is preferred
  switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU:
      return 4;
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU:
      return 3;
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU:
      return 2;
    case VK_PHYSICAL_DEVICE_TYPE_CPU:
      return 1;
    default:
      return 0;
  }
}

bool has_extension(VkPhysicalDevice pd, const char* name) {
  uint32_t count = 0;
  vkEnumerateDeviceExtensionProperties(pd, nullptr, &count, nullptr);
  std::vector<VkExtensionProperties> exts(count);
  vkEnumerateDeviceExtensionProperties(pd, nullptr, &count, exts.data());
  return std::any_of(exts.begin(), exts.end(), [&](const VkExtensionProperties& e) {
    return std::strcmp(e.extensionName, name) == 0;
  });
}

// The instance asks for Vulkan 1.1, so subgroup size control (core in 1.3) is reached through
// its extension, which 1.3 drivers keep advertising; its structs may only be chained when listed.
DeviceInfo describe(VkPhysicalDevice pd, uint32_t index) {
  const bool size_ext = has_extension(pd, VK_EXT_SUBGROUP_SIZE_CONTROL_EXTENSION_NAME);
  VkPhysicalDeviceSubgroupSizeControlPropertiesEXT size_props{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_SIZE_CONTROL_PROPERTIES_EXT};
  VkPhysicalDeviceSubgroupProperties subgroup{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_PROPERTIES};
  VkPhysicalDeviceMaintenance3Properties maint3{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_MAINTENANCE_3_PROPERTIES};
  VkPhysicalDeviceIDProperties ids{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_ID_PROPERTIES};
  subgroup.pNext = &maint3;
  maint3.pNext = &ids;
  if (size_ext) ids.pNext = &size_props;
  VkPhysicalDeviceProperties2 props{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
  props.pNext = &subgroup;
  vkGetPhysicalDeviceProperties2(pd, &props);
  VkPhysicalDeviceSubgroupSizeControlFeaturesEXT size_features{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_SIZE_CONTROL_FEATURES_EXT};
  VkPhysicalDeviceShaderFloat16Int8Features f16i8{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_FLOAT16_INT8_FEATURES};
  if (size_ext) f16i8.pNext = &size_features;
  VkPhysicalDeviceFeatures2 features{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2};
  features.pNext = &f16i8;
  vkGetPhysicalDeviceFeatures2(pd, &features);
  VkPhysicalDeviceMemoryProperties mem;
  vkGetPhysicalDeviceMemoryProperties(pd, &mem);

  const VkPhysicalDeviceLimits& l = props.properties.limits;
  DeviceInfo info;
  info.index = index;
  info.name = props.properties.deviceName;
  info.type = type_name(props.properties.deviceType);
  info.api_version = props.properties.apiVersion;
  info.driver_version = props.properties.driverVersion;
  static const char* hex = "0123456789abcdef";
  for (uint8_t byte : ids.deviceUUID) {
    info.uuid += hex[byte >> 4];
    info.uuid += hex[byte & 15];
  }
  info.shared_memory_bytes = l.maxComputeSharedMemorySize;
  info.subgroup_size = subgroup.subgroupSize;
  info.subgroup_min = size_ext ? size_props.minSubgroupSize : subgroup.subgroupSize;
  info.subgroup_max = size_ext ? size_props.maxSubgroupSize : subgroup.subgroupSize;
  constexpr VkSubgroupFeatureFlags kOps = VK_SUBGROUP_FEATURE_BASIC_BIT |
                                          VK_SUBGROUP_FEATURE_ARITHMETIC_BIT |
                                          VK_SUBGROUP_FEATURE_SHUFFLE_BIT;
  info.subgroup_ops = (subgroup.supportedStages & VK_SHADER_STAGE_COMPUTE_BIT) &&
                      (subgroup.supportedOperations & kOps) == kOps;
  info.subgroup_size_control =
      size_ext && size_features.subgroupSizeControl && size_features.computeFullSubgroups &&
      (size_props.requiredSubgroupSizeStages & VK_SHADER_STAGE_COMPUTE_BIT);
  info.fp16 = f16i8.shaderFloat16;
  info.int8 = f16i8.shaderInt8;
  info.max_allocation_bytes = maint3.maxMemoryAllocationSize;
  info.max_storage_buffer_range = l.maxStorageBufferRange;
  info.max_workgroup_invocations = l.maxComputeWorkGroupInvocations;
  for (uint32_t h = 0; h < mem.memoryHeapCount; ++h)
    info.heaps.push_back({mem.memoryHeaps[h].size,
                          (mem.memoryHeaps[h].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT) != 0});
  info.memory_path = choose_memory_path(pd);
  return info;
}

uint32_t compute_queue_family(VkPhysicalDevice pd) {
  uint32_t count = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(pd, &count, nullptr);
  std::vector<VkQueueFamilyProperties> families(count);
  vkGetPhysicalDeviceQueueFamilyProperties(pd, &count, families.data());
  for (uint32_t i = 0; i < count; ++i)
    if (families[i].queueFlags & VK_QUEUE_COMPUTE_BIT) return i;
  return UINT32_MAX;
}

// Device::use's index wins, then CASG_DEVICE (an index or a name substring); otherwise the best
// type, first found.
uint32_t choose_device(VkInstance instance, const std::vector<VkPhysicalDevice>& devices) {
  check(!devices.empty(), "no Vulkan device found (install mesa-vulkan-drivers for lavapipe)");
  std::optional<uint32_t> chosen;
  {
    std::lock_guard<std::mutex> lock(g_choice_mutex);
    chosen = g_choice;
  }
  if (chosen) {
    check(*chosen < devices.size(), "Vulkan device " + std::to_string(*chosen) +
                                        ": there are only " + std::to_string(devices.size()) +
                                        " Vulkan devices");
    return *chosen;
  }
  const char* want = std::getenv("CASG_DEVICE");
  if (want && *want) {
    char* end = nullptr;
    unsigned long idx = std::strtoul(want, &end, 10);
    if (*end == '\0') {
      check(idx < devices.size(), "CASG_DEVICE=" + std::string(want) + ": there are only " +
                                      std::to_string(devices.size()) + " Vulkan devices");
      return static_cast<uint32_t>(idx);
    }
    for (uint32_t i = 0; i < devices.size(); ++i) {
      VkPhysicalDeviceProperties p;
      vkGetPhysicalDeviceProperties(devices[i], &p);
      if (std::string(p.deviceName).find(want) != std::string::npos) return i;
    }
    fail("CASG_DEVICE=" + std::string(want) + ": no Vulkan device has that name");
  }
  uint32_t best = 0;
  int best_rank = -1;
  for (uint32_t i = 0; i < devices.size(); ++i) {
    VkPhysicalDeviceProperties p;
    vkGetPhysicalDeviceProperties(devices[i], &p);
    if (compute_queue_family(devices[i]) == UINT32_MAX) continue;
    if (type_rank(p.deviceType) > best_rank) {
      best_rank = type_rank(p.deviceType);
      best = i;
    }
  }
  check(best_rank >= 0, "no Vulkan device has a compute queue");
  return best;
}

}  // namespace

std::vector<DeviceInfo> list_devices() {
  VkInstance instance = create_instance(false);
  std::vector<DeviceInfo> out;
  auto devices = physical_devices(instance);
  for (uint32_t i = 0; i < devices.size(); ++i) out.push_back(describe(devices[i], i));
  vkDestroyInstance(instance, nullptr);
  return out;
}

Device& Device::get() {
  static std::unique_ptr<Device> device = [] {
    std::unique_ptr<Device> d(new Device());
    std::lock_guard<std::mutex> lock(g_choice_mutex);
    g_created = d.get();
    return d;
  }();
  return *device;
}

void Device::use(uint32_t index) {
  std::lock_guard<std::mutex> lock(g_choice_mutex);
  if (g_created) {
    check(g_created->info().index == index,
          "Vulkan device " + std::to_string(index) + ": this process already runs on device " +
              std::to_string(g_created->info().index) + " (" + g_created->info().name +
              "), and a process has one device");
    return;
  }
  // Checked now, so that a bad index is not left behind for the next get().
  const size_t count = list_devices().size();
  check(index < count, "Vulkan device " + std::to_string(index) + ": there are only " +
                           std::to_string(count) + " Vulkan devices");
  g_choice = index;
}

Device::Device() {
  const bool validate = env_flag("CASG_VALIDATE");
  instance_ = create_instance(validate);
  if (validate) {
    VkDebugUtilsMessengerCreateInfoEXT mi{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
    mi.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
    mi.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT |
                     VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                     VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
    mi.pfnUserCallback = on_validation_message;
    auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance_, "vkCreateDebugUtilsMessengerEXT"));
    check(create != nullptr, "CASG_VALIDATE=1: VK_EXT_debug_utils is not available");
    vk_check(create(instance_, &mi, nullptr, &messenger_), "vkCreateDebugUtilsMessengerEXT");
  }
  auto devices = physical_devices(instance_);
  const uint32_t index = choose_device(instance_, devices);
  physical_ = devices[index];
  info_ = describe(physical_, index);
  queue_family_ = compute_queue_family(physical_);
  check(queue_family_ != UINT32_MAX, "Vulkan device " + info_.name + " has no compute queue");

  VkPhysicalDeviceProperties props;
  vkGetPhysicalDeviceProperties(physical_, &props);
  limits_ = props.limits;
  uint32_t family_count = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(physical_, &family_count, nullptr);
  std::vector<VkQueueFamilyProperties> families(family_count);
  vkGetPhysicalDeviceQueueFamilyProperties(physical_, &family_count, families.data());
  timestamps_ = families[queue_family_].timestampValidBits > 0 && limits_.timestampPeriod > 0;

  const float priority = 1.0f;
  VkDeviceQueueCreateInfo qi{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
  qi.queueFamilyIndex = queue_family_;
  qi.queueCount = 1;
  qi.pQueuePriorities = &priority;
  VkDeviceCreateInfo di{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
  di.queueCreateInfoCount = 1;
  di.pQueueCreateInfos = &qi;
  // Subgroup kernels require their subgroup size (runtime/kernel.cpp) where the device can.
  VkPhysicalDeviceSubgroupSizeControlFeaturesEXT size_control{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_SIZE_CONTROL_FEATURES_EXT};
  const char* size_ext = VK_EXT_SUBGROUP_SIZE_CONTROL_EXTENSION_NAME;
  if (info_.subgroup_size_control) {
    size_control.subgroupSizeControl = VK_TRUE;
    size_control.computeFullSubgroups = VK_TRUE;
    di.pNext = &size_control;
    di.enabledExtensionCount = 1;
    di.ppEnabledExtensionNames = &size_ext;
  }
  vk_check(vkCreateDevice(physical_, &di, nullptr, &device_), "vkCreateDevice");
  vkGetDeviceQueue(device_, queue_family_, 0, &queue_);

  VkCommandPoolCreateInfo pi{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  pi.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  pi.queueFamilyIndex = queue_family_;
  vk_check(vkCreateCommandPool(device_, &pi, nullptr, &command_pool_), "vkCreateCommandPool");
  VkFenceCreateInfo fi{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  vk_check(vkCreateFence(device_, &fi, nullptr, &fence_), "vkCreateFence");

  allocator_ = std::make_unique<Allocator>(*this, Allocator::Purpose::storage, info_.memory_path);
  staging_ = std::make_unique<Allocator>(*this, Allocator::Purpose::staging, info_.memory_path);
  std::fprintf(stderr, "casg: Vulkan device %u: %s [%s]%s\n", info_.index, info_.name.c_str(),
               info_.type.c_str(),
               info_.memory_path == MemoryPath::staging ? ", staging memory" : "");
}

Device::~Device() {
  if (device_) vkDeviceWaitIdle(device_);
  kernels_.clear();
  allocator_.reset();
  staging_.reset();
  if (fence_) vkDestroyFence(device_, fence_, nullptr);
  if (command_pool_) vkDestroyCommandPool(device_, command_pool_, nullptr);
  if (device_) vkDestroyDevice(device_, nullptr);
  if (messenger_) {
    auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance_, "vkDestroyDebugUtilsMessengerEXT"));
    if (destroy) destroy(instance_, messenger_, nullptr);
  }
  if (instance_) vkDestroyInstance(instance_, nullptr);
}

uint32_t Device::subgroup_lanes() const {
  check(info_.subgroup_ops, "Vulkan device " + info_.name +
                                " lacks the subgroup operations casg's kernels use (basic, "
                                "arithmetic, shuffle in compute shaders)");
  // Without size control a shader may get any size in [min, max], and a workgroup of
  // subgroup_size lanes could be split into several subgroups.
  check(info_.subgroup_min == info_.subgroup_max || info_.subgroup_size_control,
        "Vulkan device " + info_.name + ": its subgroup size varies (" +
            std::to_string(info_.subgroup_min) + " to " + std::to_string(info_.subgroup_max) +
            ") and it cannot require one for compute shaders");
  // Any size works: the kernels loop over their rows SG lanes at a time and mask the tail.
  return info_.subgroup_size;
}

Kernel& Device::kernel(const std::string& name, const std::vector<uint32_t>& spec) {
  auto key = std::make_pair(name, spec);
  auto it = kernels_.find(key);
  if (it == kernels_.end())
    it = kernels_.emplace(key, std::make_unique<Kernel>(*this, name, spec)).first;
  return *it->second;
}

void Device::check_validation() {
  std::lock_guard<std::mutex> lock(g_validation_mutex);
  if (g_validation_errors.empty()) return;
  std::string first = g_validation_errors.front();
  size_t count = g_validation_errors.size();
  g_validation_errors.clear();
  fail("Vulkan validation: " + std::to_string(count) + " error(s), first: " + first);
}

void Device::submit_and_wait(VkCommandBuffer cmd) {
  VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  si.commandBufferCount = 1;
  si.pCommandBuffers = &cmd;
  vk_check(vkQueueSubmit(queue_, 1, &si, fence_), "vkQueueSubmit");
  vk_check(vkWaitForFences(device_, 1, &fence_, VK_TRUE, UINT64_MAX), "vkWaitForFences");
  vk_check(vkResetFences(device_, 1, &fence_), "vkResetFences");
  check_validation();
}

const char* Device::texel_problem(const Buffer& b) const {
  if (b.size() % kTexelBytes != 0) return "is not whole 16-byte texels";
  if (b.offset() % limits_.minTexelBufferOffsetAlignment != 0)
    return "starts off the device's texel buffer offset alignment";
  if (b.size() / kTexelBytes > limits_.maxTexelBufferElements)
    return "holds more texels than the device's maxTexelBufferElements";
  return nullptr;
}

}  // namespace casg::vk
