#pragma once
// Stick-figure pictures of a motion: a front view and a side view side by side over a floor
// grid, each camera tilted down 15 degrees and aimed by the clip's average facing, following
// the root. Left limbs are blue, right limbs red, the spine grey; the head carries an orange
// nose along its forward (+Z) axis and a green arrow on the floor shows the root's facing.
#include <filesystem>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "motion/bvh.hpp"
#include "motion/image.hpp"

namespace casg::motion {

class FigureRenderer {
 public:
  explicit FigureRenderer(const Motion& motion);
  int frames() const { return frames_; }
  Image frame(int f, int width, int height) const;  // both views, width = two panels

 private:
  void draw_view(Image& img, int x0, int w, int h, int f, bool side) const;

  const Motion& motion_;
  int frames_, joints_;
  std::vector<glm::dvec3> world_;  // [frames][joints]
  std::vector<glm::dvec3> nose_;   // head forward per frame (world)
  std::vector<glm::dvec3> root_pos_, root_fwd_;
  std::vector<int> side_;   // -1 right, 0 centre, +1 left
  std::vector<bool> thin_;  // short bones (fingers, toes) drawn thin
  int head_ = -1, head_end_ = -1;
  glm::dvec3 facing_{0, 0, 1};  // average facing: the front camera looks against it
  double height_ = 1;           // figure height at frame 0
};

struct RenderOptions {
  int width = 960, height = 540;             // the whole frame (two panels) for .mp4/.gif
  int max_frames = 0;                        // 0: all
  int sheet_frames = 12, sheet_columns = 4;  // .png contact sheet
  std::string audio;                         // muxed into .mp4
};

// .mp4 / .gif: every frame; .png: a contact sheet of evenly spaced frames.
void render(const Motion& motion, const std::filesystem::path& out, const RenderOptions& options);

}  // namespace casg::motion
