#include "kernels/tuner.hpp"

#include <cstdlib>
#include <fstream>
#include <map>

#include "io/atomic_file.hpp"
#include "tests/cli_run.hpp"
#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

namespace fs = std::filesystem;

fs::path scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("casg_tuner_" + std::to_string(getpid()));
  fs::create_directories(dir);
  return dir / name;
}

// Variants no device type defaults to, so reading them back shows the file was used.
KernelVariants unusual() {
  KernelVariants v = default_variants(vk::Device::get().info());
  v.gemm = {GemmFamily::register_tiles, false, 4, 8};
  v.gemv_for(WeightFormat::q8, 1) = {false, 2};
  v.gemv_for(WeightFormat::f16, 8) = {true, 1};
  v.conv1d = {8, 2};
  v.vq = {16, 8};
  v.attention = {8, 128};
  return v;
}

TEST(Tuner, CacheRoundTripsEveryChoice) {
  const vk::DeviceInfo& info = vk::Device::get().info();
  const fs::path path = scratch("round_trip.json");
  TuningResult r{unusual(), {{"gemm", "4x4x4", "register 4x8", 12.5, 900.0}}};
  write_tuning(path, info, r);
  const auto back = read_tuning(path);
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(*back, r.variants);
  EXPECT_FALSE(read_tuning(scratch("absent.json")).has_value());
}

TEST(Tuner, AMalformedCacheIsAnErrorNamingIt) {
  const fs::path path = scratch("broken.json");
  for (const char* text : {"{", "{\"casg_tuning\": 3}", "[1, 2]",
                           "{\"casg_tuning\": 3, \"gemm\": {\"family\": \"register\", \"texels\": "
                           "false, \"rows\": 0, \"groups\": 4}, \"gemv\": {}}"}) {
    io::write_file_atomic(path, text);
    try {
      read_tuning(path);
      ADD_FAILURE() << "accepted " << text;
    } catch (const Error& e) {
      const std::string m = e.what();
      EXPECT_EQ(m.rfind(path.string() + ": not a casg tuning cache", 0), 0u) << m;
      EXPECT_NE(m.find("run casg tune"), std::string::npos) << m;
    }
  }
  // Another format version is ignored (with a notice), not an error: version 1 had no conv1d
  // and vq tiles, version 2 no attention tile.
  for (const char* other :
       {"{\"casg_tuning\": 999}", "{\"casg_tuning\": 1}", "{\"casg_tuning\": 2}"}) {
    io::write_file_atomic(path, other);
    EXPECT_FALSE(read_tuning(path).has_value()) << other;
  }
}

TEST(Tuner, TheKeyNamesTheDeviceAndDriverAndForCpuDevicesTheHost) {
  vk::DeviceInfo gpu{.type = "discrete", .driver_version = 7, .uuid = "00ff"};
  EXPECT_EQ(tuning_key(gpu), "00ff-7");
  vk::DeviceInfo cpu{.type = "cpu", .driver_version = 7, .uuid = "00ff"};
  const std::string key = tuning_key(cpu);
  EXPECT_EQ(key.rfind("00ff-7-", 0), 0u);
  EXPECT_EQ(key.size(), std::string("00ff-7-").size() + 16);
  // lavapipe's code follows LP_NATIVE_VECTOR_WIDTH: another width is another key.
  const char* saved = std::getenv("LP_NATIVE_VECTOR_WIDTH");
  const std::string restore = saved ? saved : "";
  setenv("LP_NATIVE_VECTOR_WIDTH", "128", 1);
  EXPECT_NE(tuning_key(cpu), key);
  if (saved)
    setenv("LP_NATIVE_VECTOR_WIDTH", restore.c_str(), 1);
  else
    unsetenv("LP_NATIVE_VECTOR_WIDTH");
  const char* xdg = std::getenv("XDG_CACHE_HOME");
  const char* home = std::getenv("HOME");
  const std::string saved_xdg = xdg ? xdg : "", saved_home = home ? home : "";
  setenv("XDG_CACHE_HOME", "/somewhere", 1);
  EXPECT_EQ(tuning_cache_path(gpu), fs::path("/somewhere/casg/tuning/00ff-7.json"));
  unsetenv("XDG_CACHE_HOME");
  setenv("HOME", "/home/u", 1);
  EXPECT_EQ(tuning_cache_path(gpu), fs::path("/home/u/.cache/casg/tuning/00ff-7.json"));
  unsetenv("HOME");  // an embedding process may have neither: no cache, not an error
  EXPECT_FALSE(tuning_cache_path(gpu).has_value());
  if (xdg) setenv("XDG_CACHE_HOME", saved_xdg.c_str(), 1);
  if (home) setenv("HOME", saved_home.c_str(), 1);
}

