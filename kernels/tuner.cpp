#include "kernels/tuner.hpp"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <limits>

#include "core/env.hpp"
#include "core/error.hpp"
#include "io/atomic_file.hpp"
#include "kernels/attention.hpp"
#include "kernels/conv1d.hpp"
#include "kernels/gemm.hpp"
#include "kernels/gemv_packed.hpp"
#include "kernels/vq.hpp"

namespace casg {
namespace {

// Bumped whenever the variants' meaning changes: older files are then ignored.
constexpr int kTuningFormat = 3;  // 2: conv1d and vq tiles; 3: attention's

using Json = nlohmann::json;

std::vector<float> ramp(int64_t n, float scale) {
  std::vector<float> v(static_cast<size_t>(n));
  for (int64_t i = 0; i < n; ++i) v[size_t(i)] = scale * float((i * 37) % 101 - 50) / 50.0f;
  return v;
}

double elapsed_us(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - since)
      .count();
}

// Best time per product of `record`, recorded `reps` times into one submission, over `rounds`
// submissions, after one submission that builds the pipelines (timed into `first`).
double best_us(Context& ctx, const std::function<void()>& record, int reps, int rounds,
               double& first) {
  const auto start = std::chrono::steady_clock::now();
  record();
  ctx.run();
  first = elapsed_us(start);
  double best = std::numeric_limits<double>::infinity();
  for (int r = 0; r < rounds; ++r) {
    for (int i = 0; i < reps; ++i) record();
    const auto t0 = std::chrono::steady_clock::now();
    ctx.run();
    best = std::min(best, elapsed_us(t0) / reps);
  }
  return best;
}

std::string dims(int64_t m, int64_t n, int64_t k) {
  return std::to_string(m) + "x" + std::to_string(n) + "x" + std::to_string(k);
}

// FNV-1a: a short stable name for the host's CPU description.
uint64_t fnv1a(const std::string& s) {
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return h;
}

std::string host_cpu() {
  std::ifstream in("/proc/cpuinfo");
  std::string line, model, flags;
  while (std::getline(in, line) && (model.empty() || flags.empty())) {
    if (model.empty() && line.rfind("model name", 0) == 0) model = line.substr(line.find(':') + 1);
    if (flags.empty() && line.rfind("flags", 0) == 0) flags = line.substr(line.find(':') + 1);
  }
  std::string out = model + "|" + flags;
  for (const char* var : {"LP_NATIVE_VECTOR_WIDTH", "GALLIUM_OVERRIDE_CPU_CAPS"}) {
    const char* v = std::getenv(var);
    out += std::string("|") + var + "=" + (v ? v : "");
  }
  return out;
}

Json to_json(const GemmVariant& v) {
  return {{"family", v.family == GemmFamily::shared_tiles ? "tiled" : "register"},
          {"texels", v.texels},
          {"rows", v.rows},
          {"groups", v.groups}};
}

Json to_json(const GemvVariant& v) { return {{"texels", v.texels}, {"rows", v.rows}}; }
Json to_json(const TileVariant& v) { return {{"rows", v.rows}, {"cols", v.cols}}; }

// A tile dimension, bounded so that an edited cache cannot ask for an absurd shader.
uint32_t positive(const Json& j, const char* key, int64_t most = 64) {
  const auto v = j.at(key).get<int64_t>();
  check(v >= 1 && v <= most,
        std::string(key) + " = " + std::to_string(v) + ", expected 1.." + std::to_string(most));
  return static_cast<uint32_t>(v);
}

GemmVariant gemm_from(const Json& j) {
  const auto family = j.at("family").get<std::string>();
  check(family == "register" || family == "tiled", "family '" + family + "'");
  return {family == "tiled" ? GemmFamily::shared_tiles : GemmFamily::register_tiles,
          j.at("texels").get<bool>(), positive(j, "rows"), positive(j, "groups")};
}

GemvVariant gemv_from(const Json& j) { return {j.at("texels").get<bool>(), positive(j, "rows")}; }
TileVariant tile_from(const Json& j, int64_t most_cols = 64) {
  return {positive(j, "rows"), positive(j, "cols", most_cols)};
}

// Times each tile of `candidates` on `record(tile)`, keeps the fastest in `chosen`.
void tune_tiles(Context& ctx, const std::string& op, const std::string& shape,
                const std::vector<TileVariant>& candidates, int rounds,
                const std::function<void(const TileVariant&)>& record, TileVariant& chosen,
                std::vector<TuningTrial>& trials) {
  double best = std::numeric_limits<double>::infinity();
  for (const TileVariant& v : candidates) {
    double first = 0;
    const double us = best_us(
        ctx, [&] { record(v); }, 1, rounds, first);
    trials.push_back({op, shape, v.name(), us, first});
    if (us < best) best = us, chosen = v;
  }
}

std::string gemv_key(WeightFormat f, size_t bucket) {
  return std::string(weight_format_name(f)) + "_m" + std::to_string(kGemvBuckets[bucket]);
}

constexpr WeightFormat kFormats[] = {WeightFormat::f32, WeightFormat::f16, WeightFormat::q8};

TuningSource g_source = TuningSource::defaults;

}  // namespace

