// casg bench ...: benchmarks, each against its baseline in the same run.
#include <cstdio>
#include <string>

#include "apps/casg/commands.hpp"
#include "apps/casg/option_range.hpp"
#include "bench/bench.hpp"
#include "bench/kernel_cases.hpp"
#include "io/json_report.hpp"
#include "io/run_files.hpp"

namespace casg::cli {

void add_bench_command(CLI::App& app) {
  auto* bench = app.add_subcommand("bench", "Benchmarks (Vulkan against the CPU reference)");
  bench->require_subcommand(1);

  auto* kernels = bench->add_subcommand("kernels", "Time every kernel on Vulkan and on the CPU");
  static std::string json_path, filter;
  static int reps = 10, rounds = 3;
  kernels->add_option("--json", json_path, "Also write the results as a JSON array");
  kernels->add_option("--filter", filter, "Only kernels whose name contains this");
  kernels->add_option("--reps", reps, "Dispatches per submission")->check(in_range(1, 100000));
  kernels->add_option("--rounds", rounds, "Submissions; the best is kept")
      ->check(in_range(1, 1000));
  kernels->callback([] {
    io::check_run_files({}, {json_path});  // before the timing, not after it
    std::vector<bench::Case> cases;
    for (auto& c : bench::kernel_cases())
      if (filter.empty() || c.name.find(filter) != std::string::npos) cases.push_back(c);
    const auto results = bench::run_cases(cases, reps, rounds);
    std::fputs(bench::format_table(results).c_str(), stdout);
    if (!json_path.empty()) io::write_json_report(json_path, bench::to_json(results));
  });
  add_bench_audio_command(*bench);
  add_bench_motion_command(*bench);
  add_bench_generate_command(*bench);
  add_bench_wavlm_command(*bench);
  add_bench_train_command(*bench);
  add_bench_eval_command(*bench);
  for (CLI::App* sub : bench->get_subcommands({})) add_threads_option(*sub);
}

}  // namespace casg::cli
