// casg eval: how well a motion follows its speech, read against controls (docs/EVAL.md).
//   casg eval --audio A.wav --motion G.bvh [--reference R.bvh] [--json OUT] [--plot OUT.png]
//   casg eval --list FILE            "<audio> <motion.bvh> [reference.bvh]" lines
//   casg eval --baseline mean-pose|reference-delayed|random-clip --audio A.wav --reference R.bvh
//   casg eval frechet A.npy B.npy
//   casg eval train-extractor --cache CACHE --out DIR    (cmd_eval_extractor.cpp)
#include <cstdio>
#include <optional>
#include <string>

#include "apps/casg/commands.hpp"
#include "apps/casg/option_range.hpp"
#include "core/error.hpp"
#include "eval/baselines.hpp"
#include "eval/beat_plot.hpp"
#include "eval/evaluate.hpp"
#include "eval/extractor.hpp"
#include "eval/frechet.hpp"
#include "eval/joints.hpp"
#include "eval/report.hpp"
#include "io/atomic_file.hpp"
#include "io/json_report.hpp"
#include "io/list_file.hpp"
#include "io/npy.hpp"
#include "io/progress.hpp"
#include "io/run_files.hpp"
#include "kernels/context.hpp"
#include "model/session.hpp"
#include "train/plot.hpp"