TuningResult tune(Context& caller, const TuneOptions& s) {
  check(!caller.is_cpu(), "tune: the CPU backend has no kernel variants");
  Context ctx = Context::vulkan();
  const vk::DeviceInfo& info = ctx.device().info();
  TuningResult result;
  result.variants = default_variants(info);

  // The GEMM: A [m,k] against a weight in the GEMM layout [k,n].
  {
    Tensor a = ctx.from({s.gemm_m, s.k}, ramp(s.gemm_m * s.k, 1.0f));
    Tensor b = ctx.from({s.k, s.n}, ramp(s.k * s.n, 0.05f));
    Tensor c = ctx.zeros({s.gemm_m, s.n});
    const GemmArgs g{.M = s.gemm_m, .N = s.n, .K = s.k};
    double best = std::numeric_limits<double>::infinity();
    for (const GemmVariant& v : s.gemm_variants.empty() ? gemm_candidates(info) : s.gemm_variants) {
      KernelVariants kv = result.variants;
      kv.gemm = v;
      double first = 0;
      const double us = best_us(
          ctx, [&] { gemm(ctx, a, b, Tensor(), c, g, kv); }, s.gemm_reps, s.rounds, first);
      result.trials.push_back({"gemm", dims(s.gemm_m, s.n, s.k), v.name(), us, first});
      if (us < best) best = us, result.variants.gemm = v;
    }
  }
  // The GEMVs: each weight format and row bucket against an [n,k] weight.
  const auto w = ramp(s.gemv_n * s.gemv_k, 0.05f);
  Tensor w_f32 = ctx.from({s.gemv_n, s.gemv_k}, w);
  for (WeightFormat f : kFormats) {
    PackedMatrix packed;
    if (f != WeightFormat::f32)
      packed = pack_matrix(ctx, quantize(w.data(), s.gemv_n, s.gemv_k, f));
    for (size_t b = 0; b < kGemvBuckets.size(); ++b) {
      const int64_t m = kGemvBuckets[b];
      Tensor a = ctx.from({m, s.gemv_k}, ramp(m * s.gemv_k, 1.0f));
      Tensor c = ctx.zeros({m, s.gemv_n});
      const std::string op =
          std::string("gemv ") + weight_format_name(f) + " m" + std::to_string(m);
      double best = std::numeric_limits<double>::infinity();
      for (const GemvVariant& v : s.gemv_variants.empty() ? gemv_candidates() : s.gemv_variants) {
        KernelVariants kv = result.variants;
        kv.gemv_for(f, m) = v;
        const auto run = [&] {
          if (f == WeightFormat::f32)
            gemm(ctx, a, w_f32, Tensor(), c,
                 {.M = m, .N = s.gemv_n, .K = s.gemv_k, .trans_b = true}, kv);
          else
            gemv_packed(ctx, a, packed, Tensor(), c, {.M = m, .N = s.gemv_n, .K = s.gemv_k}, kv);
        };
        double first = 0;
        const double us = best_us(ctx, run, s.gemv_reps, s.rounds, first);
        result.trials.push_back({op, dims(m, s.gemv_n, s.gemv_k), v.name(), us, first});
        if (us < best) best = us, result.variants.gemv_for(f, m) = v;
      }
    }
  }
  {  // The speech encoder's conv1d, replicate-padded.
    const int64_t C = s.conv_channels, K = s.conv_kernel, T = s.conv_t;
    Tensor x = ctx.from({1, C, T}, ramp(C * T, 1.0f)),
           w = ctx.from({C, C, K}, ramp(C * C * K, 0.05f));
    Tensor y = ctx.zeros({1, C, T});
    const Conv1dArgs a{.pad_left = K / 2, .pad_right = K / 2, .padding = Padding::replicate};
    tune_tiles(
        ctx, "conv1d", std::to_string(C) + "ch k" + std::to_string(K) + " T=" + std::to_string(T),
        s.conv1d_variants.empty() ? conv1d_candidates() : s.conv1d_variants, s.rounds,
        [&](const TileVariant& v) { conv1d_forward(ctx, x, w, Tensor(), y, a, v); },
        result.variants.conv1d, result.trials);
  }
  {  // The SEM's code search.
    const auto codes = ramp(s.vq_codes * s.vq_dim, 0.05f);
    const VqCodebook cb = pack_codebook(ctx, codes.data(), s.vq_codes, s.vq_dim);
    Tensor x = ctx.from({s.vq_n, s.vq_dim}, ramp(s.vq_n * s.vq_dim, 1.0f)),
           idx = ctx.zeros({s.vq_n});
    tune_tiles(
        ctx, "vq", dims(s.vq_n, s.vq_codes, s.vq_dim),
        s.vq_variants.empty() ? vq_candidates() : s.vq_variants, s.rounds,
        [&](const TileVariant& v) { vq_search(ctx, x, cb, idx, nullptr, v); }, result.variants.vq,
        result.trials);
  }
  {  // The style encoder's self-attention core.
    const int64_t T = s.attn_t, E = s.attn_heads * s.attn_dim;
    Tensor q = ctx.from({1, T, E}, ramp(T * E, 1.0f)), k = ctx.from({1, T, E}, ramp(T * E, 0.5f));
    Tensor v = ctx.from({1, T, E}, ramp(T * E, 1.0f)), o = ctx.zeros({1, T, E});
    tune_tiles(
        ctx, "attention",
        std::to_string(s.attn_heads) + "x" + std::to_string(s.attn_dim) + " T=" + std::to_string(T),
        s.attention_variants.empty() ? attention_candidates() : s.attention_variants, s.rounds,
        [&](const TileVariant& t) {
          attention(ctx, q, k, v, s.attn_heads, Tensor(), false, o, 0.0f, t);
        },
        result.variants.attention, result.trials);
  }
  return result;
}

