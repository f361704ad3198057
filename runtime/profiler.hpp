#pragma once
// Per-kernel totals over the whole process. With CASG_PROFILE=1 every submitted sequence adds
// its timestamps here and the table is printed on stderr at exit.
#include <string>
#include <vector>

#include "runtime/sequence.hpp"

namespace casg::vk {

struct KernelStats {
  std::string kernel;
  size_t calls = 0;
  double microseconds = 0;
  Work work;
};

bool profiling_enabled();                              // CASG_PROFILE=1
void profile_add(const std::vector<DispatchTiming>& timings);
std::vector<KernelStats> profile_stats();              // sorted by total time, largest first
std::string format_profile(const std::vector<KernelStats>& stats);

}  // namespace casg::vk
