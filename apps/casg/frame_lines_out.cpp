#include "apps/casg/frame_lines_out.hpp"

#include "core/error.hpp"

namespace casg::cli {

FrameLinesOut::FrameLinesOut(std::FILE* out, std::string name)
    : out_(out), name_(std::move(name)) {}

void FrameLinesOut::write(const motion::Motion& chunk) {
  motion::Motion m = chunk;
  angles_.join(m);  // the angles the streamed BVH gets
  std::string lines;
  char number[40];
  for (int f = 0; f < m.frames; ++f) {
    lines += "{\"frame\": " + std::to_string(frames_ + f) + ", \"values\": [";
    for (int c = 0; c < m.skeleton.channel_count; ++c) {
      std::snprintf(number, sizeof number, c ? ", %.6f" : "%.6f", m.row(f)[c]);
      lines += number;
    }
    lines += "]}\n";
  }
  check(std::fwrite(lines.data(), 1, lines.size(), out_) == lines.size() && std::fflush(out_) == 0,
        name_ + ": cannot write the frames (closed pipe or full disk)");
  frames_ += m.frames;
}

}  // namespace casg::cli
