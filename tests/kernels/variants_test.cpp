// The kernel variants (kernels/variants.hpp): the per-device defaults, the GEMV row buckets,
// the names the tuner's cache and `casg bench` print, and what the tuner may time. That each
// variant computes the right product is the product tests' (test::variant_matrix).
#include "kernels/variants.hpp"

#include <cstdlib>
#include <set>
#include <string>

#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

// CASG_GEMM unset for one test, and put back as it was after it.
class WithoutGemmOverride {
 public:
  WithoutGemmOverride() {
    const char* saved = std::getenv("CASG_GEMM");
    if (saved) saved_ = saved;
    had_ = saved != nullptr;
    unsetenv("CASG_GEMM");
  }
  ~WithoutGemmOverride() {
    if (had_)
      setenv("CASG_GEMM", saved_.c_str(), 1);
    else
      unsetenv("CASG_GEMM");
  }

 private:
  std::string saved_;
  bool had_ = false;
};

// The defaults by device type; CASG_GEMM overrides the family; anything else is an error.
TEST(Variants, DefaultsByDeviceType) {
  vk::DeviceInfo gpu{.type = "discrete", .max_workgroup_invocations = 1024};
  vk::DeviceInfo cpu{.type = "cpu", .max_workgroup_invocations = 1024};
  vk::DeviceInfo small{.type = "integrated", .max_workgroup_invocations = 128};
  const WithoutGemmOverride unset;
  EXPECT_EQ(default_variants(gpu).gemm.family, GemmFamily::shared_tiles);
  EXPECT_EQ(default_variants(gpu).gemv_for(WeightFormat::q8, 1), (GemvVariant{false, 8}));
  EXPECT_EQ(default_variants(cpu).gemm, (GemmVariant{GemmFamily::register_tiles, true, 4, 16}));
  EXPECT_EQ(default_variants(cpu).gemv_for(WeightFormat::f32, 2), (GemvVariant{true, 8}));
  EXPECT_EQ(default_variants(cpu).gemv_for(WeightFormat::f16, 3), (GemvVariant{true, 8}));
  EXPECT_EQ(default_variants(gpu).gemv_for(WeightFormat::f32, 5), (GemvVariant{false, 4}));
  EXPECT_EQ(default_variants(small).gemm, (GemmVariant{GemmFamily::register_tiles, false, 16, 4}));
  setenv("CASG_GEMM", "tiled", 1);
  EXPECT_EQ(default_variants(cpu).gemm.family, GemmFamily::shared_tiles);
  EXPECT_THROW(default_variants(small), Error);  // 128 invocations: the tiled kernel cannot run
  setenv("CASG_GEMM", "register", 1);
  EXPECT_EQ(default_variants(gpu).gemm.family, GemmFamily::register_tiles);
  setenv("CASG_GEMM", "fast", 1);
  EXPECT_THROW(default_variants(gpu), Error);
}

// A product of M rows runs on the smallest compiled bucket >= M; more than 8 is an error.
TEST(Variants, GemvBucketsTakeTheSmallestThatFits) {
  const int want[] = {0, 0, 1, 2, 2, 3, 3, 3, 3};  // rows 0 .. 8
  for (int64_t rows = 1; rows <= 8; ++rows) {
    EXPECT_EQ(gemv_bucket(rows), want[rows]) << rows;
    EXPECT_GE(kGemvBuckets[size_t(gemv_bucket(rows))], rows);
  }
  EXPECT_THROW(gemv_bucket(9), Error);
  KernelVariants v;
  v.gemv_for(WeightFormat::q8, 3) = {true, 2};  // bucket 4 of q8, and nothing else
  EXPECT_EQ(v.gemv_for(WeightFormat::q8, 4), (GemvVariant{true, 2}));
  EXPECT_EQ(v.gemv_for(WeightFormat::q8, 2), GemvVariant{});
  EXPECT_EQ(v.gemv_for(WeightFormat::f16, 3), GemvVariant{});
}

TEST(Variants, NamesSayWhatRuns) {
  EXPECT_EQ((GemmVariant{GemmFamily::register_tiles, false, 16, 4}).name(), "register 16x4");
  EXPECT_EQ((GemmVariant{GemmFamily::register_tiles, true, 8, 16}).name(), "register texels 8x16");
  EXPECT_EQ((GemmVariant{GemmFamily::shared_tiles, false, 16, 4}).name(), "tiled");
  EXPECT_EQ((GemvVariant{false, 8}).name(), "storage 8 rows");
  EXPECT_EQ((GemvVariant{true, 4}).name(), "texels 4 rows");
  EXPECT_EQ((TileVariant{32, 4}).name(), "32x4");
}

// The tuner times distinct candidates, offers the tiled GEMM only where it can run, and keeps
// every device default among them.
TEST(Variants, CandidatesAreDistinctAndIncludeTheDefaults) {
  const WithoutGemmOverride unset;
  vk::DeviceInfo gpu{.type = "discrete", .max_workgroup_invocations = 1024};
  vk::DeviceInfo cpu{.type = "cpu", .max_workgroup_invocations = 1024};
  vk::DeviceInfo small{.type = "integrated", .max_workgroup_invocations = 128};
  const auto names = [](const auto& list) {
    std::set<std::string> out;
    for (const auto& v : list) out.insert(v.name());
    EXPECT_EQ(out.size(), list.size()) << "a candidate is listed twice";
    return out;
  };
  for (const vk::DeviceInfo* d : {&gpu, &cpu, &small}) {
    const auto gemms = names(gemm_candidates(*d));
    EXPECT_EQ(gemms.count("tiled"), d == &small ? 0u : 1u) << d->type;
    if (d != &small) EXPECT_EQ(gemms.count(default_variants(*d).gemm.name()), 1u) << d->type;
  }
  const auto gemvs = names(gemv_candidates());
  for (const vk::DeviceInfo* d : {&gpu, &cpu})
    for (int64_t rows = 1; rows <= 8; ++rows)
      EXPECT_EQ(gemvs.count(default_variants(*d).gemv_for(WeightFormat::f32, rows).name()), 1u);
  const KernelVariants c = default_variants(cpu), g = default_variants(gpu);
  EXPECT_EQ(names(conv1d_candidates()).count(c.conv1d.name()), 1u);
  for (const TileVariant& t : {c.vq, g.vq}) EXPECT_EQ(names(vq_candidates()).count(t.name()), 1u);
  for (const TileVariant& t : vq_candidates()) EXPECT_GE(t.cols, 4u);  // the loop-limit floor
  for (const TileVariant& t : {c.attention, g.attention})
    EXPECT_EQ(names(attention_candidates()).count(t.name()), 1u);
}

}  // namespace
}  // namespace casg
