#pragma once
// Loading Hugging Face model directories: config.json fields with defaults and one-line errors,
// the weight file (model.safetensors, else pytorch_model.bin), and tensors uploaded to a
// Context as linear / LayerNorm parameters. Shared by model/wavlm and model/clip_text.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "io/weights.hpp"
#include "kernels/activation.hpp"
#include "kernels/context.hpp"
#include "kernels/linear.hpp"

namespace casg::model {

// A parsed JSON file; errors name the file.
nlohmann::json read_json_file(const std::filesystem::path& path);

// Typed field access with a default (used when the key is absent or null); a field of the wrong
// type is an error naming the file and key.
class JsonFields {
 public:
  JsonFields(nlohmann::json j, std::string file) : j_(std::move(j)), file_(std::move(file)) {}
  bool has(const std::string& key) const { return j_.contains(key) && !j_[key].is_null(); }
  int64_t integer(const std::string& key, int64_t def) const;
  double number(const std::string& key, double def) const;
  // The same, refused outside [lo, hi] (and non-finite numbers): a config's sizes are bounded
  // before anything is allocated from them.
  int64_t integer_in(const std::string& key, int64_t def, int64_t lo, int64_t hi) const;
  double number_in(const std::string& key, double def, double lo, double hi) const;
  bool boolean(const std::string& key, bool def) const;
  std::string string(const std::string& key, const std::string& def) const;
  std::vector<int64_t> integers(const std::string& key, const std::vector<int64_t>& def) const;
  JsonFields sub(const std::string& key) const;  // a nested object (empty if absent)
  const std::string& file() const { return file_; }
  [[noreturn]] void bad(const std::string& key, const std::string& what) const;

 private:
  std::string where(const std::string& key) const;  // "file: 'key'", how errors begin
  nlohmann::json j_;
  std::string file_;
};

// model.safetensors, else pytorch_model.bin, in dir; an error lists what was looked for.
std::filesystem::path find_weight_file(const std::filesystem::path& dir);

// "gelu" | "quick_gelu" | "relu" | "sigmoid" | "tanh" (HF hidden_act names).
Activation activation_from_name(const std::string& name, const std::string& where);

// Where a model's tensors come from: a weight file (PrefixedWeights) or generated values
// (RandomWeights, for benchmarks at real sizes without a download).
class TensorSource {
 public:
  virtual ~TensorSource() = default;
  virtual bool has(const std::string& name) const = 0;
  // float32, C order; an error (file + tensor) when absent or of another shape.
  virtual std::vector<float> get(const std::string& name,
                                 const std::vector<int64_t>& shape) const = 0;
  Tensor tensor(Context& ctx, const std::string& name, const std::vector<int64_t>& shape) const;
};

// A weight file read with a name prefix (e.g. "wavlm." or "text_model."); every name below is
// relative to it. Errors come from io::WeightFile: file + tensor.
class PrefixedWeights : public TensorSource {
 public:
  PrefixedWeights(const io::WeightFile& file, std::string prefix)
      : file_(file), prefix_(std::move(prefix)) {}
  bool has(const std::string& name) const override { return file_.has(prefix_ + name); }
  std::vector<float> get(const std::string& name,
                         const std::vector<int64_t>& shape) const override {
    return file_.get_f32(prefix_ + name, shape);
  }
  // Fails once, listing every missing name (with the prefix).
  void require(const std::vector<std::string>& names) const;

 private:
  const io::WeightFile& file_;
  std::string prefix_;
};

// Seeded values of any requested shape: uniform in +-1/sqrt(last dim) (weights, biases alike),
// so activations stay in a realistic range. has() is false: loaders take their default layout.
class RandomWeights : public TensorSource {
 public:
  explicit RandomWeights(uint32_t seed) : seed_(seed) {}
  bool has(const std::string&) const override { return false; }
  std::vector<float> get(const std::string& name, const std::vector<int64_t>& shape) const override;

 private:
  uint32_t seed_;
};

// A linear layer for many-row inputs: only the [in, out] GEMM layout is kept on the device
// (both layouts would double a large model's memory).
LinearWeights load_linear(Context& ctx, const TensorSource& w, const std::string& name, int64_t out,
                          int64_t in, bool bias = true);

struct NormWeights {
  Tensor gamma, beta;
  float eps = 1e-5f;
};
NormWeights load_norm(Context& ctx, const TensorSource& w, const std::string& name, int64_t dim,
                      float eps);

}  // namespace casg::model
