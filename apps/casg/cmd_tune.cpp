// casg tune: times every kernel variant on this device and writes the winners to the tuning
// cache that later processes read (kernels/tuner.hpp).
#include <cstdio>
#include <map>

#include "apps/casg/commands.hpp"
#include "apps/casg/option_range.hpp"
#include "core/error.hpp"
#include "kernels/tuner.hpp"

namespace casg::cli {

void add_tune_command(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "tune", "Time the kernel variants on the Vulkan device; cache the fastest for later runs");
  auto options = std::make_shared<TuneOptions>();
  auto print_only = std::make_shared<bool>(false);
  cmd->add_option("--rounds", options->rounds, "Submissions per variant; the best is kept")
      ->check(in_range(1, 1000));
  cmd->add_option("--gemm-reps", options->gemm_reps, "GEMMs per submission")
      ->check(in_range(1, 1000));
  cmd->add_option("--gemv-reps", options->gemv_reps, "GEMVs per submission")
      ->check(in_range(1, 1000));
  cmd->add_flag("--dry-run", *print_only, "Print the timings and winners, write no cache");
  cmd->callback([options, print_only] {
    Context ctx = Context::vulkan();
    const vk::DeviceInfo& info = ctx.device().info();
    std::printf("tuning %s [%s], key %s\n", info.name.c_str(), info.type.c_str(),
                tuning_key(info).c_str());
    const TuningResult r = tune(ctx, *options);
    // Each op's trials, the winner marked: the fastest per product.
    std::map<std::string, double> best;
    for (const TuningTrial& t : r.trials)
      if (!best.count(t.op) || t.us < best[t.op]) best[t.op] = t.us;
    std::printf("%-14s %-16s %-24s %12s %12s\n", "op", "shape", "variant", "us", "first us");
    for (const TuningTrial& t : r.trials)
      std::printf("%-14s %-16s %-24s %12.1f %12.0f%s\n", t.op.c_str(), t.shape.c_str(),
                  t.variant.c_str(), t.us, t.first_us, t.us == best[t.op] ? "  <- chosen" : "");
    if (*print_only) return;
    const auto path = tuning_cache_path(info);
    check(path.has_value(),
          "casg tune: neither XDG_CACHE_HOME nor HOME is set: where would the cache go?");
    write_tuning(*path, info, r);
    std::printf("wrote %s\n", path->c_str());
  });
}

}  // namespace casg::cli
