#include "model/clip_text.hpp"

#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "io/run_files.hpp"
#include "kernels/attention.hpp"
#include "kernels/concat.hpp"
#include "kernels/layernorm.hpp"

namespace casg::model {

ClipTextConfig read_clip_text_config(const std::filesystem::path& config_json) {
  const JsonFields top(read_json_file(config_json), config_json.string());
  // A full CLIPConfig nests the tower; projection_dim then lives at the top level.
  const bool full = top.has("text_config");
  const JsonFields t = full ? top.sub("text_config") : top;
  ClipTextConfig c;
  // Bounds far past the published towers (ViT-L/14: width 768, 12 layers, 49408 tokens, 77
  // positions), so a damaged config is refused instead of allocating from it.
  c.vocab = t.integer_in("vocab_size", c.vocab, 1, int64_t(1) << 24);
  c.width = t.integer_in("hidden_size", c.width, 1, int64_t(1) << 16);
  c.layers = t.integer_in("num_hidden_layers", c.layers, 1, 256);
  c.heads = t.integer_in("num_attention_heads", c.heads, 1, c.width);
  c.ffn = t.integer_in("intermediate_size", c.ffn, 1, int64_t(1) << 18);
  c.positions = t.integer_in("max_position_embeddings", c.positions, 1, int64_t(1) << 16);
  const JsonFields& proj = full && top.has("projection_dim") ? top : t;
  c.projection_dim = proj.integer_in("projection_dim", c.projection_dim, 1, int64_t(1) << 16);
  c.eps = float(t.number_in("layer_norm_eps", c.eps, 1e-12, 0.1));
  c.act = activation_from_name(t.string("hidden_act", "quick_gelu"), t.file() + ": hidden_act");
  c.eos_token_id =
      t.integer_in("eos_token_id", c.eos_token_id, 0, std::max<int64_t>(c.vocab - 1, 2));
  if (c.width % c.heads != 0) t.bad("num_attention_heads", "does not divide hidden_size");
  return c;
}

ClipTextModel ClipTextModel::load(Context& ctx, const std::filesystem::path& dir) {
  io::declare_input(dir);  // every file of the folder is an input of the run (io/run_files.hpp)
  ClipTextModel m;
  m.cfg_ = read_clip_text_config(dir / "config.json");
  const ClipTextConfig& c = m.cfg_;
  const io::WeightFile file(find_weight_file(dir));
  const std::string prefix =
      file.has("text_model.embeddings.token_embedding.weight") ? "text_model." : "";
  const PrefixedWeights w(file, prefix);

  std::vector<std::string> names = {"embeddings.token_embedding.weight",
                                    "embeddings.position_embedding.weight",
                                    "final_layer_norm.weight", "final_layer_norm.bias"};
  for (int64_t i = 0; i < c.layers; ++i) {
    const std::string l = "encoder.layers." + std::to_string(i) + ".";
    for (const char* p : {"self_attn.q_proj", "self_attn.k_proj", "self_attn.v_proj",
                          "self_attn.out_proj", "layer_norm1", "layer_norm2", "mlp.fc1", "mlp.fc2"})
      for (const char* s : {".weight", ".bias"}) names.push_back(l + p + s);
  }
  w.require(names);

  m.token_embedding_ = w.get("embeddings.token_embedding.weight", {c.vocab, c.width});
  m.position_embedding_ = w.get("embeddings.position_embedding.weight", {c.positions, c.width});
  for (int64_t i = 0; i < c.layers; ++i) {
    const std::string l = "encoder.layers." + std::to_string(i) + ".";
    Layer L;
    L.ln1 = load_norm(ctx, w, l + "layer_norm1", c.width, c.eps);
    L.ln2 = load_norm(ctx, w, l + "layer_norm2", c.width, c.eps);
    L.q = load_linear(ctx, w, l + "self_attn.q_proj", c.width, c.width);
    L.k = load_linear(ctx, w, l + "self_attn.k_proj", c.width, c.width);
    L.v = load_linear(ctx, w, l + "self_attn.v_proj", c.width, c.width);
    L.o = load_linear(ctx, w, l + "self_attn.out_proj", c.width, c.width);
    L.fc1 = load_linear(ctx, w, l + "mlp.fc1", c.ffn, c.width);
    L.fc2 = load_linear(ctx, w, l + "mlp.fc2", c.width, c.ffn);
    m.layers_.push_back(std::move(L));
  }
  m.final_ln_ = load_norm(ctx, w, "final_layer_norm", c.width, c.eps);
  // text_projection sits outside text_model in both CLIPModel and CLIPTextModelWithProjection.
  if (file.has("text_projection.weight"))
    m.proj_ = load_linear(ctx, PrefixedWeights(file, ""), "text_projection", c.projection_dim,
                          c.width, /*bias=*/false);
  if (std::filesystem::exists(dir / "vocab.json") && std::filesystem::exists(dir / "merges.txt"))
    m.tok_ = text::ClipTokenizer::from_hf_dir(dir);
  else if (std::filesystem::exists(dir / "bpe_simple_vocab_16e6.txt.gz"))
    m.tok_ = text::ClipTokenizer::from_bpe_file(dir / "bpe_simple_vocab_16e6.txt.gz");
  return m;
}

int64_t ClipTextModel::pool_index(const std::vector<int32_t>& ids) const {
  check(!ids.empty(), "clip text: no token ids");
  const auto argmax = std::max_element(ids.begin(), ids.end()) - ids.begin();  // first maximum
  if (cfg_.eos_token_id == 2) return argmax;
  const auto eos = std::find(ids.begin(), ids.end(), int32_t(cfg_.eos_token_id));
  return eos == ids.end() ? argmax : eos - ids.begin();
}

Tensor ClipTextModel::encode(Context& ctx, const std::vector<int32_t>& ids) const {
  const ClipTextConfig& c = cfg_;
  const int64_t T = int64_t(ids.size()), W = c.width;
  check(T >= 1 && T <= c.positions, "clip text: " + std::to_string(T) +
                                        " token ids, the model takes 1 to " +
                                        std::to_string(c.positions));
  std::vector<float> x0(size_t(T * W));
  for (int64_t t = 0; t < T; ++t) {
    const int32_t id = ids[size_t(t)];
    check(id >= 0 && id < c.vocab, "clip text: token id " + std::to_string(id) +
                                       " is outside the vocabulary of " + std::to_string(c.vocab));
    for (int64_t i = 0; i < W; ++i)
      x0[size_t(t * W + i)] =
          token_embedding_[size_t(id * W + i)] + position_embedding_[size_t(t * W + i)];
  }
  Tensor x = ctx.from({1, T, W}, x0);
  Tensor h = ctx.zeros({1, T, W}), q = ctx.zeros({1, T, W}), k = ctx.zeros({1, T, W}),
         v = ctx.zeros({1, T, W}), o = ctx.zeros({1, T, W}), f = ctx.zeros({1, T, c.ffn});
  for (const Layer& L : layers_) {
    layernorm_forward(ctx, x, L.ln1.gamma, L.ln1.beta, L.ln1.eps, h);
    linear_forward(ctx, h, L.q, q);
    linear_forward(ctx, h, L.k, k);
    linear_forward(ctx, h, L.v, v);
    attention(ctx, q, k, v, c.heads, Tensor(), /*causal=*/true, o);
    linear_forward(ctx, o, L.o, x, Activation::none, 1.0f);  // residual: x += o·Woᵀ + b
    layernorm_forward(ctx, x, L.ln2.gamma, L.ln2.beta, L.ln2.eps, h);
    linear_forward(ctx, h, L.fc1, f, c.act);
    linear_forward(ctx, f, L.fc2, x, Activation::none, 1.0f);
  }
  return x;
}

Tensor ClipTextModel::last_hidden_state(Context& ctx, const std::vector<int32_t>& ids) const {
  Tensor x = encode(ctx, ids);
  Tensor y = ctx.zeros(x.shape());
  layernorm_forward(ctx, x, final_ln_.gamma, final_ln_.beta, final_ln_.eps, y);
  return y.reshaped({int64_t(ids.size()), cfg_.width});
}

std::vector<float> ClipTextModel::embed(Context& ctx, const std::vector<int32_t>& ids,
                                        bool normalize) const {
  Tensor x = encode(ctx, ids);
  const int64_t W = cfg_.width;
  // LayerNorm is per row, so normalising only the pooled row equals HF's order.
  Tensor row = ctx.zeros({1, 1, W}), pooled = ctx.zeros({1, 1, W});
  slice(ctx, x, 1, pool_index(ids), 1, row);
  layernorm_forward(ctx, row, final_ln_.gamma, final_ln_.beta, final_ln_.eps, pooled);
  pooled = pooled.reshaped({1, W});
  std::vector<float> out;
  if (has_projection()) {
    Tensor e = ctx.zeros({1, cfg_.projection_dim});
    linear_forward(ctx, pooled, proj_, e);
    out = ctx.read(e);
  } else {
    out = ctx.read(pooled);
  }
  if (normalize) {
    double s = 0;
    for (float v : out) s += double(v) * v;
    const float inv = s > 0 ? float(1.0 / std::sqrt(s)) : 0.0f;
    for (float& v : out) v *= inv;
  }
  return out;
}

}  // namespace casg::model