std::string tuning_key(const vk::DeviceInfo& device) {
  std::string key = device.uuid + "-" + std::to_string(device.driver_version);
  if (device.type == "cpu") {
    char hash[17];
    std::snprintf(hash, sizeof hash, "%016llx", static_cast<unsigned long long>(fnv1a(host_cpu())));
    key += std::string("-") + hash;
  }
  return key;
}

std::optional<std::filesystem::path> tuning_cache_path(const vk::DeviceInfo& device) {
  const char* xdg = std::getenv("XDG_CACHE_HOME");
  const char* home = std::getenv("HOME");
  if (!(xdg && *xdg) && !(home && *home)) return std::nullopt;
  const std::filesystem::path base =
      xdg && *xdg ? std::filesystem::path(xdg) : std::filesystem::path(home) / ".cache";
  return base / "casg" / "tuning" / (tuning_key(device) + ".json");
}

void write_tuning(const std::filesystem::path& path, const vk::DeviceInfo& device,
                  const TuningResult& r) {
  Json gemv = Json::object();
  for (WeightFormat f : kFormats)
    for (size_t b = 0; b < kGemvBuckets.size(); ++b)
      gemv[gemv_key(f, b)] = to_json(r.variants.gemv[size_t(f)][b]);
  Json trials = Json::array();
  for (const TuningTrial& t : r.trials)
    trials.push_back({{"op", t.op},
                      {"shape", t.shape},
                      {"variant", t.variant},
                      {"us", t.us},
                      {"first_us", t.first_us}});
  const Json j = {{"casg_tuning", kTuningFormat},
                  {"device", device.name},
                  {"key", tuning_key(device)},
                  {"gemm", to_json(r.variants.gemm)},
                  {"gemv", gemv},
                  {"conv1d", to_json(r.variants.conv1d)},
                  {"vq", to_json(r.variants.vq)},
                  {"attention", to_json(r.variants.attention)},
                  {"trials", trials}};
  std::error_code ec;
  std::filesystem::create_directories(path.parent_path(), ec);
  check(!ec, "tuning cache: cannot create " + path.parent_path().string() + ": " + ec.message());
  io::write_file_atomic(path, j.dump(1) + "\n");
}

