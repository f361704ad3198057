#pragma once
// Where `casg generate --stream` writes frames as they are made. The BVH header's `Frames:`
// comes before the frames, and the count is known only at the end:
//   a file       temp file beside it, the count patched in place, renamed at the end
//   "-" = stdout a regular file (`> out.bvh`): the count patched in place the same way;
//                a pipe or terminal: the count the audio's declared length gives, written first,
//                and the run fails if the frames made differ from it; audio of unknown length
//                (a WAV piped without its data size) is refused before any work, since no
//                correct count can be written first.
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "io/atomic_file.hpp"
#include "motion/bvh.hpp"
#include "motion/kinematics.hpp"

namespace casg::cli {

class BvhStreamOut {
 public:
  // `header`: the skeleton and frame time (its frames are ignored); `expected_frames`: what the
  // input's declared length gives, -1 if unknown.
  BvhStreamOut(const std::string& out, const motion::Motion& header, int64_t expected_frames);
  // The rows only, flushed; their angles continue the last frame written, as in a BVH written
  // at once (motion::ChunkAngles).
  void write(const motion::Motion& frames);
  int64_t frames() const { return frames_; }
  void finish();  // the count written or checked; a file committed

 private:
  void put(const std::string& s);
  std::string name_;
  std::unique_ptr<io::AtomicFile> file_;  // a path
  bool to_stdout_ = false, patch_ = false;
  long count_at_ = 0;
  int64_t expected_ = -1, frames_ = 0;
  motion::ChunkAngles angles_;
};

}  // namespace casg::cli
