#include "bench/bench.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>

namespace casg::bench {
namespace {

double now_us() {
  using namespace std::chrono;
  return duration<double, std::micro>(steady_clock::now().time_since_epoch()).count();
}

Result make_result(const Case& c, const char* backend, double us) {
  return {c.name, c.shape, backend, us, c.flops / (us * 1e3), c.bytes / (us * 1e3)};
}

// A result's GB/s as a fraction of the copy case's on the same backend; 0 without one.
double of_copy(const std::vector<Result>& results, const Result& r) {
  for (const Result& c : results)
    if (c.name == "copy" && c.backend == r.backend && c.gbps > 0) return r.gbps / c.gbps;
  return 0;
}

}  // namespace

std::vector<Result> run_cases(const std::vector<Case>& cases, int reps, int rounds) {
  std::vector<Result> out;
  for (const Case& c : cases) {
    {
      Context gpu = Context::vulkan();
      auto op = c.setup(gpu);
      vk::Sequence seq;
      gpu.record_into(&seq);
      for (int r = 0; r < reps; ++r) op();
      gpu.record_into(nullptr);
      seq.submit();  // warm-up: first-run costs (JIT, page faults) stay out of the figure
      double best = 1e30;
      for (int i = 0; i < rounds; ++i) {
        const double t0 = now_us();
        seq.submit();
        best = std::min(best, now_us() - t0);
      }
      out.push_back(make_result(c, "vulkan", best / reps));
      if (c.variant) out.back().variant = c.variant(gpu);
    }
    if (c.cpu) {
      Context cpu = Context::cpu();
      auto op = c.setup(cpu);
      op();
      double best = 1e30;
      for (int i = 0; i < rounds; ++i) {
        const double t0 = now_us();
        for (int r = 0; r < reps; ++r) op();
        best = std::min(best, now_us() - t0);
      }
      out.push_back(make_result(c, "cpu", best / reps));
    }
  }
  return out;
}

std::string format_table(const std::vector<Result>& results) {
  std::string s;
  char line[256];
  std::snprintf(line, sizeof line, "%-12s %-22s %-7s %12s %10s %9s %8s  %s\n", "kernel", "shape",
                "backend", "us", "GFLOP/s", "GB/s", "of copy", "variant");
  s += line;
  for (const auto& r : results) {
    const double f = of_copy(results, r);
    char frac[16] = "-";
    if (f > 0) std::snprintf(frac, sizeof frac, "%.0f%%", 100 * f);
    std::snprintf(line, sizeof line, "%-12s %-22s %-7s %12.1f %10.2f %9.2f %8s  %s\n",
                  r.name.c_str(), r.shape.c_str(), r.backend.c_str(), r.us, r.gflops, r.gbps, frac,
                  r.variant.c_str());
    s += line;
  }
  return s;
}

nlohmann::json to_json(const std::vector<Result>& results) {
  nlohmann::json arr = nlohmann::json::array();
  for (const auto& r : results)
    arr.push_back({{"name", r.name},
                   {"shape", r.shape},
                   {"backend", r.backend},
                   {"us", r.us},
                   {"gflops", r.gflops},
                   {"gbps", r.gbps},
                   {"of_copy", of_copy(results, r)},
                   {"variant", r.variant}});
  return arr;
}

}  // namespace casg::bench
