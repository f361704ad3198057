// casg bench train: one training iteration (batch assembly, forward, losses, backward, clipping,
// Adam, submitted and waited for) of stage 2 (generator; free-running or teacher-forced, the
// losses and optimiser of each recipe named) and stage 1 (SEM) on a synthetic in-memory cache of a
// preset's sizes, on Vulkan and on the CPU backend in one run. tools/bench_train_pytorch.py times
// the zeggs recipe's step (every loss term on).
#include <algorithm>
#include <cstdio>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "apps/casg/commands.hpp"
#include "apps/casg/option_range.hpp"
#include "bench/synthetic_skeleton.hpp"
#include "bench/timing.hpp"
#include "io/json_report.hpp"
#include "io/run_files.hpp"
#include "model/casg_model.hpp"
#include "model/session.hpp"
#include "train/trainer.hpp"

namespace casg::cli {

using bench::synthetic_skeleton;

namespace {

// Random clips of the model's feature widths; statistics mean 0, std 1 (the model's own).
train::Cache synthetic_cache(const model::ModelConfig& c, int clips, int64_t frames) {
  train::Cache k;
  k.fps = c.fps;
  k.joints = c.joints;
  k.Dp = c.pose_dims();
  k.Dpred = c.prediction_dims();
  k.F = c.n_mels + 1;
  k.in_stats.mean.assign(size_t(k.Dp), 0.0f);
  k.in_stats.std.assign(size_t(k.Dp), 1.0f);
  k.out_stats.mean.assign(size_t(k.Dpred), 0.0f);
  k.out_stats.std.assign(size_t(k.Dpred), 1.0f);
  std::mt19937 rng(3);
  std::normal_distribution<float> n(0.0f, 1.0f);
  for (int i = 0; i < clips; ++i) {
    train::CacheClip cl;
    cl.name = "random" + std::to_string(i);
    cl.frames = frames;
    cl.val_from = frames;
    auto random_rows = [&](int64_t dims) {
      std::vector<float> v(size_t(frames * dims));
      for (float& x : v) x = n(rng);
      return v;
    };
    cl.pose = random_rows(k.Dp);
    cl.pred = random_rows(k.Dpred);
    cl.audio = random_rows(k.F);
    k.clips.push_back(std::move(cl));
  }
  return k;
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(item);
  return out;
}

}  // namespace

void add_bench_train_command(CLI::App& bench) {
  auto* cmd =
      bench.add_subcommand("train", "Time one training iteration on Vulkan and on the CPU backend");
  static std::string presets = "casg-small,casg-base", stage = "both", json_path, rollout = "free",
                     recipes = "casg", head = "regression";
  static std::vector<std::string> backends{"vulkan", "cpu"};
  static int batch = 32, frames = 128, rounds = 2;
  static float adversarial = 0;
  cmd->add_option("--preset", presets, "Comma-separated: casg-small, casg-base");
  cmd->add_option("--batch", batch, "Windows per batch")->check(in_range(1, 4096));
  cmd->add_option("--frames", frames, "Frames per generator window (the SEM's is sem.window)")
      ->check(in_range(3, 1024));
  cmd->add_option("--stage", stage, "gen | sem | both")
      ->check(CLI::IsMember({"gen", "sem", "both"}));
  cmd->add_option("--rounds", rounds, "Timed iterations after one warm-up; the best is kept")
      ->check(in_range(1, 1000));
  cmd->add_option("--backends", backends, "vulkan,cpu | vulkan | cpu")
      ->delimiter(',')
      ->check(CLI::IsMember({"vulkan", "cpu"}));
  cmd->add_option("--rollout", rollout, "free | teacher: the generator's rollout")
      ->check(CLI::IsMember({"free", "teacher"}));
  cmd->add_option("--recipe", recipes,
                  "Comma-separated `train gen` recipes: casg, zeggs, paper (their losses "
                  "and optimiser; batch, frames and rollout from here)");
  cmd->add_option("--head", head,
                  "regression | mdn | tokens: the generator's output (mdn: 4 components, "
                  "teacher-forced)")
      ->check(CLI::IsMember({"regression", "mdn", "tokens"}));
  cmd->add_option("--adversarial", adversarial, "The adversarial term's weight (0: off)")
      ->check(in_range(0, 100));
  cmd->add_option("--json", json_path, "Also write the results as a JSON array");
  cmd->callback([] {
    io::check_run_files({}, {json_path});  // before the timing, not after it
    nlohmann::json results = nlohmann::json::array();
    if (head == "mdn") rollout = "teacher";  // the mdn head has no free-running backward
    std::printf("%-10s %-5s %-6s %-7s %-8s %6s %7s %12s %10s %11s %8s\n", "preset", "stage",
                "recipe", "backend", "rollout", "batch", "frames", "ms/iter", "frames/s",
                "dispatches", "submits");
    for (const std::string& preset : split(presets)) {
      model::ModelConfig c = model::preset_config(preset);
      const model::CasgModel init = model::init_model(c, synthetic_skeleton(c.joints, 64, 1), 1);
      // Enough windows for a batch without repeats at stride window / 4.
      const train::Cache cache =
          synthetic_cache(c, 2, (int64_t(batch) / 2 + 1) * frames / 4 + frames);
      for (const std::string st : {"gen", "sem"}) {
        if (stage != "both" && stage != st) continue;
        const int64_t T = st == "gen" ? frames : c.sem_window;
        const std::vector<std::string> stage_recipes =
            st == "gen" ? split(recipes) : std::vector<std::string>{"-"};
        for (const std::string& recipe : stage_recipes)
          for (const std::string backend : {"vulkan", "cpu"}) {
            if (std::find(backends.begin(), backends.end(), backend) == backends.end()) continue;
            Context ctx = model::make_context(backend);
            model::CasgModel m = init;
            train::TrainOptions o;
            if (st == "gen")
              o = train::gen_options(recipe);
            else
              o.adam.clip_norm = 1.0f;
            o.gen.teacher_forcing = rollout == "teacher";
            o.gen.teacher_forcing_for = 0;
            o.gen.head = head;
            o.gen.weights.adversarial = adversarial;
            o.batch = batch;
            o.window = st == "gen" ? frames : 0;
            auto t = st == "gen" ? train::make_gen_trainer(ctx, m, cache, o)
                                 : train::make_sem_trainer(ctx, m, cache, o);
            t->step();  // warm-up: pipelines, allocations
            const size_t d0 = ctx.dispatched(), s0 = ctx.submitted();
            const double s = bench::best_seconds(rounds, [&] { t->step(); });
            const double dispatches = double(ctx.dispatched() - d0) / rounds,
                         submits = double(ctx.submitted() - s0) / rounds;
            const double fps = double(batch) * double(T) / s;
            const std::string ro = st == "gen" ? rollout : "-";
            std::printf("%-10s %-5s %-6s %-7s %-8s %6d %7lld %12.1f %10.0f %11s %8s\n",
                        preset.c_str(), st.c_str(), recipe.c_str(), backend.c_str(), ro.c_str(),
                        batch, (long long)T, s * 1000, fps,
                        ctx.is_cpu() ? "-" : std::to_string(int64_t(dispatches)).c_str(),
                        ctx.is_cpu() ? "-" : std::to_string(int64_t(submits)).c_str());
            std::fflush(stdout);
            nlohmann::json r;
            r["preset"] = preset;
            r["stage"] = st;
            if (st == "gen")
              r["rollout"] = rollout, r["recipe"] = recipe, r["head"] = head,
              r["adversarial"] = adversarial;
            r["batch"] = batch;
            r["frames"] = T;
            r["backend"] = backend;
            r["device"] =
                ctx.is_cpu() ? std::string("cpu (Eigen reference)") : ctx.device().info().name;
            r["ms"] = s * 1000;
            r["frames_per_s"] = fps;
            r["rounds"] = rounds;
            if (!ctx.is_cpu()) {
              r["dispatches_per_step"] = dispatches;
              r["submits_per_step"] = submits;
            }
            results.push_back(r);
          }
      }
    }
    if (!json_path.empty()) io::write_json_report(json_path, results, 2);
  });
}

}  // namespace casg::cli
