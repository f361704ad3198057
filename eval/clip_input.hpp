#pragma once
// One clip to score: its speech, the motion under test and, optionally, the recorded reference,
// checked against each other once, with the part of it to score.
#include <optional>
#include <string>
#include <vector>

#include "motion/bvh.hpp"

namespace casg::eval {

// Audio and motion may differ in length by at most this much (a generated BVH has
// round(duration * fps) frames; BEAT2's motion ends half a second before its audio).
constexpr double kMaxLengthDifference = 1.0;  // seconds

struct ClipInput {
  std::string audio_path, motion_path, reference_path;  // names in errors and in the report
  std::vector<float> audio;                             // mono, kBeatAudioRate, the whole file
  motion::Motion motion;
  std::optional<motion::Motion> reference;
  double start = 0, end = 0;  // seconds scored, [start, end)
};

// Decodes the audio (resampled to 16 kHz) and reads the BVHs; `reference` may be empty.
// segment: "" for the whole clip or "START:END" in seconds.
ClipInput load_clip(const std::string& audio, const std::string& motion,
                    const std::string& reference, const std::string& segment);
// Checks lengths, finiteness and the segment of an assembled clip (load_clip calls it; a
// baseline motion built in memory goes through it too). Errors name the file at fault.
void check_clip(ClipInput& clip, const std::string& segment);

// Frames [first, end) of a motion of `fps` that the clip's segment covers.
std::pair<int, int> segment_frames(const ClipInput& clip, const motion::Motion& m);

}  // namespace casg::eval
