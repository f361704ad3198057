// casg devices: the CPU backend's thread count, and every Vulkan device with the limits that
// matter for compute.
#include <cstdio>

#include "apps/casg/commands.hpp"
#include "kernels/parallel.hpp"
#include "runtime/device.hpp"

namespace casg::cli {

void add_devices_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("devices", "List Vulkan devices and their compute limits");
  add_threads_option(*cmd);
  cmd->callback([] {
    // The CPU backend's pool too (its size follows -t/--threads, then CASG_THREADS), read
    // before anything is printed: a bad setting is then the only output.
    const int threads = cpu_threads();
    const auto devices = vk::list_devices();
    if (devices.empty()) std::printf("no Vulkan devices\n");
    for (const auto& d : devices) {
      std::printf("%u: %s [%s] Vulkan %u.%u\n", d.index, d.name.c_str(), d.type.c_str(),
                  VK_API_VERSION_MAJOR(d.api_version), VK_API_VERSION_MINOR(d.api_version));
      std::printf(
          "   shared memory %u KiB, subgroup %u (%u to %u%s), max workgroup %u invocations\n",
          d.shared_memory_bytes / 1024, d.subgroup_size, d.subgroup_min, d.subgroup_max,
          d.subgroup_size_control ? ", size control" : "", d.max_workgroup_invocations);
      std::printf("   fp16 %s, int8 %s, max allocation %llu MiB, max storage buffer %llu MiB\n",
                  d.fp16 ? "yes" : "no", d.int8 ? "yes" : "no",
                  static_cast<unsigned long long>(d.max_allocation_bytes >> 20),
                  static_cast<unsigned long long>(d.max_storage_buffer_range >> 20));
      std::printf("   memory: %s\n",
                  d.memory_path == vk::MemoryPath::mapped
                      ? "mapped (host-visible device-local)"
                      : "staging (device-local, copies through staging buffers)");
      for (size_t h = 0; h < d.heaps.size(); ++h)
        std::printf("   heap %zu: %llu MiB%s\n", h,
                    static_cast<unsigned long long>(d.heaps[h].bytes >> 20),
                    d.heaps[h].device_local ? " device-local" : "");
    }
    std::printf("cpu backend: %d threads\n", threads);
  });
}

}  // namespace casg::cli
