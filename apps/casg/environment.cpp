// The CASG_* environment variables, for the footer of `casg --help`.
// tests/runtime/cli_help_test.cpp scans the sources for every "CASG_..." name they read and holds
// it against this table and README.md's.
#include <algorithm>

#include "apps/casg/commands.hpp"

namespace casg::cli {

const std::vector<EnvironmentVariable>& environment_variables() {
  static const std::vector<EnvironmentVariable> table = {
      {"CASG_DEVICE", "<index|name>",
       "the Vulkan device (default: discrete > integrated > virtual > CPU)"},
      {"CASG_THREADS", "<n>", "CPU backend threads (default: the usable CPUs; -t/--threads wins)"},
      {"CASG_PROFILE", "0|1|<trace.json>",
       "a per-kernel GPU time table on stderr at exit; a path adds a Chrome trace"},
      {"CASG_VALIDATE", "0|1", "the Khronos validation layer; any error fails"},
      {"CASG_VK_MEMORY", "auto|staging",
       "staging: device-local memory with staging copies on any device"},
      {"CASG_GEMM", "register|tiled",
       "the GEMM kernel family (default: the tuning cache, else by device type)"},
      {"CASG_TUNE", "0|1",
       "1: without a tuning cache, time the kernel variants at first use and write one (casg "
       "tune)"},
      {"CASG_POISON_EMPTY", "0|1", "uninitialised tensors start as NaN (the tests set it)"},
      {"CASG_TIMING", "0|1", "per-phase wall times of each generation on stderr"},
      {"CASG_MAX_INPUT_BYTES", "<bytes>", "the largest file read whole (default 2 GiB)"},
  };
  return table;
}

std::string environment_help() {
  std::string s = "Environment:\n";
  for (const EnvironmentVariable& v : environment_variables()) {
    std::string name = std::string("  ") + v.name + "=" + v.values;
    name.resize(std::max<size_t>(name.size() + 2, 34), ' ');
    s += name + v.effect + "\n";
  }
  // core/env.hpp's rule, for every switch above.
  return s +
         "A 0|1 switch is off when unset, empty or 0 and on at 1; any other value is an error.\n";
}

}  // namespace casg::cli
