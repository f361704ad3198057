#pragma once
// The controls every score is read against (docs/EVAL.md "Controls"): the same motion delayed
// (rolled, as np.roll), time-reversed, and held still. A motion follows its speech when it
// scores above its own delayed copies: the alignment margin. Each control is a frame map
// (frame t shows source frame map[t]), applied alike to BVH rows and to joint positions.
#include <string>
#include <vector>

#include "eval/track.hpp"
#include "motion/bvh.hpp"

namespace casg::eval {

// Seconds the delayed controls are shifted by.
const std::vector<double>& control_delays();

using FrameMap = std::vector<int>;
FrameMap delay_map(int frames, int k);  // np.roll by k: frame t shows t - k (mod frames)
FrameMap reverse_map(int frames);
FrameMap still_map(int frames);          // every frame shows frame 0: a motionless clip
FrameMap range_map(int first, int end);  // frames [first, end)

motion::Motion remap(const motion::Motion& m, const FrameMap& map);
Track remap(const Track& t, const FrameMap& map);

motion::Motion cut_frames(const motion::Motion& m, int first, int end);
motion::Motion rolled(const motion::Motion& m, int k);

struct Control {
  std::string name;  // the delay ("0.5", ..., "4"), "reversed" or "motionless"
  double delay = 0;  // seconds; 0 for reversed and motionless
  FrameMap map;
};
// The delayed controls (control_delays()), then reversed and motionless, for a motion of
// `frames` frames at `fps`.
std::vector<Control> controls(int frames, double fps);

struct Margin {
  double mean_delayed = 0, std_delayed = 0;  // over the delayed controls (population std)
  double margin = 0;                         // score - mean_delayed
};
Margin alignment_margin(double score, const std::vector<double>& delayed_scores);

}  // namespace casg::eval
