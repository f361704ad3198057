#pragma once
// casg eval --plot: the audio's onset strength with its onsets, and below it, for the motion
// under test and then the reference, the normalised speed of two joints with the motion beats
// EMAGE's BeatAlign finds on them, all over the same time axis (seconds from the scored
// window's start). Onsets are drawn through every panel, so a beat that lands on one shows.
#include <string>
#include <vector>

#include "eval/evaluate.hpp"
#include "motion/image.hpp"

namespace casg::eval {

// `joints`: two names among the scored joints (empty: the last two, the hands / wrists).
motion::Image plot_beats(const ClipInput& clip, const EvalOptions& o,
                         const std::vector<std::string>& joints, int width = 1400);

}  // namespace casg::eval
