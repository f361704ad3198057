#include "motion/image.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace casg::motion {

Image::Image(int width, int height, Rgb bg)
    : w_(width), h_(height), px_(size_t(width) * height * 3) {
  for (size_t i = 0; i < px_.size(); i += 3) px_[i] = bg.r, px_[i + 1] = bg.g, px_[i + 2] = bg.b;
}

void Image::blend(int x, int y, Rgb c, float a) {
  if (x < 0 || y < 0 || x >= w_ || y >= h_ || a <= 0) return;
  a = std::min(a, 1.0f);
  uint8_t* p = &px_[(size_t(y) * w_ + x) * 3];
  p[0] = static_cast<uint8_t>(p[0] + (c.r - p[0]) * a + 0.5f);
  p[1] = static_cast<uint8_t>(p[1] + (c.g - p[1]) * a + 0.5f);
  p[2] = static_cast<uint8_t>(p[2] + (c.b - p[2]) * a + 0.5f);
}

void Image::segment(float x0, float y0, float x1, float y1, float r, Rgb c, float alpha) {
  const int xa = std::max(0, int(std::floor(std::min(x0, x1) - r - 1)));
  const int xb = std::min(w_ - 1, int(std::ceil(std::max(x0, x1) + r + 1)));
  const int ya = std::max(0, int(std::floor(std::min(y0, y1) - r - 1)));
  const int yb = std::min(h_ - 1, int(std::ceil(std::max(y0, y1) + r + 1)));
  const float dx = x1 - x0, dy = y1 - y0, len2 = dx * dx + dy * dy;
  for (int y = ya; y <= yb; ++y)
    for (int x = xa; x <= xb; ++x) {
      const float px = x + 0.5f - x0, py = y + 0.5f - y0;
      const float t = len2 > 0 ? std::clamp((px * dx + py * dy) / len2, 0.0f, 1.0f) : 0.0f;
      const float ex = px - t * dx, ey = py - t * dy;
      const float coverage = r + 0.5f - std::sqrt(ex * ex + ey * ey);
      if (coverage > 0) blend(x, y, c, alpha * std::min(coverage, 1.0f));
    }
}

namespace {
// 5x7 glyphs, one byte a row, bit 4 = leftmost column.
struct Glyph {
  char c;
  uint8_t rows[7];
};
const Glyph kFont[] = {
    {'0', {14, 17, 19, 21, 25, 17, 14}}, {'1', {4, 12, 4, 4, 4, 4, 14}},
    {'2', {14, 17, 1, 2, 4, 8, 31}},     {'3', {31, 2, 4, 2, 1, 17, 14}},
    {'4', {2, 6, 10, 18, 31, 2, 2}},     {'5', {31, 16, 30, 1, 1, 17, 14}},
    {'6', {6, 8, 16, 30, 17, 17, 14}},   {'7', {31, 1, 2, 4, 8, 8, 8}},
    {'8', {14, 17, 17, 14, 17, 17, 14}}, {'9', {14, 17, 17, 15, 1, 2, 12}},
    {'A', {14, 17, 17, 31, 17, 17, 17}}, {'B', {30, 17, 17, 30, 17, 17, 30}},
    {'C', {14, 17, 16, 16, 16, 17, 14}}, {'D', {28, 18, 17, 17, 17, 18, 28}},
    {'E', {31, 16, 16, 30, 16, 16, 31}}, {'F', {31, 16, 16, 30, 16, 16, 16}},
    {'G', {14, 17, 16, 23, 17, 17, 15}}, {'H', {17, 17, 17, 31, 17, 17, 17}},
    {'I', {14, 4, 4, 4, 4, 4, 14}},      {'K', {17, 18, 20, 24, 20, 18, 17}},
    {'L', {16, 16, 16, 16, 16, 16, 31}}, {'M', {17, 27, 21, 21, 17, 17, 17}},
    {'N', {17, 25, 21, 19, 17, 17, 17}}, {'O', {14, 17, 17, 17, 17, 17, 14}},
    {'P', {30, 17, 17, 30, 16, 16, 16}}, {'R', {30, 17, 17, 30, 20, 18, 17}},
    {'S', {15, 16, 16, 14, 1, 1, 30}},   {'T', {31, 4, 4, 4, 4, 4, 4}},
    {'U', {17, 17, 17, 17, 17, 17, 14}}, {'V', {17, 17, 17, 17, 17, 10, 4}},
    {'W', {17, 17, 17, 21, 21, 21, 10}}, {'X', {17, 17, 10, 4, 10, 17, 17}},
    {'Y', {17, 17, 10, 4, 4, 4, 4}},     {'.', {0, 0, 0, 0, 0, 12, 12}},
    {':', {0, 12, 12, 0, 12, 12, 0}},    {'/', {1, 2, 2, 4, 8, 8, 16}},
    {'-', {0, 0, 0, 31, 0, 0, 0}},       {' ', {0, 0, 0, 0, 0, 0, 0}},
};
}  // namespace

int Image::text(int x, int y, const std::string& s, Rgb c, int scale) {
  int cx = x;
  for (char ch : s) {
    const Glyph* g = nullptr;
    for (const Glyph& k : kFont)
      if (k.c == ch) g = &k;
    if (g)
      for (int row = 0; row < 7; ++row)
        for (int col = 0; col < 5; ++col)
          if (g->rows[row] & (16 >> col))
            for (int sy = 0; sy < scale; ++sy)
              for (int sx = 0; sx < scale; ++sx)
                blend(cx + col * scale + sx, y + row * scale + sy, c, 1);
    cx += 6 * scale;
  }
  return cx - x;
}

void Image::paste(const Image& src, int x, int y) {
  for (int r = 0; r < src.h_; ++r) {
    const int ty = y + r;
    if (ty < 0 || ty >= h_) continue;
    const int x0 = std::max(0, x), x1 = std::min(w_, x + src.w_);
    if (x1 <= x0) continue;
    std::memcpy(&px_[(size_t(ty) * w_ + x0) * 3], &src.px_[(size_t(r) * src.w_ + (x0 - x)) * 3],
                size_t(x1 - x0) * 3);
  }
}

}  // namespace casg::motion
