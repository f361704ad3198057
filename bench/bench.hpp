#pragma once
// Benchmark harness: every case runs on the chosen Vulkan device and on the CPU reference in
// the same process, so their ratio holds on a noisy machine.
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "kernels/context.hpp"

namespace casg::bench {

struct Result {
  std::string name, shape, backend;  // backend: "vulkan" or "cpu"
  double us = 0, gflops = 0, gbps = 0;
  std::string variant;  // the kernel variant that ran (Vulkan), or empty
};

struct Case {
  std::string name, shape;
  double flops = 0, bytes = 0;
  // Builds inputs on a context and returns the op to time (recorded or run once per call).
  std::function<std::function<void()>(Context&)> setup;
  bool cpu = true;  // also time the CPU reference
  // The variant the case runs on a Vulkan context (kernels/variants.hpp), if it has variants.
  std::function<std::string(Context&)> variant;
};

// Vulkan: `reps` copies recorded into one sequence, submitted (best of `rounds`) and divided;
// CPU: best of `rounds` over `reps` calls each.
std::vector<Result> run_cases(const std::vector<Case>& cases, int reps, int rounds);

// The table and the JSON give each result's GB/s as a fraction of the copy case's on the same
// backend ("of copy", of_copy), when the run includes it.
std::string format_table(const std::vector<Result>& results);
nlohmann::json to_json(const std::vector<Result>& results);

}  // namespace casg::bench
