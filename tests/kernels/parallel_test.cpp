// The CPU backend's thread pool: every part runs exactly once, nesting and concurrent callers
// fall back to serial loops, an exception in a part reaches the caller after the rest ran, and
// its size is capped.
#include <gtest/gtest.h>
#include <sched.h>

#include <atomic>
#include <stdexcept>
#include <thread>
#include <vector>

#include "core/error.hpp"
#include "kernels/parallel.hpp"

using namespace casg;

TEST(Parallel, EveryPartRunsOnce) {
  for (int64_t n : {0, 1, 2, 3, 17, 1000}) {
    std::vector<std::atomic<int>> hits(static_cast<size_t>(n));
    parallel_for(n, [&](int64_t i) { hits[size_t(i)].fetch_add(1); });
    for (int64_t i = 0; i < n; ++i)
      EXPECT_EQ(hits[size_t(i)].load(), 1) << "n " << n << " part " << i;
  }
  EXPECT_GE(cpu_threads(), 1);
}

TEST(Parallel, BlocksCoverTheRangeAndDependOnItsLengthOnly) {
  for (int64_t n : {1, 5, 64, 65, 1000}) {
    std::vector<std::atomic<int>> hits(static_cast<size_t>(n));
    std::atomic<int64_t> blocks{0};
    parallel_blocks(
        n,
        [&](int64_t b, int64_t e) {
          EXPECT_EQ(b % 64, 0);
          EXPECT_LE(e - b, 64);
          blocks.fetch_add(1);
          for (int64_t i = b; i < e; ++i) hits[size_t(i)].fetch_add(1);
        },
        64);
    EXPECT_EQ(blocks.load(), (n + 63) / 64);
    for (int64_t i = 0; i < n; ++i) EXPECT_EQ(hits[size_t(i)].load(), 1);
  }
}

TEST(Parallel, NestedAndConcurrentCallsComplete) {
  std::atomic<int64_t> sum{0};
  auto nested = [&] {
    parallel_for(8,
                 [&](int64_t i) { parallel_for(8, [&](int64_t j) { sum.fetch_add(i * 8 + j); }); });
  };
  std::thread other(nested);
  nested();
  other.join();
  EXPECT_EQ(sum.load(), 2 * (63 * 64 / 2));
}

TEST(Parallel, AnExceptionReachesTheCallerAfterEveryPart) {
  std::atomic<int> ran{0};
  EXPECT_THROW(parallel_for(100,
                            [&](int64_t i) {
                              ran.fetch_add(1);
                              if (i == 3) throw std::runtime_error("part 3");
                            }),
               std::runtime_error);
  EXPECT_EQ(ran.load(), 100);
  // The pool still works afterwards.
  std::atomic<int> again{0};
  parallel_for(10, [&](int64_t) { again.fetch_add(1); });
  EXPECT_EQ(again.load(), 10);
}

// The pool's size is capped at a few threads per CPU this process may run on (a count typed by
// mistake used to reserve a stack per thread, and a pool whose threads could not all start
// waited for them forever: tests/cli/hostile_runtime_test.cpp runs that case).
TEST(Parallel, ThreadCountsBeyondAFewPerCpuAreRefused) {
  cpu_set_t set;
  ASSERT_EQ(sched_getaffinity(0, sizeof(set), &set), 0);
  const int most = kThreadsPerCpu * CPU_COUNT(&set);
  EXPECT_EQ(max_cpu_threads(), most);
  for (int n : {0, -1, most + 1, 1 << 30}) {
    try {
      set_cpu_threads(n, "--threads");
      ADD_FAILURE() << n << " threads accepted";
    } catch (const Error& e) {
      EXPECT_EQ(std::string(e.what()), "--threads: expected a thread count from 1 to " +
                                           std::to_string(most) + " (4 per usable CPU)");
    }
  }
  EXPECT_LE(cpu_threads(), most);
}
