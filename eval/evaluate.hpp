#pragma once
// Every metric of one clip, with its controls, as JSON (docs/EVAL.md lists the fields): what
// `casg eval` prints as a table and writes with --json.
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "eval/clip_input.hpp"

namespace casg::eval {

struct EvalOptions {
  std::vector<std::string> joints;  // empty: the default upper body for the skeleton
  double to_cm = 1;                 // the BVH's length unit in cm (ZEGGS and BEAT are in cm)
  double kinetic_window = 4, kinetic_stride = 0.5;  // seconds, FID_k / Div_k windows
  int boundary_period = 0;  // frames: also report boundary_acceleration_ratio (0: not)
  // FGD: [windows, latent] features of frames [first, end) of a motion read from `source` (for
  // its errors); empty: no FGD.
  std::function<Eigen::MatrixXd(const motion::Motion&, int first, int end,
                                const std::string& source)>
      embed;
};

struct ClipResult {
  nlohmann::json report;
  // Window features before normalisation, kept so a list's FID_k and FGD pool every clip.
  Eigen::MatrixXd kinetic_generated, kinetic_reference, fgd_generated, fgd_reference;
};

ClipResult evaluate_clip(const ClipInput& clip, const EvalOptions& o);

// The mean over several clips: BeatAlign (EMAGE) weighted by each clip's scored frames as
// EMAGE's test weights it, every other number unweighted; FID_k and FGD computed again over
// the pooled windows of all clips.
nlohmann::json mean_of(const std::vector<ClipResult>& clips);

}  // namespace casg::eval
