// casg eval sem: the SEM alone on a cache's windows: reconstruction error against the window's
// mean pose, and codebook use (eval/sem_quality.hpp).
#include <cstdio>
#include <string>

#include <nlohmann/json.hpp>

#include "apps/casg/commands.hpp"
#include "apps/casg/option_range.hpp"
#include "eval/joints.hpp"
#include "eval/sem_quality.hpp"
#include "io/json_report.hpp"
#include "io/run_files.hpp"
#include "model/session.hpp"

namespace casg::cli {

void add_eval_sem_command(CLI::App& eval) {
  auto* cmd = eval.add_subcommand(
      "sem", "The SEM alone on a cache's windows: reconstruction error and codebook use");
  add_threads_option(*cmd);
  static std::string model_dir, cache_dir, part = "validation", joints, unit = "cm", device = "cpu",
                                           json_out;
  cmd->add_option("-m,--model", model_dir, "Model directory")->required();
  cmd->add_option("--cache", cache_dir,
                  "Cache from `casg data prepare` (its skeleton and features the model's)")
      ->required();
  cmd->add_option("--part", part, "validation (default) | train: which windows")
      ->check(CLI::IsMember({"validation", "train"}));
  cmd->add_option("--joints", joints,
                  "Comma-separated joint names to score (default: the upper body)")
      ->check(name_list());
  cmd->add_option("--unit", unit, "Length unit of the model's skeleton: cm (default), m or mm");
  cmd->add_option("--device", device, "cpu | vulkan")->check(CLI::IsMember({"cpu", "vulkan"}));
  cmd->add_option("--json", json_out, "Also write the numbers as JSON");
  cmd->callback([] {
    io::check_run_files({model_dir, cache_dir}, {json_out});
    const model::CasgModel m = model::load_model(model_dir);
    const train::Cache cache = train::load_cache(cache_dir);
    const std::vector<int> js =
        eval::find_joints(m.skeleton, eval::parse_joint_list(joints), model_dir + "/skeleton.bvh");
    Context ctx = model::make_context(device);
    const eval::SemQuality q =
        eval::sem_quality(ctx, m, cache, part == "validation", js, unit_to_cm(unit));
    std::printf("SEM alone, %d %s windows of %d frames, %zu joints:\n", q.windows, part.c_str(),
                m.config.sem_window, js.size());
    std::printf("  reconstruction error  %.2f cm   (every frame the window's mean pose: %.2f cm)\n",
                q.error_cm, q.mean_pose_error_cm);
    std::printf("  codes used            %d of %d (%d dead), perplexity %.2f\n", q.codes_used,
                q.codes, q.codes - q.codes_used, q.perplexity);
    std::printf("  codes per window      %d, neighbours differing %.0f%%\n", q.codes_per_window,
                100 * q.code_changes);
    if (q.same_word_pairs > 0)
      std::printf(
          "  same words, same code %.0f%% of positions over %d pairs (different words: %.0f%%, %d "
          "pairs)\n",
          100 * q.same_word_agreement, q.same_word_pairs, 100 * q.other_agreement, q.other_pairs);
    else
      std::printf("  same words, same code no two windows share their words%s\n",
                  cache.text_dim == 0 ? " (the cache has no text)" : "");
    if (!json_out.empty()) {
      const nlohmann::json j = {{"model", model_dir},
                                {"cache", cache_dir},
                                {"part", part},
                                {"windows", q.windows},
                                {"window_frames", m.config.sem_window},
                                {"error_cm", q.error_cm},
                                {"mean_pose_error_cm", q.mean_pose_error_cm},
                                {"codes_used", q.codes_used},
                                {"codes", q.codes},
                                {"dead_codes", q.codes - q.codes_used},
                                {"perplexity", q.perplexity},
                                {"codes_per_window", q.codes_per_window},
                                {"code_changes", q.code_changes},
                                {"same_word_pairs", q.same_word_pairs},
                                {"same_word_agreement", q.same_word_agreement},
                                {"other_pairs", q.other_pairs},
                                {"other_agreement", q.other_agreement}};
      io::write_json_report(json_out, j);
    }
  });
}

}  // namespace casg::cli
