#include "model/hf_config.hpp"

#include <cmath>
#include <random>
#include <sstream>

#include "core/error.hpp"
#include "io/atomic_file.hpp"
#include "io/json_value.hpp"
#include "kernels/gemm.hpp"

namespace casg::model {

nlohmann::json read_json_file(const std::filesystem::path& path) {
  const std::string text = io::read_file(path);
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    fail(path.string() + ": bad JSON: " + e.what());
  }
}

void JsonFields::bad(const std::string& key, const std::string& what) const {
  fail(file_ + ": '" + key + "' " + what);
}

// Typed values through io::json_as, the one rule for casg's JSON (exact type, in range, finite).
std::string JsonFields::where(const std::string& key) const { return file_ + ": '" + key + "'"; }

int64_t JsonFields::integer(const std::string& key, int64_t def) const {
  return has(key) ? io::json_as<int64_t>(j_[key], where(key)) : def;
}

double JsonFields::number(const std::string& key, double def) const {
  return has(key) ? io::json_as<double>(j_[key], where(key)) : def;
}

int64_t JsonFields::integer_in(const std::string& key, int64_t def, int64_t lo, int64_t hi) const {
  const int64_t v = integer(key, def);
  if (v < lo || v > hi)
    bad(key,
        "is " + std::to_string(v) + ", must be " + std::to_string(lo) + "-" + std::to_string(hi));
  return v;
}

double JsonFields::number_in(const std::string& key, double def, double lo, double hi) const {
  const double v = number(key, def);
  if (!std::isfinite(v) || v < lo || v > hi) {
    std::ostringstream s;
    s << "is " << v << ", must be " << lo << "-" << hi;
    bad(key, s.str());
  }
  return v;
}

bool JsonFields::boolean(const std::string& key, bool def) const {
  return has(key) ? io::json_as<bool>(j_[key], where(key)) : def;
}

std::string JsonFields::string(const std::string& key, const std::string& def) const {
  return has(key) ? io::json_as<std::string>(j_[key], where(key)) : def;
}

std::vector<int64_t> JsonFields::integers(const std::string& key,
                                          const std::vector<int64_t>& def) const {
  if (!has(key)) return def;
  const auto& v = j_[key];
  if (!v.is_array()) bad(key, "must be a list of integers");
  std::vector<int64_t> out;
  for (const auto& e : v) out.push_back(io::json_as<int64_t>(e, where(key) + " (an entry)"));
  return out;
}

JsonFields JsonFields::sub(const std::string& key) const {
  if (!has(key)) return JsonFields(nlohmann::json::object(), file_);
  if (!j_[key].is_object()) bad(key, "must be an object");
  return JsonFields(j_[key], file_ + ":" + key);
}

std::filesystem::path find_weight_file(const std::filesystem::path& dir) {
  for (const char* name : {"model.safetensors", "pytorch_model.bin"}) {
    const auto p = dir / name;
    if (std::filesystem::exists(p)) return p;
  }
  if (std::filesystem::exists(dir / "model.safetensors.index.json") ||
      std::filesystem::exists(dir / "pytorch_model.bin.index.json"))
    fail(dir.string() + ": sharded checkpoints are not supported; merge the shards into one file");
  fail(dir.string() + ": no model.safetensors or pytorch_model.bin");
}

Activation activation_from_name(const std::string& name, const std::string& where) {
  if (name == "gelu") return Activation::gelu;
  if (name == "quick_gelu") return Activation::quick_gelu;
  if (name == "relu") return Activation::relu;
  if (name == "sigmoid") return Activation::sigmoid;
  if (name == "tanh") return Activation::tanh;
  fail(where + ": activation '" + name +
       "' is not supported (gelu, quick_gelu, relu, sigmoid, tanh)");
}

Tensor TensorSource::tensor(Context& ctx, const std::string& name,
                            const std::vector<int64_t>& shape) const {
  return ctx.from(Shape(shape), get(name, shape));
}

std::vector<float> RandomWeights::get(const std::string& name,
                                      const std::vector<int64_t>& shape) const {
  // Seeded by name as well, so a tensor does not depend on the order of requests.
  std::mt19937 rng(seed_ ^ uint32_t(std::hash<std::string>{}(name)));
  const int64_t n = shape_numel(Shape(shape)), last = shape.empty() ? 1 : shape.back();
  const float a = 1.0f / std::sqrt(float(std::max<int64_t>(last, 1)));
  std::uniform_real_distribution<float> dist(-a, a);
  std::vector<float> v(static_cast<size_t>(n));
  for (float& x : v) x = dist(rng);
  return v;
}

void PrefixedWeights::require(const std::vector<std::string>& names) const {
  std::vector<std::string> full;
  full.reserve(names.size());
  for (const auto& n : names) full.push_back(prefix_ + n);
  file_.require(full);
}

LinearWeights load_linear(Context& ctx, const TensorSource& w, const std::string& name, int64_t out,
                          int64_t in, bool bias) {
  const std::vector<float> weight = w.get(name + ".weight", {out, in});
  const std::vector<float> b = bias ? w.get(name + ".bias", {out}) : std::vector<float>();
  return pack_linear(ctx, weight.data(), bias ? b.data() : nullptr, out, in,
                     LinearLayouts::gemm_only);
}

NormWeights load_norm(Context& ctx, const TensorSource& w, const std::string& name, int64_t dim,
                      float eps) {
  return {w.tensor(ctx, name + ".weight", {dim}), w.tensor(ctx, name + ".bias", {dim}), eps};
}

}  // namespace casg::model
