#include "kernels/parallel.hpp"

#include <sched.h>
#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <string>
#include <system_error>
#include <thread>
#include <utility>
#include <vector>

#include "core/env.hpp"
#include "core/error.hpp"

namespace casg {
namespace {

// The one rule for the pool's size: -t/--threads (set_cpu_threads) wins over CASG_THREADS, which
// wins over the CPUs this process may run on. Both settings are held to 1..max_cpu_threads().
int requested_threads = 0;              // set_cpu_threads's, 0: none
std::string requested_source;           // the setting it came from ("--threads 8")
int sharing_processes = 1;              // share_cpus's
std::atomic<bool> pool_started{false};  // the pool's size is fixed once it exists

// The CPUs this process may run on (taskset, container cpusets, an MPI launcher's binding), not
// all the machine's.
int usable_cpus() {
  cpu_set_t set;
  const int usable = sched_getaffinity(0, sizeof(set), &set) == 0
                         ? CPU_COUNT(&set)
                         : int(std::thread::hardware_concurrency());
  return std::max(1, usable);
}

int checked_threads(long long n, const std::string& source) {
  const int most = max_cpu_threads();
  check(n >= 1 && n <= most, source + ": expected a thread count from 1 to " +
                                 std::to_string(most) + " (" + std::to_string(kThreadsPerCpu) +
                                 " per usable CPU)");
  return int(n);
}

// The pool's size and the setting that gave it (empty: the CPU count, no setting).
std::pair<int, std::string> configured_threads() {
  if (requested_threads > 0) return {requested_threads, requested_source};
  if (const long long n = env_integer("CASG_THREADS", 1, max_cpu_threads(), 0); n > 0)
    return {int(n), "CASG_THREADS=" + std::to_string(n)};
  // Shared with the processes share_cpus names.
  return {std::max(1, usable_cpus() / sharing_processes), ""};
}

// Set while a thread runs a part: a parallel_for inside a part runs serially.
thread_local bool in_part = false;

// One job at a time; a second caller (another thread, or a part) runs its loop alone.
class Pool {
 public:
  // `source` names the setting the count came from, in the error when a thread cannot start.
  Pool(int threads, const std::string& source) {
    try {
      for (int i = 1; i < threads; ++i) helpers_.emplace_back([this] { serve(); });
    } catch (const std::system_error& e) {
      // The helpers already started are stopped (a vector of joinable threads must not be
      // destroyed); the caller gets the error, not a pool short of its threads.
      const size_t started = helpers_.size();
      stop();
      fail((source.empty() ? std::string("the CPU thread pool") : source) + ": cannot start " +
           std::to_string(threads) + " threads (" + std::to_string(started + 1) +
           " started: " + e.what() + "); give fewer with -t/--threads or CASG_THREADS");
    }
  }
  ~Pool() { stop(); }

  int threads() const { return int(helpers_.size()) + 1; }

  void run(int64_t n, const std::function<void(int64_t)>& f) {
    if (n <= 1 || helpers_.empty() || in_part || !busy_.try_lock()) return run_alone(n, f);
    std::lock_guard<std::mutex> own(busy_, std::adopt_lock);
    {
      std::lock_guard<std::mutex> lk(m_);
      fn_ = &f;
      n_ = n;
      next_ = 0;
      done_ = 0;
      open_ = true;
      error_ = nullptr;
      ++generation_;
    }
    wake_.notify_all();
    work();
    // Only parts a helper has started are left; a helper still asleep takes none.
    while (done_.load(std::memory_order_acquire) < n) std::this_thread::yield();
    std::unique_lock<std::mutex> lk(m_);
    open_ = false;
    left_.wait(lk, [&] { return active_ == 0; });  // f and the counters outlive every helper's use
    if (error_) std::rethrow_exception(error_);
  }

 private:
  void stop() {
    {
      std::lock_guard<std::mutex> lk(m_);
      stop_ = true;
    }
    wake_.notify_all();
    for (std::thread& t : helpers_) t.join();
    helpers_.clear();
  }

  // As a pooled run behaves: every part runs, then the first exception reaches the caller.
  static void run_alone(int64_t n, const std::function<void(int64_t)>& f) {
    std::exception_ptr first;
    for (int64_t i = 0; i < n; ++i) {
      try {
        f(i);
      } catch (...) {
        if (!first) first = std::current_exception();
      }
    }
    if (first) std::rethrow_exception(first);
  }

  void work() {
    in_part = true;
    for (int64_t i; (i = next_.fetch_add(1, std::memory_order_relaxed)) < n_;) {
      try {
        (*fn_)(i);
      } catch (...) {  // the first one reaches the caller, after every part has run
        std::lock_guard<std::mutex> lk(m_);
        if (!error_) error_ = std::current_exception();
      }
      done_.fetch_add(1, std::memory_order_release);
    }
    in_part = false;
  }

  void serve() {
    uint64_t seen = 0;
    std::unique_lock<std::mutex> lk(m_);
    for (;;) {
      wake_.wait(lk, [&] { return stop_ || (open_ && generation_ != seen); });
      if (stop_) return;
      seen = generation_;
      ++active_;
      lk.unlock();
      work();
      lk.lock();
      if (--active_ == 0) left_.notify_one();
    }
  }

  std::vector<std::thread> helpers_;
  std::mutex busy_;  // held by the caller of the running job
  std::mutex m_;     // guards the job's fields below, but the atomics
  std::condition_variable wake_, left_;
  const std::function<void(int64_t)>* fn_ = nullptr;
  int64_t n_ = 0;
  std::atomic<int64_t> next_{0}, done_{0};
  uint64_t generation_ = 0;
  std::exception_ptr error_;
  bool open_ = false, stop_ = false;
  int active_ = 0;
};

Pool& pool() {
  static Pool p = [] {
    const auto [threads, source] = configured_threads();
    return Pool(threads, source);
  }();
  pool_started = true;
  return p;
}

}  // namespace

int max_cpu_threads() { return kThreadsPerCpu * usable_cpus(); }

int cpu_threads() { return pool().threads(); }

void set_cpu_threads(int n, const std::string& source) {
  const int threads = checked_threads(n, source);  // a bad count is named as such, always
  check(!pool_started,
        source + ": the CPU thread pool is already running; set its size before any work");
  requested_threads = threads;
  requested_source = source + " " + std::to_string(n);
}

void share_cpus(int processes) {
  check(!pool_started, "share_cpus: the CPU thread pool is already running");
  sharing_processes = std::max(1, processes);
}

void parallel_for(int64_t n, const std::function<void(int64_t)>& f) { pool().run(n, f); }

void parallel_blocks(int64_t n, const std::function<void(int64_t, int64_t)>& f, int64_t block) {
  if (n <= 0) return;
  parallel_for((n + block - 1) / block,
               [&](int64_t i) { f(i * block, std::min(n, (i + 1) * block)); });
}

}  // namespace casg
