// casg bench motion: reading the 69 s ZEGGS sample (file read + BVH parse) and encoding it to
// features (FK + root + 2-axis + velocities), best of N runs, on the CPU.
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "apps/casg/commands.hpp"
#include "apps/casg/option_range.hpp"
#include "bench/timing.hpp"
#include "core/error.hpp"
#include "io/json_report.hpp"
#include "io/run_files.hpp"
#include "motion/bvh.hpp"
#include "motion/features.hpp"

namespace casg::cli {

using bench::best_seconds;

void add_bench_motion_command(CLI::App& bench) {
  auto* cmd =
      bench.add_subcommand("motion", "Read + encode a BVH (default: the bundled ZEGGS sample)");
  static std::string json_path, bvh = "data/zeggs/067_Speech_2_x_1_0.bvh";
  static int rounds = 5;
  cmd->add_option("--bvh", bvh, "BVH to time")->capture_default_str();
  cmd->add_option("--json", json_path, "Also write the results as a JSON array");
  cmd->add_option("--rounds", rounds, "Runs per step; the best is kept")
      ->check(in_range(1, 1000))
      ->capture_default_str();
  cmd->callback([] {
    io::check_run_files({bvh}, {json_path});  // before the timing, not after it
    check(std::filesystem::exists(bvh),
          bvh + ": cannot open (run from the repository root or pass --bvh)");
    motion::Motion m;
    motion::FeatureClip clip;
    const double t_read = best_seconds(rounds, [&] { m = motion::read_bvh(bvh); });
    const double t_encode = best_seconds(rounds, [&] { clip = motion::encode_features(m); });
    const double t_both =
        best_seconds(rounds, [&] { clip = motion::encode_features(motion::read_bvh(bvh)); });
    std::printf("%-28s %7s %7s %9s %9s %9s %9s\n", "case (cpu, 1 thread)", "frames", "dims",
                "read ms", "encode ms", "total ms", "x rt");
    std::printf("%-28s %7d %7d %9.2f %9.2f %9.2f %9.0f\n",
                std::filesystem::path(bvh).filename().c_str(), m.frames, clip.layout.dims,
                t_read * 1e3, t_encode * 1e3, t_both * 1e3, m.duration() / t_both);
    const nlohmann::json results =
        nlohmann::json::array({{{"name", "motion_read_encode"},
                                {"device", "cpu"},
                                {"bvh", bvh},
                                {"frames", m.frames},
                                {"joints", m.skeleton.size()},
                                {"dims", clip.layout.dims},
                                {"motion_seconds", m.duration()},
                                {"read_seconds", t_read},
                                {"encode_seconds", t_encode},
                                {"seconds", t_both},
                                {"realtime_factor", m.duration() / t_both},
                                {"rounds", rounds}}});
    if (!json_path.empty()) io::write_json_report(json_path, results, 1);
  });
}

}  // namespace casg::cli
