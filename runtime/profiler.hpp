#pragma once
// GPU timestamps per dispatch, over the whole process. CASG_PROFILE=1: every submitted sequence
// adds its timestamps here and a table per kernel is printed on stderr at exit.
// CASG_PROFILE=<path>.json: the same table, and a Chrome trace-event file written there at exit
// (one complete event per dispatch, fill and copy: kernel, sequence, GPU start and duration,
// declared FLOPs and bytes), which Perfetto and chrome://tracing open.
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

bool profiling_enabled();         // CASG_PROFILE=1 or a trace path; anything else but 0 fails
const std::string& trace_path();  // CASG_PROFILE when it names a .json file, else empty
void profile_add(const std::vector<DispatchTiming>& timings);
std::vector<KernelStats> profile_stats();  // sorted by total time, largest first
std::string format_profile(const std::vector<KernelStats>& stats);
// The trace of every timing added so far, as Chrome trace-event JSON.
std::string trace_json();

}  // namespace casg::vk
