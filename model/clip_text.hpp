#pragma once
// CLIP text tower (Hugging Face CLIPTextModelWithProjection / the text half of CLIPModel):
// token + position embedding, pre-LN transformer layers (causal self-attention, quick-GELU MLP),
// final LayerNorm, pooled = the state at the EOS position, text_projection (no bias).
//
// The embedding lookup is a gather done on the host (the table stays in host memory: 49408 x
// 512 floats would be 100 MB of device memory for T <= 77 rows); everything after it runs on
// the Context's backend. One sequence of ids at a time (batch 1), no padding needed: with the
// causal mask, padding after EOS never changes the pooled state.
#include <filesystem>
#include <optional>
#include <vector>

#include "kernels/context.hpp"
#include "kernels/linear.hpp"
#include "model/hf_config.hpp"
#include "text/clip_tokenizer.hpp"

namespace casg::model {

struct ClipTextConfig {
  int64_t vocab = 49408, width = 512, layers = 12, heads = 8, ffn = 2048, positions = 77;
  int64_t projection_dim = 512;
  float eps = 1e-5f;
  Activation act = Activation::quick_gelu;
  // HF: eos_token_id 2 (old configs) means "pool at argmax(id)"; otherwise the first position
  // holding eos_token_id (argmax again if it is absent).
  int64_t eos_token_id = 2;
};

// config.json as CLIPTextConfig, or CLIPConfig with text_config (+ top-level projection_dim).
ClipTextConfig read_clip_text_config(const std::filesystem::path& config_json);

class ClipTextModel {
 public:
  // dir: config.json + model.safetensors or pytorch_model.bin (+ vocab.json/merges.txt for the
  // tokenizer). Weights named text_model.* + text_projection.weight, or without the prefix.
  static ClipTextModel load(Context& ctx, const std::filesystem::path& dir);

  const ClipTextConfig& config() const { return cfg_; }
  bool has_projection() const { return !proj_.w_t.empty(); }
  // Present when the directory holds vocab.json + merges.txt (or bpe_simple_vocab_16e6.txt.gz).
  const text::ClipTokenizer* tokenizer() const { return tok_ ? &*tok_ : nullptr; }

  // The pool position HF uses for these ids.
  int64_t pool_index(const std::vector<int32_t>& ids) const;
  // [T, width]: the final-LayerNormed states.
  Tensor last_hidden_state(Context& ctx, const std::vector<int32_t>& ids) const;
  // [dim]: the projected pooled state (the pooled state itself without a projection),
  // optionally scaled to unit L2 norm.
  std::vector<float> embed(Context& ctx, const std::vector<int32_t>& ids, bool normalize) const;

 private:
  struct Layer {
    NormWeights ln1, ln2;
    LinearWeights q, k, v, o, fc1, fc2;
  };
  Tensor encode(Context& ctx, const std::vector<int32_t>& ids) const;  // before the final LN

  ClipTextConfig cfg_;
  std::vector<float> token_embedding_, position_embedding_;  // host tables
  std::vector<Layer> layers_;
  NormWeights final_ln_;
  LinearWeights proj_;
  std::optional<text::ClipTokenizer> tok_;
};

}  // namespace casg::model
