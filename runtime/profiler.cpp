#include "runtime/profiler.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <mutex>

namespace casg::vk {
namespace {

struct Registry {
  std::mutex mutex;
  std::map<std::string, KernelStats> stats;
  ~Registry() {  // the table is printed once, when the process exits
    if (profiling_enabled() && !stats.empty())
      std::fputs(format_profile(profile_stats()).c_str(), stderr);
  }
};

Registry& registry() {
  static Registry r;
  return r;
}

}  // namespace

bool profiling_enabled() {
  static const bool on = [] {
    const char* v = std::getenv("CASG_PROFILE");
    return v && *v && std::strcmp(v, "0") != 0;
  }();
  return on;
}

void profile_add(const std::vector<DispatchTiming>& timings) {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  for (const auto& t : timings) {
    KernelStats& s = r.stats[t.kernel];
    s.kernel = t.kernel;
    s.calls += 1;
    s.microseconds += t.microseconds;
    s.work.flops += t.work.flops;
    s.work.bytes += t.work.bytes;
  }
}

std::vector<KernelStats> profile_stats() {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  std::vector<KernelStats> out;
  for (const auto& [name, s] : r.stats) out.push_back(s);
  std::sort(out.begin(), out.end(),
            [](const KernelStats& a, const KernelStats& b) { return a.microseconds > b.microseconds; });
  return out;
}

std::string format_profile(const std::vector<KernelStats>& stats) {
  std::string out = "casg profile (GPU timestamps)\n";
  char line[256];
  std::snprintf(line, sizeof line, "%-28s %8s %12s %10s %9s %8s\n", "kernel", "calls", "total us",
                "mean us", "GFLOP/s", "GB/s");
  out += line;
  for (const auto& s : stats) {
    const double seconds = s.microseconds * 1e-6;
    std::snprintf(line, sizeof line, "%-28s %8zu %12.1f %10.2f %9.2f %8.2f\n", s.kernel.c_str(),
                  s.calls, s.microseconds, s.microseconds / std::max<size_t>(s.calls, 1),
                  seconds > 0 ? s.work.flops / seconds * 1e-9 : 0.0,
                  seconds > 0 ? s.work.bytes / seconds * 1e-9 : 0.0);
    out += line;
  }
  return out;
}

}  // namespace casg::vk