namespace casg::cli {
namespace {

struct ListEntry {
  std::string audio, motion, reference;
};

std::vector<ListEntry> read_eval_list(const std::string& path) {
  std::vector<ListEntry> out;
  for (const io::ListLine& l :
       io::read_list_file(path, 2, 3, "'<audio> <motion.bvh> [reference.bvh]'")) {
    out.push_back({l.input(0), l.input(1), l.fields.size() == 3 ? l.input(2) : ""});
    for (const std::string& file : l.fields) io::declare_input(file);  // not --json's
  }
  return out;
}

Eigen::MatrixXd read_features(const std::string& path) {
  const io::NpyArray a = io::read_npy(path);
  check(a.shape.size() == 2 && a.shape[0] > 0 && a.shape[1] > 0,
        path + ": expected a 2-D [samples, features] array");
  Eigen::MatrixXd m(a.shape[0], a.shape[1]);
  for (Eigen::Index i = 0; i < m.rows(); ++i)
    for (Eigen::Index j = 0; j < m.cols(); ++j) {
      const float v = a.data[size_t(i * m.cols() + j)];
      check(std::isfinite(v),
            path + ": row " + std::to_string(i) + " holds a value that is not finite");
      m(i, j) = v;
    }
  return m;
}

void add_frechet_command(CLI::App& eval) {
  auto* cmd = eval.add_subcommand(
      "frechet", "Fréchet distance between the Gaussian fits of two [n, d] feature sets (.npy)");
  static std::string a, b;
  cmd->add_option("A", a, "First feature set, float32/float64 .npy [samples, features]")
      ->required();
  cmd->add_option("B", b, "Second feature set")->required();
  cmd->callback([] {
    const Eigen::MatrixXd x = read_features(a), y = read_features(b);
    check(x.cols() == y.cols(), b + ": " + std::to_string(y.cols()) + " features where " + a +
                                    " has " + std::to_string(x.cols()));
    std::printf("%.9g\n",
                eval::frechet_distance(eval::fit_gaussian(x, a), eval::fit_gaussian(y, b)));
  });
}

}  // namespace

double unit_to_cm(const std::string& unit) {
  if (unit == "cm") return 1;
  if (unit == "m") return 100;
  if (unit == "mm") return 0.1;
  fail("--unit '" + unit + "': expected cm, m or mm");
}

void add_eval_command(CLI::App& app) {
  auto* cmd =
      app.add_subcommand("eval",
                         "Score generated motion against its speech: BeatAlign (EMAGE, "
                         "BEAT) and the timing score with controls, FID_k, FGD, motion statistics");
  cmd->require_subcommand(0, 1);
  add_threads_option(*cmd);
  static std::string audio, motion, reference, list, json_out, plot_out, segment, joints,
      plot_joints, unit = "cm", baseline, extractor_dir, device = "vulkan";
  static double delay = 2, block = 4;
  static int boundaries = 0;
  static uint64_t seed = 1;
  cmd->add_option("-f,--audio", audio, "Speech (any rate; resampled to 16 kHz)");
  cmd->add_option("--motion", motion, "Motion to score (BVH)");
  cmd->add_option("--reference", reference,
                  "The recorded motion of the same speech (BVH): FID_k, the timing score");
  cmd->add_option(
      "--list", list,
      "File of '<audio> <motion.bvh> [reference.bvh]' lines: per-clip rows and the mean");
  cmd->add_option("--json", json_out, "Write every number as JSON");
  cmd->add_option("--plot", plot_out,
                  "PNG of the onset strength, onsets and two joints' motion beats");
  cmd->add_option("--segment", segment,
                  "START:END seconds: score only this part (e.g. a held-out part)");
  cmd->add_option("--joints", joints,
                  "Comma-separated joint names to score (default: the upper body)")
      ->check(name_list());
  cmd->add_option("--plot-joints", plot_joints, "Two scored joints for --plot (default: the hands)")
      ->check(name_list());
  cmd->add_option("--unit", unit, "Length unit of the BVHs: cm (default), m or mm");
  cmd->add_option("--extractor", extractor_dir,
                  "FGD: a motion extractor from `casg eval train-extractor`");
  cmd->add_option("--device", device, "Where the extractor runs: vulkan (default) or cpu");
  cmd->add_option(
      "--baseline", baseline,
      "Score a motion made from --reference: mean-pose, reference-delayed, random-clip");
  cmd->add_option("--delay", delay, "reference-delayed: seconds (default 2)")
      ->check(in_range(0, 3600));
  cmd->add_option("--block", block, "random-clip: seconds per shuffled piece (default 4)")
      ->check(above(0, 3600));
  cmd->add_option("--seed", seed, "random-clip: shuffle seed")->check(in_range(0, kMaxSeed));
  cmd->add_option(
         "--boundaries", boundaries,
         "Frames: also report the acceleration at multiples of N over elsewhere (SEM windows)")
      ->check(in_range(2, 100000));
  add_frechet_command(*cmd);
  add_eval_train_extractor_command(*cmd);
  add_eval_sem_command(*cmd);
  cmd->callback([cmd] {
    if (!cmd->get_subcommands().empty()) return;
    io::check_run_files({audio, motion, reference, list, extractor_dir}, {json_out, plot_out});
    io::check_output_extension(plot_out, {".png"}, "eval --plot");
    eval::EvalOptions o;
    o.joints = eval::parse_joint_list(joints);
    o.to_cm = unit_to_cm(unit);
    o.boundary_period = boundaries;
    // FGD's extractor, loaded once for every clip.
    std::optional<eval::Extractor> extractor;
    std::optional<Context> ctx;
    if (!extractor_dir.empty()) {
      const Backend backend = model::backend_named(device);
      extractor = eval::load_extractor(extractor_dir);
      ctx = model::make_context(backend);
      o.embed = [&](const motion::Motion& m, int first, int end, const std::string& source) {
        return eval::embed_motion(*extractor, m, first, end, *ctx, source);
      };
    }
    std::vector<eval::ClipResult> results;
    if (!list.empty()) {
      check(audio.empty() && motion.empty() && baseline.empty(),
            "eval: give either --list or --audio/--motion");
      check(plot_out.empty(), "eval: --plot draws one clip; leave it out with --list");
      const std::vector<ListEntry> entries = read_eval_list(list);
      io::check_run_files({}, {json_out});  // again, now that the listed files are inputs too
      io::Progress progress(
          io::ProgressOptions{.label = "eval", .total = int64_t(entries.size()), .unit = "clips"});
      for (const auto& e : entries) {
        results.push_back(
            eval::evaluate_clip(eval::load_clip(e.audio, e.motion, e.reference, segment), o));
        progress.update(int64_t(results.size()), e.motion);
      }
      progress.finish(int64_t(results.size()));
    } else {
      check(!audio.empty(),
            "eval: give --audio A.wav with --motion G.bvh (or --baseline), or --list FILE");
      eval::ClipInput clip;
      if (!baseline.empty()) {
        check(motion.empty(), "eval: --baseline makes the motion; leave --motion out");
        check(!reference.empty(), "eval: --baseline needs --reference R.bvh");
        clip = eval::load_clip(audio, reference, reference, segment);
        clip.motion = eval::make_baseline(baseline, *clip.reference, delay, block, seed);
        clip.motion_path = "baseline:" + baseline;
      } else {
        check(!motion.empty(), "eval: give --motion G.bvh (or --baseline KIND)");
        clip = eval::load_clip(audio, motion, reference, segment);
      }
      results.push_back(eval::evaluate_clip(clip, o));
      if (!plot_out.empty()) {
        const motion::Image img = eval::plot_beats(clip, o, eval::parse_joint_list(plot_joints));
        train::write_png(plot_out, img);
      }
    }
    nlohmann::json out;
    if (results.size() == 1 && list.empty()) {
      out = results[0].report;
      std::fputs(eval::clip_table(out).c_str(), stdout);
    } else {
      std::vector<nlohmann::json> reports;
      for (const auto& r : results) reports.push_back(r.report);
      out = {{"clips", reports}, {"mean", eval::mean_of(results)}};
      std::fputs(eval::list_table(reports, out["mean"]).c_str(), stdout);
    }
    if (!json_out.empty()) io::write_json_report(json_out, out);
  });
}

}  // namespace casg::cli
