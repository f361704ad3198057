#pragma once
// A small RGB raster with anti-aliased thick segments, disks and a 5x7 bitmap font: enough to
// draw stick figures without a graphics library.
#include <cstdint>
#include <string>
#include <vector>

namespace casg::motion {

struct Rgb {
  uint8_t r, g, b;
};

class Image {
 public:
  Image(int width, int height, Rgb background);
  int width() const { return w_; }
  int height() const { return h_; }
  const std::vector<uint8_t>& pixels() const { return px_; }  // rgb24, row-major

  void blend(int x, int y, Rgb c, float alpha);
  // Segment of the given radius (pixels), anti-aliased by distance to the segment.
  void segment(float x0, float y0, float x1, float y1, float radius, Rgb c, float alpha = 1);
  void disk(float x, float y, float radius, Rgb c, float alpha = 1) {
    segment(x, y, x, y, radius, c, alpha);
  }
  // Upper-case letters, digits and " .:/-" at `scale` pixels per font pixel; returns the width.
  int text(int x, int y, const std::string& s, Rgb c, int scale = 2);
  static int text_width(const std::string& s, int scale = 2) { return int(s.size()) * 6 * scale; }
  void paste(const Image& src, int x, int y);  // src's top-left at (x, y), clipped

 private:
  int w_, h_;
  std::vector<uint8_t> px_;
};

}  // namespace casg::motion
