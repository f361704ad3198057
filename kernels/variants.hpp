#pragma once
// The choices the GPU product kernels offer, which no single setting wins on every device
// (docs/BENCHMARKS.md "Kernel variants"): which kernel family, register tile shape, whether the
// weight is read through a texel buffer or with storage loads, outputs per workgroup.
// kernels/tuner.hpp picks them per device: from its cache, by timing (casg tune), or the
// per-device-type default below.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "kernels/weight_format.hpp"
#include "runtime/device.hpp"

namespace casg {

// The GEMM kernel families:
//   register_tiles: gemm.comp, one subgroup per workgroup, each lane a register tile of `rows`
//     rows x `groups` vec4 column groups (products with a vec4-aligned B [K,N]; gradients' layouts
//     keep gemm.comp's 16 x 4 and 16 x 8), no shared memory: how llvmpipe runs compute fastest;
//     with `texels`, B is read through a texel buffer where its buffer allows.
//   shared_tiles: gemm_tiled.comp, 16 x 16 workgroups staging 64 x 64 tiles in shared memory,
//     what discrete GPUs need; it needs 256 invocations per workgroup.
// Products of few rows against a B stored [N,K] take the GEMV kernels in both (GemvVariant).
enum class GemmFamily { register_tiles, shared_tiles };
constexpr uint32_t kTiledGemmInvocations = 256;  // gemm_tiled.comp's workgroup

struct GemmVariant {
  GemmFamily family = GemmFamily::register_tiles;
  bool texels = false;
  uint32_t rows = 16, groups = 4;
  std::string name() const;  // "register 16x4", "register texels 8x16", "tiled"
  bool operator==(const GemmVariant&) const = default;
};

// The GEMV kernels (gemv.comp, gemv_packed.comp): the [N,K] weight through a texel buffer or
// storage loads, and `rows` outputs per workgroup.
struct GemvVariant {
  bool texels = false;
  uint32_t rows = 8;
  std::string name() const;  // "storage 8 rows", "texels 4 rows"
  bool operator==(const GemvVariant&) const = default;
};

// The register tile of the one-subgroup kernels that are not GEMMs: conv1d.comp's forward
// (`rows` output channels a workgroup at most, fewer for a smaller group; `cols` output steps a
// lane at most, fewer for a short output), vq_search.comp (`rows` rows of x a workgroup, `cols`
// codes a lane per tile) and attention.comp (`rows` query rows a workgroup at most, `cols` the
// most floats of query and of accumulator a lane holds: query rows x ceil(head dim / lanes)).
struct TileVariant {
  uint32_t rows = 8, cols = 4;
  std::string name() const;  // "32x4"
  bool operator==(const TileVariant&) const = default;
};

// The GEMV kernels are compiled for 1, 2, 4 and 8 rows of A: a product of M rows runs on the
// smallest bucket >= M.
constexpr std::array<int64_t, 4> kGemvBuckets = {1, 2, 4, 8};
int gemv_bucket(int64_t rows);  // index into kGemvBuckets; rows in 1..8

// One device's choices.
struct KernelVariants {
  GemmVariant gemm;
  std::array<std::array<GemvVariant, kGemvBuckets.size()>, 3> gemv;  // by WeightFormat, bucket
  TileVariant conv1d{32, 4}, vq{8, 4}, attention{4, 32};
  const GemvVariant& gemv_for(WeightFormat f, int64_t rows) const {
    return gemv[static_cast<size_t>(f)][static_cast<size_t>(gemv_bucket(rows))];
  }
  GemvVariant& gemv_for(WeightFormat f, int64_t rows) {
    return gemv[static_cast<size_t>(f)][static_cast<size_t>(gemv_bucket(rows))];
  }
  bool operator==(const KernelVariants&) const = default;
};

// Without a tuned entry, by device type (measured on lavapipe at 256 and 512 bits, AVX2 and
// AVX-512; GPUs unmeasured, so their default is the conventional one):
//   cpu: register tiles 4 x 16 reading B as texels; GEMV through texels, 8 outputs per
//        workgroup (the tuner's winners at 256 bits with AVX2 and with AVX-512);
//   others: shared tiles when the device allows 256 invocations per workgroup, else register
//        16 x 4; GEMV with storage loads, 8 outputs per workgroup for 1-2 rows, 4 for 4-8.
//   every device: conv1d 32 channels x 4 steps (chosen by hand before the tuner timed it);
//   cpu: VQ 16 rows x 4 codes, attention 16 query rows within 128 floats a lane (the tuner's
//        winners at 256 bits with AVX2 and AVX-512, and at 512 bits; docs/BENCHMARKS.md);
//   others: VQ 8 x 4, attention 4 query rows within 32 floats (the hand-chosen tiles).
// CASG_GEMM=register|tiled overrides the family (any other value throws).
KernelVariants default_variants(const vk::DeviceInfo& device);
GemmFamily gemm_family_override(GemmFamily fallback);  // CASG_GEMM, else fallback

// What the tuner times: every variant each device may run (shared tiles only where allowed).
std::vector<GemmVariant> gemm_candidates(const vk::DeviceInfo& device);
std::vector<GemvVariant> gemv_candidates();
std::vector<TileVariant> conv1d_candidates();
// Never fewer than 4 codes a lane: fewer would lengthen vq_search's loops past what lavapipe's
// loop limit lets the default take (kernels/vq.cpp).
std::vector<TileVariant> vq_candidates();
std::vector<TileVariant> attention_candidates();

}  // namespace casg
