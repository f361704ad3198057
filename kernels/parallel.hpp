#pragma once
// The CPU backend's threads: parallel_for(n, f) runs f(0) .. f(n-1), each exactly once, on the
// calling thread and a pool of helper threads (the CLI's -t/--threads, else CASG_THREADS, else
// the CPUs the process may run on, in all). Parts are handed out one at a time and the call returns
// when all are done, without waiting for helpers that never got a core: on a loaded machine it
// degrades to the caller doing the work alone, where a fork-join barrier (OpenMP, Eigen's own
// threading) waits for every thread to be scheduled and stalls. Results are deterministic when each
// part's result does not depend on which thread runs it (every caller here partitions by shape and
// thread count only). When parts throw, every part still runs and the first exception reaches
// the caller, with one thread as with many.
#include <cstdint>
#include <functional>
#include <string>

namespace casg {

// Threads beyond a few per CPU only contend for the same cores, and a count typed by mistake (-t
// 1000) would reserve a stack each: the pool takes at most kThreadsPerCpu per usable CPU.
constexpr int kThreadsPerCpu = 4;
int max_cpu_threads();  // kThreadsPerCpu x the CPUs this process may run on

// Threads a parallel_for may use, the caller's included (>= 1). The first call starts the pool.
int cpu_threads();

// The pool's size, over CASG_THREADS (the CLI's -t/--threads); `source` names the setting in
// errors. Fails outside 1..max_cpu_threads(), or once the pool is running (its size is fixed).
// Starting the pool fails, naming the setting and the count, when the system cannot create
// its threads (an address-space limit, a process limit): never a pool that waits for threads
// that do not exist.
void set_cpu_threads(int n, const std::string& source = "--threads");
// `processes` processes share this machine's CPUs (MPI ranks): without --threads or
// CASG_THREADS, the pool takes its share of the usable CPUs (at least 1). Before any work.
void share_cpus(int processes);

void parallel_for(int64_t n, const std::function<void(int64_t)>& f);

// Elements per block of parallel_blocks: large enough that handing a block out costs nothing
// next to it, small enough to share a few hundred thousand elements.
constexpr int64_t kParallelBlock = 1 << 15;

// f(begin, end) over [0, n) cut into blocks of `block` elements (the last one shorter), as a
// parallel_for: the blocks depend on n alone, not on the thread count.
void parallel_blocks(int64_t n, const std::function<void(int64_t, int64_t)>& f,
                     int64_t block = kParallelBlock);

}  // namespace casg