// Small products and two candidates each (a pipeline of the model's register tile takes
// seconds to build on lavapipe): every trial is timed and the fastest of each op is chosen.
TEST(Tuner, ChoosesTheFastestTrialOfEachOp) {
  Context ctx = Context::vulkan();
  TuneOptions o;
  o.gemm_m = 16, o.n = 64, o.k = 64, o.gemv_n = 64, o.gemv_k = 64;
  o.gemm_reps = o.gemv_reps = 1, o.rounds = 2;
  o.gemm_variants = {{GemmFamily::register_tiles, false, 1, 1},
                     {GemmFamily::register_tiles, true, 1, 1}};
  o.gemv_variants = {{false, 2}, {true, 4}};
  o.conv_channels = 8, o.conv_kernel = 3, o.conv_t = 40, o.vq_n = 20, o.vq_codes = 24, o.vq_dim = 8;
  o.conv1d_variants = {{8, 2}, {16, 4}};
  o.vq_variants = {{4, 4}, {8, 8}};
  o.attn_heads = 2, o.attn_dim = 8, o.attn_t = 20;
  o.attention_variants = {{1, 32}, {8, 64}};
  const TuningResult r = tune(ctx, o);
  // the GEMM, 3 formats x 4 row buckets of GEMV, conv1d, vq, attention
  ASSERT_EQ(r.trials.size(), 2u + 3 * 4 * 2 + 2 + 2 + 2);
  std::map<std::string, const TuningTrial*> fastest;
  for (const TuningTrial& t : r.trials) {
    EXPECT_GT(t.us, 0.0) << t.op;
    EXPECT_GT(t.first_us, 0.0) << t.op;  // no order: a warm Mesa cache makes the first run fast
    if (!fastest.count(t.op) || t.us < fastest[t.op]->us) fastest[t.op] = &t;
  }
  EXPECT_EQ(fastest["gemm"]->variant, r.variants.gemm.name());
  EXPECT_EQ(fastest["gemv q8 m4"]->variant, r.variants.gemv_for(WeightFormat::q8, 4).name());
  EXPECT_EQ(fastest["gemv f32 m1"]->variant, r.variants.gemv_for(WeightFormat::f32, 1).name());
  EXPECT_EQ(fastest["conv1d"]->variant, r.variants.conv1d.name());
  EXPECT_EQ(fastest["vq"]->variant, r.variants.vq.name());
  EXPECT_EQ(fastest["attention"]->variant, r.variants.attention.name());
}

// A process reads the cache of its device: `casg bench kernels` reports the variant that ran.
TEST(Tuner, AProcessRunsTheVariantsOfItsCache) {
  const fs::path home = scratch("xdg");
  const vk::DeviceInfo& info = vk::Device::get().info();
  const std::string env = "XDG_CACHE_HOME=" + home.string();
  const char* saved = std::getenv("XDG_CACHE_HOME");
  const std::string restore = saved ? saved : "";
  setenv("XDG_CACHE_HOME", home.c_str(), 1);
  const fs::path cache = *tuning_cache_path(info);
  write_tuning(cache, info, {unusual(), {}});
  const auto run = test::run_casg("bench kernels --filter gemv_q8 --reps 1 --rounds 1", env);
  EXPECT_EQ(run.status, 0) << run.output;
  EXPECT_NE(run.output.find("storage 2 rows"), std::string::npos) << run.output;
  const auto vq = test::run_casg("bench kernels --filter vq --reps 1 --rounds 1", env);
  EXPECT_EQ(vq.status, 0) << vq.output;
  EXPECT_NE(vq.output.find("16x8"), std::string::npos) << vq.output;

  io::write_file_atomic(cache, "not json");
  const auto bad = test::run_casg("bench kernels --filter gemv_q8 --reps 1 --rounds 1", env);
  EXPECT_NE(bad.status, 0);
  EXPECT_NE(bad.output.find(cache.string() + ": not a casg tuning cache"), std::string::npos)
      << bad.output;
  fs::remove_all(home);
  if (saved)
    setenv("XDG_CACHE_HOME", restore.c_str(), 1);
  else
    unsetenv("XDG_CACHE_HOME");
}

}  // namespace
}  // namespace casg
