#include "eval/clip_input.hpp"

#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "eval/beat_align.hpp"
#include "io/audio.hpp"

namespace casg::eval {

namespace {

std::pair<double, double> parse_segment(const std::string& s) {
  const size_t colon = s.find(':');
  check(colon != std::string::npos, "--segment '" + s + "': expected START:END in seconds");
  try {
    size_t a = 0, b = 0;
    const double start = std::stod(s.substr(0, colon), &a);
    const double end = std::stod(s.substr(colon + 1), &b);
    check(a == colon && b == s.size() - colon - 1, "");
    check(std::isfinite(start) && std::isfinite(end) && start >= 0 && end > start, "");
    return {start, end};
  } catch (...) {
    fail("--segment '" + s + "': expected START:END in seconds with 0 <= START < END");
  }
}

void check_motion(const motion::Motion& m, const std::string& path, double audio_seconds) {
  check(m.frames >= 2, path + ": the motion has " + std::to_string(m.frames) + " frames");
  for (double v : m.values)
    check(std::isfinite(v), path + ": the motion holds a value that is not finite");
  check(std::abs(m.duration() - audio_seconds) <= kMaxLengthDifference,
        path + ": the motion lasts " + std::to_string(m.duration()) + " s but its audio " +
            std::to_string(audio_seconds) + " s (they may differ by at most 1 s)");
}

}  // namespace

void check_clip(ClipInput& clip, const std::string& segment) {
  check(!clip.audio.empty(), clip.audio_path + ": no audio samples");
  for (float v : clip.audio)
    check(std::isfinite(v), clip.audio_path + ": an audio sample is not finite (NaN or inf)");
  const double seconds = double(clip.audio.size()) / kBeatAudioRate;
  check_motion(clip.motion, clip.motion_path, seconds);
  if (clip.reference) check_motion(*clip.reference, clip.reference_path, seconds);
  const double length = std::min(seconds, clip.motion.duration());
  if (segment.empty()) {
    clip.start = 0;
    clip.end = length;
  } else {
    std::tie(clip.start, clip.end) = parse_segment(segment);
    check(clip.end <= length + 1e-9,
          "--segment " + segment + ": the clip lasts only " + std::to_string(length) + " s");
  }
}

ClipInput load_clip(const std::string& audio, const std::string& motion,
                    const std::string& reference, const std::string& segment) {
  ClipInput clip;
  clip.audio_path = audio;
  clip.motion_path = motion;
  clip.reference_path = reference;
  io::Audio a = io::load_audio(audio);
  if (a.sample_rate != kBeatAudioRate) a = io::resample(a, kBeatAudioRate);
  clip.audio = std::move(a.samples);
  clip.motion = motion::read_bvh(motion);
  if (!reference.empty()) clip.reference = motion::read_bvh(reference);
  check_clip(clip, segment);
  return clip;
}

std::pair<int, int> segment_frames(const ClipInput& clip, const motion::Motion& m) {
  const int first = int(std::lround(clip.start * m.fps()));
  const int end = std::min(m.frames, int(std::lround(clip.end * m.fps())));
  check(end > first, "the segment holds no frame of the motion");
  return {first, end};
}

}  // namespace casg::eval
