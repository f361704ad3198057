// casg convert: a motion in another format. In: a BVH, or a BEAT2 take (SMPL-X npz, on the
// skeleton of a body model). Out: a glTF 2.0 binary (.glb) for engines and tools without a BVH
// reader, a BVH, or a BEAT2-style npz (motion/smplx.hpp) that EMAGE's tools read.
#include <cstdio>
#include <memory>
#include <string>

#include "apps/casg/commands.hpp"
#include "core/error.hpp"
#include "io/run_files.hpp"
#include "motion/bvh.hpp"
#include "motion/gltf.hpp"
#include "motion/smplx.hpp"

namespace casg::cli {

namespace {
struct ConvertArgs {
  std::string bvh, beat2, smplx_model, betas_from, out, to, unit = "cm";
};

// --to, else the output's extension; with both, they agree (a .bvh name never holds glTF).
std::string output_format(const ConvertArgs& a) {
  if (!a.to.empty()) {
    check(a.to == "glb" || a.to == "bvh" || a.to == "npz",
          "convert: --to '" + a.to + "': the formats are glb, bvh, npz");
    io::check_output_extension(a.out, {"." + a.to}, "convert --to " + a.to);
    return a.to;
  }
  const std::string ext = std::filesystem::path(a.out).extension().string();
  check(ext == ".glb" || ext == ".bvh" || ext == ".npz",
        "convert: " + a.out + ": give --to glb|bvh|npz (the extension does not say which)");
  return ext.substr(1);
}
}  // namespace

void add_convert_command(CLI::App& app) {
  auto a = std::make_shared<ConvertArgs>();
  CLI::App* cmd = app.add_subcommand("convert",
                                     "write a motion in another format: glb (glTF 2.0 binary, "
                                     "metres), bvh, npz (BEAT2's SMPL-X form)");
  auto* in_bvh = cmd->add_option("--bvh", a->bvh, "input BVH");
  auto* in_beat2 = cmd->add_option("--beat2", a->beat2,
                                   "input BEAT2 take (smplxflame_30/X.npz); needs --smplx-model");
  in_bvh->excludes(in_beat2);
  cmd->add_option("--smplx-model", a->smplx_model,
                  "SMPL-X body model (SMPLX_NEUTRAL_2020.npz) for --beat2");
  cmd->add_option("--betas-from", a->betas_from,
                  "npz output: the BEAT2 take whose body shape (betas) it carries");
  cmd->add_option("-o,--out", a->out, "output file")->required();
  cmd->add_option("--to", a->to,
                  "output format: glb | bvh | npz (default: the output's extension)");
  cmd->add_option("--unit", a->unit,
                  "the motion's length unit for glb, cm|m|mm (glTF is in metres)");
  cmd->callback([a] {
    check(!a->bvh.empty() || !a->beat2.empty(), "convert: give --bvh X.bvh or --beat2 X.npz");
    check(a->beat2.empty() || !a->smplx_model.empty(),
          "convert: --beat2 needs --smplx-model SMPLX_NEUTRAL_2020.npz (the SMPL-X body model)");
    const std::string to = output_format(*a);
    check(to != "npz" || !a->betas_from.empty(),
          "convert: npz output needs --betas-from TAKE.npz (a BEAT2 take of the speaker: its body "
          "shape)");
    const std::string in = a->bvh.empty() ? a->beat2 : a->bvh;
    io::check_run_files({in, a->smplx_model, a->betas_from}, {a->out});
    const motion::Motion m =
        a->bvh.empty() ? motion::read_beat2_take(a->beat2, motion::SmplxModel(a->smplx_model))
                       : motion::read_bvh(a->bvh);
    if (to == "glb")
      motion::write_glb(a->out, m, unit_to_cm(a->unit) / 100.0);
    else if (to == "bvh")
      motion::write_bvh(a->out, m);
    else
      motion::write_beat2_npz(a->out, m, motion::read_betas(a->betas_from));
    std::printf("%s: %d joints, %d frames at %.6g fps\n", a->out.c_str(), m.skeleton.size(),
                m.frames, m.fps());
  });
}

}  // namespace casg::cli
