#include "kernels/variants.hpp"

#include <cstdlib>

#include "core/error.hpp"

namespace casg {

std::string GemmVariant::name() const {
  if (family == GemmFamily::shared_tiles) return "tiled";
  return std::string("register ") + (texels ? "texels " : "") + std::to_string(rows) + "x" +
         std::to_string(groups);
}

std::string GemvVariant::name() const {
  return std::string(texels ? "texels " : "storage ") + std::to_string(rows) + " rows";
}

std::string TileVariant::name() const { return std::to_string(rows) + "x" + std::to_string(cols); }

int gemv_bucket(int64_t rows) {
  for (size_t b = 0; b < kGemvBuckets.size(); ++b)
    if (rows <= kGemvBuckets[b]) return static_cast<int>(b);
  fail("gemv: " + std::to_string(rows) + " rows; the GEMV kernels take at most 8");
}

GemmFamily gemm_family_override(GemmFamily fallback) {
  const char* env = std::getenv("CASG_GEMM");
  const std::string want = env ? env : "";
  if (want == "register") return GemmFamily::register_tiles;
  if (want == "tiled") return GemmFamily::shared_tiles;
  check(want.empty(), "CASG_GEMM=" + want + ": expected register or tiled");
  return fallback;
}

KernelVariants default_variants(const vk::DeviceInfo& device) {
  const bool cpu = device.type == "cpu";
  const bool tiled_fits = device.max_workgroup_invocations >= kTiledGemmInvocations;
  KernelVariants v;
  v.gemm = cpu ? GemmVariant{GemmFamily::register_tiles, true, 4, 16}
               : GemmVariant{tiled_fits ? GemmFamily::shared_tiles : GemmFamily::register_tiles,
                             false, 16, 4};
  v.gemm.family = gemm_family_override(v.gemm.family);
  check(v.gemm.family != GemmFamily::shared_tiles || tiled_fits, [&] {
    return "CASG_GEMM=tiled: the tiled GEMM needs " + std::to_string(kTiledGemmInvocations) +
           " invocations per workgroup, " + device.name + " allows " +
           std::to_string(device.max_workgroup_invocations);
  });
  for (auto& by_bucket : v.gemv)
    for (size_t b = 0; b < by_bucket.size(); ++b)
      by_bucket[b] = {cpu, cpu || kGemvBuckets[b] <= 2 ? 8u : 4u};
  if (cpu) v.vq = {16, 4}, v.attention = {16, 128};
  return v;
}

std::vector<GemmVariant> gemm_candidates(const vk::DeviceInfo& device) {
  std::vector<GemmVariant> out;
  // Tiles of at most 64 vec4 accumulators per lane: llvmpipe takes 6-9 s to compile one of those
  // and 24-28 s one of 128 (16 x 8, 8 x 16, 4 x 32; once per machine, then Mesa's shader cache
  // has it) for at most 15 % more speed (docs/BENCHMARKS.md "Kernel variants").
  for (bool texels : {false, true})
    for (auto [rows, groups] :
         {std::pair<uint32_t, uint32_t>{16, 4}, {8, 8}, {4, 16}, {8, 4}, {4, 8}})
      out.push_back({GemmFamily::register_tiles, texels, rows, groups});
  if (device.max_workgroup_invocations >= kTiledGemmInvocations)
    out.push_back({GemmFamily::shared_tiles, false, 16, 4});
  return out;
}

std::vector<GemvVariant> gemv_candidates() {
  std::vector<GemvVariant> out;
  for (bool texels : {false, true})
    for (uint32_t rows : {2u, 4u, 8u}) out.push_back({texels, rows});
  return out;
}

std::vector<TileVariant> conv1d_candidates() {
  std::vector<TileVariant> out;
  for (uint32_t rows : {8u, 16u, 32u})
    for (uint32_t cols : {2u, 4u, 8u})
      if (rows * cols <= 128) out.push_back({rows, cols});
  return out;
}

std::vector<TileVariant> vq_candidates() {
  std::vector<TileVariant> out;
  for (uint32_t rows : {4u, 8u, 16u})
    for (uint32_t cols : {4u, 8u}) out.push_back({rows, cols});
  return out;
}

std::vector<TileVariant> attention_candidates() {
  // 1 to 16 query rows; a budget that lets the models' head dim of 64 take them at 8 lanes.
  return {{1, 32}, {2, 32}, {4, 32}, {8, 64}, {16, 128}};
}

}  // namespace casg
