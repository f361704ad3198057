// -t/--threads: the CPU backend's pool size, on every command that computes on the CPU.
#include <string>

#include "apps/casg/commands.hpp"
#include "apps/casg/option_range.hpp"
#include "kernels/parallel.hpp"

namespace casg::cli {

void add_threads_option(CLI::App& cmd) {
  // Applied while the command line is parsed, before the command starts the pool.
  cmd.add_option_function<int>(
         "-t,--threads", [](const int& n) { set_cpu_threads(n, "--threads"); },
         "CPU threads of the CPU backend, the caller's included: at most " +
             std::to_string(kThreadsPerCpu) + " per usable CPU (over CASG_THREADS)")
      ->check(in_range(1, max_cpu_threads()))
      ->default_str("CASG_THREADS, else the usable CPUs");
}

}  // namespace casg::cli
