#pragma once
// The kernel tuner: which KernelVariants (kernels/variants.hpp) run fastest on this device.
// `casg tune`, or the first product of a process with CASG_TUNE=1 and no cache, times every
// candidate on the products the models run (TuneOptions) and writes the winners to a cache file
// for the device; later processes read it. Without a cache: default_variants(), by device type.
//
// The cache is $XDG_CACHE_HOME/casg/tuning/<key>.json (XDG_CACHE_HOME defaults to ~/.cache).
// Its key is the device UUID and driver version and, for a CPU device (lavapipe, whose code
// depends on the host CPU and on LP_NATIVE_VECTOR_WIDTH / GALLIUM_OVERRIDE_CPU_CAPS), a hash of
// the host CPU model and those variables. A file of another format version is ignored, with a
// notice; an unreadable or malformed one is an error naming it.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "kernels/context.hpp"
#include "kernels/variants.hpp"

namespace casg {

// One timed candidate.
struct TuningTrial {
  std::string op;       // "gemm", "gemv f32 m1", "gemv q8 m4", "conv1d", "vq", "attention"
  std::string shape;    // "256x1024x1024"
  std::string variant;  // GemmVariant / GemvVariant / TileVariant name()
  double us = 0;        // best of the rounds, per product
  double first_us = 0;  // the first submission: building the pipeline, then one product
};

struct TuningResult {
  KernelVariants variants;
  std::vector<TuningTrial> trials;
};

// The products the tuner times: a GEMM of gemm_m x n x k (a GRU input projection of 256 frames
// by default), GEMVs of each row bucket against a gemv_n x gemv_k weight (a GRU step's), the
// speech encoder's conv1d (conv_channels -> conv_channels, kernel conv_kernel, conv_t steps), a
// VQ search (vq_n rows against vq_codes codes of vq_dim) and the style encoder's self-attention
// (attn_heads heads of attn_dim over attn_t steps), on the candidates of kernels/variants.hpp
// unless these lists name others.
struct TuneOptions {
  std::vector<GemmVariant> gemm_variants;
  std::vector<GemvVariant> gemv_variants;
  std::vector<TileVariant> conv1d_variants, vq_variants, attention_variants;
  int64_t gemm_m = 256, n = 1024, k = 1024;
  int64_t gemv_n = 3072, gemv_k = 1024;
  int64_t conv_channels = 64, conv_kernel = 31, conv_t = 512;
  int64_t vq_n = 1024, vq_codes = 512, vq_dim = 256;
  int64_t attn_heads = 4, attn_dim = 64, attn_t = 256;
  // Products per submission (the GEMVs' are short: more of them amortise the submission);
  // submissions, the best kept.
  int gemm_reps = 2, gemv_reps = 8, rounds = 3;
};

// Times every candidate on ctx's device (a context of its own, so nothing a caller recorded
// is submitted early).
TuningResult tune(Context& ctx, const TuneOptions& shapes = {});

std::string tuning_key(const vk::DeviceInfo& device);
// nullopt when neither XDG_CACHE_HOME nor HOME is set (an embedding process may have neither):
// then no cache is read or written.
std::optional<std::filesystem::path> tuning_cache_path(const vk::DeviceInfo& device);
// The cache file, written whole (temp file, then rename).
void write_tuning(const std::filesystem::path& path, const vk::DeviceInfo& device,
                  const TuningResult& result);
// nullopt if the file does not exist or is of another format version (with a notice on stderr).
std::optional<KernelVariants> read_tuning(const std::filesystem::path& path);

enum class TuningSource { defaults, cache, tuned };
const char* tuning_source_name(TuningSource s);  // "defaults", "cache", "tuned"

// The variants of the process's device, chosen at the first call: the cache, else (CASG_TUNE=1)
// tuning now and writing the cache, else the defaults. Where they came from: variants_source().
const KernelVariants& device_variants(Context& ctx);
TuningSource variants_source();

}  // namespace casg
