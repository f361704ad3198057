#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "train/plot.hpp"

namespace fs = std::filesystem;

TEST(Plot, DrawsPngFromLog) {
  const fs::path d = fs::temp_directory_path() / ("casg_plot_test_" + std::to_string(::getpid()));
  fs::create_directories(d);
  {
    std::ofstream o(d / "log.jsonl");
    for (int i = 1; i <= 50; ++i)
      o << "{\"stage\":\"sem\",\"split\":\"train\",\"iter\":" << i << ",\"loss\":" << 10.0 / i
        << "}\n";
    o << "{\"stage\":\"sem\",\"split\":\"val\",\"iter\":0,\"loss\":12}\n{\"stage\":\"sem\","
         "\"split\":\"val\",\"iter\":50,\"loss\":0.4}\n";
    o << "{\"stage\":\"gen\",\"split\":\"train\",\"iter\":1,\"loss\":3}\n{\"stage\":\"gen\","
         "\"split\":\"train\",\"iter\":2,\"loss\":2}\n";
    o << "{\"torn";  // a torn last line is skipped
  }
  const auto series = casg::train::read_log(d / "log.jsonl");
  ASSERT_EQ(series.size(), 2u);
  EXPECT_EQ(series.at("sem").at("train").x.size(), 50u);
  EXPECT_EQ(series.at("sem").at("val").y.back(), 0.4);
  const casg::motion::Image img = casg::train::plot_log(d / "log.jsonl", 400, 200);
  EXPECT_EQ(img.width(), 800);
  casg::train::write_png(d / "loss.png", img);
  std::ifstream in(d / "loss.png", std::ios::binary);
  std::string s((std::istreambuf_iterator<char>(in)), {});
  ASSERT_GT(s.size(), 100u);
  EXPECT_EQ(s.substr(1, 3), "PNG");
  // Not blank: some pixels are not white.
  int dark = 0;
  for (size_t i = 0; i < img.pixels().size(); ++i) dark += img.pixels()[i] < 200;
  EXPECT_GT(dark, 500);
  fs::remove_all(d);
}
