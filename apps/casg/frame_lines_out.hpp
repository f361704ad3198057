#pragma once
// Frames as they become final, for a live consumer: one JSON line per frame on a stream
// (stdout), {"frame": i, "values": [...]}, the BVH channel values in the skeleton's channel
// order with the BVH writer's 6 decimals and the streamed BVH's angles, flushed after each
// chunk. The shape is the one the
// live server's WebSocket sends as JSON frames (docs/LIVE.md, when it lands), so a client reads
// both the same way.
#include <cstdint>
#include <cstdio>
#include <string>

#include "motion/bvh.hpp"
#include "motion/kinematics.hpp"

namespace casg::cli {

class FrameLinesOut {
 public:
  FrameLinesOut(std::FILE* out, std::string name);
  void write(const motion::Motion& frames);  // fails naming the stream (a closed pipe)
  int64_t frames() const { return frames_; }

 private:
  std::FILE* out_;
  std::string name_;
  int64_t frames_ = 0;
  motion::ChunkAngles angles_;
};

}  // namespace casg::cli
