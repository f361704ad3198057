// Rendering: the figure is drawn where it should be and ffmpeg outputs appear whole.
#include <gtest/gtest.h>

#include <filesystem>

#include "core/error.hpp"
#include "motion/render.hpp"

using namespace casg::motion;
namespace fs = std::filesystem;

namespace {
const std::string kSample = std::string(CASG_SOURCE_DIR) + "/data/zeggs/067_Speech_2_x_1_0.bvh";

Motion clip(int frames) {
  Motion m = read_bvh(kSample);
  m.frames = frames;
  m.values.resize(size_t(frames) * m.skeleton.channel_count);
  return m;
}

// Count of pixels close to a colour in one half of the picture.
int count_near(const Image& img, int x0, int x1, int r, int g, int b) {
  int n = 0;
  const auto& px = img.pixels();
  for (int y = 0; y < img.height(); ++y)
    for (int x = x0; x < x1; ++x) {
      const uint8_t* p = &px[(size_t(y) * img.width() + x) * 3];
      n += std::abs(p[0] - r) < 30 && std::abs(p[1] - g) < 30 && std::abs(p[2] - b) < 30;
    }
  return n;
}

// Mean x of the pixels of one colour.
double mean_x(const Image& img, int x0, int x1, int r, int g, int b) {
  double sum = 0;
  int n = 0;
  const auto& px = img.pixels();
  for (int y = 0; y < img.height(); ++y)
    for (int x = x0; x < x1; ++x) {
      const uint8_t* p = &px[(size_t(y) * img.width() + x) * 3];
      if (std::abs(p[0] - r) < 30 && std::abs(p[1] - g) < 30 && std::abs(p[2] - b) < 30)
        sum += x, ++n;
    }
  return n ? sum / n : -1;
}
}  // namespace

TEST(MotionRender, FrontViewShowsLeftSideOnTheRight) {
  if (!fs::exists(kSample)) FAIL() << "sample not found";
  const Motion m = clip(1);
  const FigureRenderer fig(m);
  const Image img = fig.frame(0, 960, 540);
  // Front view (left half): we face the figure, so its left (blue) arm is right of its right (red).
  EXPECT_GT(count_near(img, 0, 480, 40, 95, 215), 200);
  EXPECT_GT(count_near(img, 0, 480, 215, 45, 45), 200);
  EXPECT_GT(mean_x(img, 0, 480, 40, 95, 215), mean_x(img, 0, 480, 215, 45, 45));
  // Side view: the facing arrow (green) points to the right of the figure's centre.
  EXPECT_GT(mean_x(img, 480, 960, 30, 160, 70), 720);
}

TEST(MotionRender, WritesPngGifAndMp4Atomically) {
  if (!fs::exists(kSample)) FAIL() << "sample not found";
  const Motion m = clip(20);
  const fs::path dir = fs::temp_directory_path() / ("casg_render_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  RenderOptions o;
  o.width = 320;
  o.height = 180;
  for (const char* name : {"sheet.png", "clip.gif", "clip.mp4"}) {
    render(m, dir / name, o);
    EXPECT_GT(fs::file_size(dir / name), 1000u) << name;
  }
  o.audio = std::string(CASG_SOURCE_DIR) + "/data/zeggs/067_Speech_2_x_1_0.wav";
  if (fs::exists(o.audio)) {
    render(m, dir / "with_audio.mp4", o);
    EXPECT_GT(fs::file_size(dir / "with_audio.mp4"), fs::file_size(dir / "clip.mp4"));
  }
  EXPECT_THROW(render(m, dir / "bad.gif", o), casg::Error);  // audio only into .mp4
  o.audio.clear();
  EXPECT_THROW(render(m, dir / "bad.avi", o), casg::Error);
  int leftovers = 0;
  for (const auto& e : fs::directory_iterator(dir))
    leftovers += e.path().string().find(".tmp.") != std::string::npos;
  EXPECT_EQ(leftovers, 0);
  fs::remove_all(dir);
}