std::optional<KernelVariants> read_tuning(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return std::nullopt;
  const std::string text = io::read_file(path);
  try {
    const Json j = Json::parse(text);
    if (j.at("casg_tuning").get<int>() != kTuningFormat) {
      std::fprintf(stderr,
                   "casg: %s is from another casg version; ignored (casg tune rewrites it)\n",
                   path.c_str());
      return std::nullopt;
    }
    KernelVariants v;
    v.gemm = gemm_from(j.at("gemm"));
    for (WeightFormat f : kFormats)
      for (size_t b = 0; b < kGemvBuckets.size(); ++b)
        v.gemv[size_t(f)][b] = gemv_from(j.at("gemv").at(gemv_key(f, b)));
    v.conv1d = tile_from(j.at("conv1d"));
    v.vq = tile_from(j.at("vq"));
    v.attention = tile_from(j.at("attention"), 512);  // cols: floats a lane, not a tile side
    return v;
  } catch (const std::exception& e) {
    fail(path.string() + ": not a casg tuning cache (" + e.what() +
         "); delete it or run casg tune to rewrite it");
  }
}

const char* tuning_source_name(TuningSource s) {
  switch (s) {
    case TuningSource::defaults:
      return "defaults";
    case TuningSource::cache:
      return "cache";
    case TuningSource::tuned:
      return "tuned";
  }
  return "?";
}

const KernelVariants& device_variants(Context& ctx) {
  // One device per process: its variants are chosen once, not at every product of a
  // generation's frame loop. (The CPU context never creates a device.)
  static const KernelVariants chosen = [&] {
    const bool tune_wanted = env_flag("CASG_TUNE");
    const vk::DeviceInfo& info = ctx.device().info();
    const auto path = tuning_cache_path(info);
    if (auto cached = path ? read_tuning(*path) : std::nullopt) {
      g_source = TuningSource::cache;
      cached->gemm.family = gemm_family_override(cached->gemm.family);
      return *cached;
    }
    if (!tune_wanted) return default_variants(info);
    std::fprintf(stderr, "casg: tuning the kernels for %s (CASG_TUNE=1) ...\n", info.name.c_str());
    const TuningResult r = tune(ctx);
    // Tuning without a cache is still tuning: this run uses the result, the next one tunes again.
    std::string unsaved;
    if (!path) {
      unsaved = "neither XDG_CACHE_HOME nor HOME is set for the tuning cache";
    } else {
      try {
        write_tuning(*path, info, r);
      } catch (const Error& e) {
        unsaved = e.what();
      }
    }
    if (unsaved.empty())
      std::fprintf(stderr, "casg: tuned; cache %s\n", path->c_str());
    else
      std::fprintf(stderr, "casg: warning: %s: the tuning serves this run only\n", unsaved.c_str());
    g_source = TuningSource::tuned;
    KernelVariants v = r.variants;
    v.gemm.family = gemm_family_override(v.gemm.family);
    return v;
  }();
  return chosen;
}

TuningSource variants_source() { return g_source; }

}  // namespace casg
