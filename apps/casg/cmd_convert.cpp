// casg convert: a BVH as a glTF 2.0 binary (.glb), for engines and tools without a BVH reader.
#include <cstdio>
#include <memory>
#include <string>

#include "apps/casg/commands.hpp"
#include "core/error.hpp"
#include "io/run_files.hpp"
#include "motion/bvh.hpp"
#include "motion/gltf.hpp"

namespace casg::cli {

namespace {
struct ConvertArgs {
  std::string bvh, out, to = "glb", unit = "cm";
};
}  // namespace

void add_convert_command(CLI::App& app) {
  auto a = std::make_shared<ConvertArgs>();
  CLI::App* cmd = app.add_subcommand("convert", "write a BVH in another format: --to glb (glTF 2.0 binary, metres)");
  cmd->add_option("--bvh", a->bvh, "input BVH")->required();
  cmd->add_option("-o,--out", a->out, "output file")->required();
  cmd->add_option("--to", a->to, "output format (glb)");
  cmd->add_option("--unit", a->unit, "the BVH's length unit, cm|m|mm (glTF is in metres)");
  cmd->callback([a] {
    check(a->to == "glb", "convert: --to '" + a->to + "': the formats are glb");
    const double metres_per_unit = unit_to_cm(a->unit) / 100.0;
    io::check_run_files({a->bvh}, {a->out});
    const motion::Motion m = motion::read_bvh(a->bvh);
    motion::write_glb(a->out, m, metres_per_unit);
    std::printf("%s: %d joints, %d frames at %.6g fps\n", a->out.c_str(), m.skeleton.size(), m.frames, m.fps());
  });
}

}  // namespace casg::cli
