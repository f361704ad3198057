// Normalisation statistics: per-dimension and grouped std, skipped edges, save/load.
#include <gtest/gtest.h>

#include <filesystem>

#include "core/error.hpp"
#include "io/atomic_file.hpp"
#include "motion/normalization.hpp"

using namespace casg::motion;
namespace fs = std::filesystem;

TEST(MotionNormalization, PerDimensionAndGrouped) {
  const FeatureLayout L = FeatureLayout::encoder(1);  // 21 dims
  const int T = 10;
  std::vector<float> data(T * L.dims, 0.0f);
  for (int f = 0; f < T; ++f) {
    data[f * L.dims + 0] = float(f);        // root_velocity x: 0..9
    data[f * L.dims + 1] = float(2 * f);    // root_velocity y
    data[f * L.dims + L.positions] = 5.0f;  // constant
  }
  StatsAccumulator acc(L, 2);  // uses frames 2..7
  acc.add(data.data(), T);
  EXPECT_EQ(acc.count(), 6);
  const NormStats per = acc.finish(StdMode::PerDimension);
  EXPECT_NEAR(per.mean[0], 4.5, 1e-6);
  EXPECT_NEAR(per.std[0], std::sqrt(17.5 / 6), 1e-5);  // population std of 2..7
  EXPECT_NEAR(per.std[1], 2 * std::sqrt(17.5 / 6), 1e-5);
  EXPECT_NEAR(per.std[L.positions], 1e-10, 1e-12);
  // Grouped: root_velocity's 3 dims share the std of all 18 values {f, 2f, 0}.
  const NormStats grouped = acc.finish(StdMode::Grouped);
  std::vector<double> vals;
  for (int f = 2; f < 8; ++f) vals.insert(vals.end(), {double(f), 2.0 * f, 0.0});
  double mean = 0, var = 0;
  for (double v : vals) mean += v / vals.size();
  for (double v : vals) var += (v - mean) * (v - mean) / vals.size();
  for (int d = 0; d < 3; ++d) EXPECT_NEAR(grouped.std[d], std::sqrt(var), 1e-5);
  EXPECT_NEAR(grouped.mean[1], 9.0, 1e-6);  // the mean stays per dimension

  std::vector<float> copy = data;
  normalize(copy.data(), T, per);
  EXPECT_NEAR(copy[5 * L.dims], (5 - 4.5) / per.std[0], 1e-5);
  denormalize(copy.data(), T, per);
  for (size_t i = 0; i < data.size(); ++i) EXPECT_NEAR(copy[i], data[i], 1e-5);
}

TEST(MotionNormalization, SaveAndLoadExactly) {
  const FeatureLayout L = FeatureLayout::prediction(2);
  std::vector<float> data(20 * L.dims);
  for (size_t i = 0; i < data.size(); ++i) data[i] = std::sin(float(i) * 0.37f) * 3.3f;
  StatsAccumulator acc(L);
  acc.add(data.data(), 20);
  const NormStats s = acc.finish(StdMode::Grouped);
  const fs::path p =
      fs::temp_directory_path() / ("casg_stats_" + std::to_string(::getpid()) + ".json");
  save_stats(p, s);
  const NormStats back = load_stats(p);
  EXPECT_EQ(back.mean, s.mean);
  EXPECT_EQ(back.std, s.std);
  EXPECT_EQ(back.mode, StdMode::Grouped);
  EXPECT_EQ(back.layout, "prediction");
  casg::io::write_file_atomic(p,
                              "{\"format\": \"casg-norm-stats\", \"version\": 1, \"mode\": \"x\"}");
  EXPECT_THROW(load_stats(p), casg::Error);
  fs::remove(p);
}
