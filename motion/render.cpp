#include "motion/render.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/error.hpp"
#include "motion/features.hpp"
#include "motion/kinematics.hpp"
#include "motion/mirror.hpp"
#include "motion/video_writer.hpp"

namespace casg::motion {

namespace {
constexpr Rgb kBackground{246, 245, 240}, kGrid{205, 205, 200}, kCentre{70, 70, 78},
    kLeft{40, 95, 215}, kRight{215, 45, 45}, kNose{240, 140, 20}, kArrow{30, 160, 70},
    kText{60, 60, 60};
constexpr double kTilt = 15.0 * 3.14159265358979323846 / 180.0;

bool has(const std::string& s, const char* part) { return s.find(part) != std::string::npos; }

struct Camera {
  glm::dvec3 right, up, toward;  // toward: from the subject to the camera
};

Camera make_camera(const glm::dvec3& facing, bool side) {
  const glm::dvec3 Y(0, 1, 0);
  const glm::dvec3 left = glm::normalize(glm::cross(Y, facing));
  const glm::dvec3 horizontal = side ? -left : facing;  // side camera stands at the right hand
  Camera c;
  c.toward = std::cos(kTilt) * horizontal + std::sin(kTilt) * Y;
  c.up = -std::sin(kTilt) * horizontal + std::cos(kTilt) * Y;
  c.right = glm::cross(c.up, c.toward);
  return c;
}
}  // namespace

FigureRenderer::FigureRenderer(const Motion& m)
    : motion_(m), frames_(m.frames), joints_(m.skeleton.size()) {
  check(joints_ > 0, "render: the motion has no joints");
  const Skeleton& sk = m.skeleton;
  world_.resize(static_cast<size_t>(frames_) * joints_);
  nose_.resize(frames_);
  head_ = sk.find("Head");
  head_end_ = sk.find("HeadEnd");
  Pose world;
  for (int f = 0; f < frames_; ++f) {
    forward_kinematics(sk, local_pose(m, f), world);
    std::copy(world.position.begin(), world.position.end(), world_.begin() + size_t(f) * joints_);
    if (head_ >= 0) nose_[f] = world.rotation[head_] * glm::dvec3(0, 0, 1);
  }
  const auto roots = root_trajectory(m);
  glm::dvec3 sum(0.0);
  for (const RootState& r : roots) {
    root_pos_.push_back(r.position);
    root_fwd_.push_back(r.rotation * glm::dvec3(0, 0, 1));
    sum += root_fwd_.back();
  }
  if (glm::length(sum) > 1e-9) facing_ = glm::normalize(sum * glm::dvec3(1, 0, 1));

  const auto partner = mirror_partners(sk);
  double lo = 1e30, hi = -1e30;
  for (int j = 0; j < joints_; ++j) {
    const std::string& n = sk.joints[j].name;
    const bool left =
        has(n, "Left") || has(n, "left") || (n.size() > 1 && n[0] == 'L' && partner[j] != j);
    side_.push_back(partner[j] == j ? 0 : (left ? 1 : -1));
    if (frames_ > 0) lo = std::min(lo, world_[j].y), hi = std::max(hi, world_[j].y);
  }
  height_ = frames_ > 0 && hi > lo ? hi - std::min(lo, 0.0) : 1.0;
  for (int j = 0; j < joints_; ++j) {
    const int p = sk.joints[j].parent;
    const double len = p < 0 ? 0 : glm::length(sk.joints[j].offset);
    thin_.push_back(len < 0.065 * height_ && side_[j] != 0);  // fingers and toes, not the spine
  }
}

void FigureRenderer::draw_view(Image& img, int x0, int w, int h, int f, bool side) const {
  const Camera cam = make_camera(facing_, side);
  const glm::dvec3 centre = root_pos_[f] + glm::dvec3(0, height_ * 0.5, 0);
  const double scale = 0.78 * h / height_;
  auto project = [&](const glm::dvec3& p, float& sx, float& sy) {
    const glm::dvec3 rel = p - centre;
    sx = static_cast<float>(x0 + w * 0.5 + glm::dot(rel, cam.right) * scale);
    sy = static_cast<float>(h * 0.5 - glm::dot(rel, cam.up) * scale);
  };
  // Floor grid, 50 units apart, fixed in the world so it slides when the figure travels.
  const double step = 50, reach = 250;
  const double gx = std::round(root_pos_[f].x / step) * step,
               gz = std::round(root_pos_[f].z / step) * step;
  for (double t = -reach; t <= reach + 1e-9; t += step) {
    float ax, ay, bx, by;
    project({gx + t, 0, gz - reach}, ax, ay);
    project({gx + t, 0, gz + reach}, bx, by);
    img.segment(ax, ay, bx, by, 0.6f, kGrid);
    project({gx - reach, 0, gz + t}, ax, ay);
    project({gx + reach, 0, gz + t}, bx, by);
    img.segment(ax, ay, bx, by, 0.6f, kGrid);
  }
  // Facing arrow on the floor.
  {
    const glm::dvec3 a = root_pos_[f], b = a + root_fwd_[f] * (0.18 * height_);
    const glm::dvec3 left = glm::cross(glm::dvec3(0, 1, 0), root_fwd_[f]) * (0.05 * height_);
    const glm::dvec3 back = b - root_fwd_[f] * (0.06 * height_);
    float ax, ay, bx, by, cx, cy, dx, dy;
    project(a, ax, ay);
    project(b, bx, by);
    project(back + left, cx, cy);
    project(back - left, dx, dy);
    img.segment(ax, ay, bx, by, 2.0f, kArrow);
    img.segment(bx, by, cx, cy, 2.0f, kArrow);
    img.segment(bx, by, dx, dy, 2.0f, kArrow);
  }
  // Bones far to near, so the near arm covers the far one; far bones a little paler.
  const glm::dvec3* p = world_.data() + size_t(f) * joints_;
  std::vector<std::pair<double, int>> order;
  double dmin = 1e30, dmax = -1e30;
  for (int j = 1; j < joints_; ++j) {
    const int par = motion_.skeleton.joints[j].parent;
    if (glm::length(p[j] - p[par]) < 1e-6) continue;
    const double depth = glm::dot((p[j] + p[par]) * 0.5, cam.toward);
    order.push_back({depth, j});
    dmin = std::min(dmin, depth), dmax = std::max(dmax, depth);
  }
  std::sort(order.begin(), order.end());
  const float unit = static_cast<float>(h) / 540.0f;  // line widths scale with the picture
  for (const auto& [depth, j] : order) {
    const int par = motion_.skeleton.joints[j].parent;
    const Rgb c = side_[j] > 0 ? kLeft : side_[j] < 0 ? kRight : kCentre;
    const float nearness = dmax > dmin ? static_cast<float>((depth - dmin) / (dmax - dmin)) : 1.0f;
    float ax, ay, bx, by;
    project(p[par], ax, ay);
    project(p[j], bx, by);
    const float r = (thin_[j] ? 1.1f : 3.2f) * unit;
    img.segment(ax, ay, bx, by, r, c, 0.55f + 0.45f * nearness);
    if (!thin_[j]) img.disk(bx, by, r * 1.15f, c, 0.55f + 0.45f * nearness);
  }
  // Head and nose.
  if (head_ >= 0) {
    const glm::dvec3 top = head_end_ >= 0 ? p[head_end_] : p[head_];
    const glm::dvec3 centre_head = (p[head_] + top) * 0.5;
    const double radius = std::max(glm::length(top - p[head_]) * 0.6, 0.05 * height_);
    float hx, hy, nx, ny;
    project(centre_head, hx, hy);
    project(centre_head + nose_[f] * (radius * 1.7), nx, ny);
    const bool nose_behind = glm::dot(nose_[f], cam.toward) < 0;
    if (nose_behind) img.segment(hx, hy, nx, ny, 3.0f * unit, kNose);
    img.disk(hx, hy, static_cast<float>(radius * scale), kCentre);
    img.disk(hx, hy, static_cast<float>(radius * scale) - 2.5f * unit, kBackground);
    if (!nose_behind) img.segment(hx, hy, nx, ny, 3.0f * unit, kNose);
  }
  const int s = std::max(1, static_cast<int>(std::lround(2 * unit)));
  img.text(x0 + 8 * s, 6 * s, side ? "SIDE" : "FRONT", kText, s);
}

Image FigureRenderer::frame(int f, int width, int height) const {
  Image img(width, height, kBackground);
  const int half = width / 2;
  draw_view(img, 0, half, height, f, false);
  draw_view(img, half, width - half, height, f, true);
  for (int y = 0; y < height; ++y) img.blend(half, y, kGrid, 1);
  const int s = std::max(1, height / 270);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%d  %.2fS", f, f * motion_.frame_time);
  img.text(width - 6 * s * static_cast<int>(std::string(buf).size()) - 8 * s, 6 * s, buf, kText, s);
  int x = 8 * s;
  const int y = height - 12 * s;
  x += img.text(x, y, "LEFT", kLeft, s) + 6 * s;
  img.text(x, y, "RIGHT", kRight, s);
  return img;
}

void render(const Motion& m, const std::filesystem::path& out, const RenderOptions& o) {
  check(m.frames > 0, out.string() + ": the motion has no frames to render");
  check(o.width >= 64 && o.height >= 64, "render: picture size must be at least 64x64");
  const FigureRenderer fig(m);
  const std::string ext = out.extension().string();
  if (ext == ".png") {
    const int n = std::max(1, std::min(o.sheet_frames, m.frames));
    const int cols = std::min(n, std::max(1, o.sheet_columns));
    const int rows = (n + cols - 1) / cols;
    const int tw = o.width / 2 * 2, th = o.height / 2 * 2;  // one tile = one (smaller) frame
    const int tile_w = tw / 2 / 2 * 2, tile_h = th / 2 / 2 * 2;
    Image sheet(tile_w * cols, tile_h * rows, kBackground);
    for (int i = 0; i < n; ++i) {
      const int f =
          n == 1 ? 0 : static_cast<int>(std::lround(double(i) * (m.frames - 1) / (n - 1)));
      Image tile = fig.frame(f, tile_w, tile_h);
      for (int x = 0; x < tile_w; ++x) tile.blend(x, tile_h - 1, kGrid, 1);
      for (int y = 0; y < tile_h; ++y) tile.blend(tile_w - 1, y, kGrid, 1);
      sheet.paste(tile, (i % cols) * tile_w, (i / cols) * tile_h);
    }
    VideoWriter w(out, sheet.width(), sheet.height(), 1, o.audio);
    w.write(sheet);
    w.finish();
    return;
  }
  const int frames = o.max_frames > 0 ? std::min(o.max_frames, m.frames) : m.frames;
  const int W = o.width / 2 * 2, H = o.height / 2 * 2;
  VideoWriter w(out, W, H, m.fps(), o.audio);
  for (int f = 0; f < frames; ++f) w.write(fig.frame(f, W, H));
  w.finish();
}

}  // namespace casg::motion
