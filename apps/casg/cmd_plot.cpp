// casg plot: loss curves of a training log as a PNG.
#include <cstdio>
#include <string>

#include "apps/casg/commands.hpp"
#include "apps/casg/option_range.hpp"
#include "io/run_files.hpp"
#include "train/plot.hpp"

namespace casg::cli {

void add_plot_command(CLI::App& app) {
  auto* cmd =
      app.add_subcommand("plot", "Draw the loss curves of a training log (JSONL) into a PNG");
  static std::string log, out;
  static int width = 720, height = 300;
  cmd->add_option("--log", log,
                  "Training log (train-<stage>.jsonl); several stages: one panel each")
      ->required();
  cmd->add_option("-o,--out", out, "PNG to write")->required();
  cmd->add_option("--width", width, "Panel width in pixels")->check(in_range(16, 8192));
  cmd->add_option("--height", height, "Panel height in pixels")->check(in_range(16, 8192));
  cmd->callback([] {
    io::check_run_files({log}, {out});
    io::check_output_extension(out, {".png"}, "plot");
    const motion::Image img = train::plot_log(log, width, height);
    train::write_png(out, img);
    std::printf("%s: %dx%d\n", out.c_str(), img.width(), img.height());
  });
}

}  // namespace casg::cli
