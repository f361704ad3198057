// casg render: a BVH as a stick-figure video (.mp4/.gif, audio muxed in) or contact sheet (.png).
#include <cstdio>
#include <memory>
#include <string>

#include "apps/casg/commands.hpp"
#include "apps/casg/option_range.hpp"
#include "io/run_files.hpp"
#include "motion/bvh.hpp"
#include "motion/render.hpp"

namespace casg::cli {

namespace {
struct RenderArgs {
  std::string bvh, out;
  motion::RenderOptions options;
};
}  // namespace

void add_render_command(CLI::App& app) {
  auto a = std::make_shared<RenderArgs>();
  CLI::App* cmd = app.add_subcommand(
      "render", "draw a BVH as a stick figure: .mp4, .gif or a .png contact sheet");
  cmd->add_option("--bvh", a->bvh, "input BVH")->required();
  cmd->add_option("-o,--out", a->out, "output .mp4, .gif or .png")->required();
  cmd->add_option("-f,--audio", a->options.audio, "WAV to mux into the .mp4");
  cmd->add_option("--width", a->options.width, "frame width in pixels, both views (default 960)")
      ->check(in_range(16, 8192));
  cmd->add_option("--height", a->options.height, "frame height in pixels (default 540)")
      ->check(in_range(16, 8192));
  cmd->add_option("--frames", a->options.max_frames,
                  "render only the first N frames (video; 0: all)")
      ->check(in_range(0, 10000000));
  cmd->add_option("--sheet-frames", a->options.sheet_frames,
                  "frames on the .png contact sheet (default 12)")
      ->check(in_range(1, 1000));
  cmd->add_option("--sheet-columns", a->options.sheet_columns,
                  "columns of the contact sheet (default 4)")
      ->check(in_range(1, 100));
  cmd->callback([a] {
    io::check_run_files({a->bvh, a->options.audio}, {a->out});
    const motion::Motion m = motion::read_bvh(a->bvh);
    motion::render(m, a->out, a->options);
    std::printf("%s: rendered %s\n", a->out.c_str(), a->bvh.c_str());
  });
}

}  // namespace casg::cli
