#include "model/wavlm.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/error.hpp"
#include "io/audio.hpp"
#include "io/run_files.hpp"
#include "kernels/activation.hpp"
#include "kernels/attention_gemm.hpp"
#include "kernels/conv1d.hpp"
#include "kernels/elementwise.hpp"
#include "kernels/gemm.hpp"
#include "kernels/groupnorm.hpp"
#include "kernels/layernorm.hpp"
#include "kernels/rel_pos_gate.hpp"
#include "kernels/softmax.hpp"
#include "kernels/transpose.hpp"

namespace casg::model {

// The largest attention-score buffer one WavLM window may need (see features()).
constexpr int64_t kMaxScoreBytes = int64_t(64) << 20;

int64_t WavLMConfig::total_stride() const {
  return std::accumulate(conv_stride.begin(), conv_stride.end(), int64_t{1}, std::multiplies<>());
}

int64_t WavLMConfig::receptive_field() const {
  int64_t rf = 1;
  for (size_t i = conv_kernel.size(); i-- > 0;) rf = (rf - 1) * conv_stride[i] + conv_kernel[i];
  return rf;
}

int64_t WavLMConfig::frames(int64_t samples) const {
  int64_t t = samples;
  for (size_t i = 0; i < conv_kernel.size(); ++i) {
    if (t < conv_kernel[i]) return 0;
    t = (t - conv_kernel[i]) / conv_stride[i] + 1;
  }
  return t;
}

WavLMConfig read_wavlm_config(const std::filesystem::path& dir) {
  const JsonFields j(read_json_file(dir / "config.json"), (dir / "config.json").string());
  // Another model's config.json (a casg model's, CLIP's) would pass on the defaults below.
  if (j.string("model_type", "") != "wavlm")
    j.bad("model_type", "is not \"wavlm\": " + dir.string() +
                            " is not a WavLM folder (one holds a Hugging Face WavLM config.json "
                            "and model.safetensors or pytorch_model.bin)");
  WavLMConfig c;
  // Bounds far past WavLM large (24 layers of 1024, FFN 4096): a damaged config is refused
  // instead of allocating from it.
  c.hidden = j.integer_in("hidden_size", c.hidden, 1, int64_t(1) << 16);
  c.layers = j.integer_in("num_hidden_layers", c.layers, 1, 256);
  c.heads = j.integer_in("num_attention_heads", c.heads, 1, c.hidden);
  c.ffn = j.integer_in("intermediate_size", c.ffn, 1, int64_t(1) << 18);
  c.conv_dim = j.integers("conv_dim", c.conv_dim);
  c.conv_kernel = j.integers("conv_kernel", c.conv_kernel);
  c.conv_stride = j.integers("conv_stride", c.conv_stride);
  c.conv_bias = j.boolean("conv_bias", c.conv_bias);
  const std::string norm = j.string("feat_extract_norm", "group");
  if (norm != "group" && norm != "layer")
    j.bad("feat_extract_norm", "must be \"group\" or \"layer\"");
  c.layer_norm_conv = norm == "layer";
  c.stable_layer_norm = j.boolean("do_stable_layer_norm", c.stable_layer_norm);
  c.pos_kernel = j.integer_in("num_conv_pos_embeddings", c.pos_kernel, 1, 4096);
  c.pos_groups = j.integer_in("num_conv_pos_embedding_groups", c.pos_groups, 1, c.hidden);
  c.num_buckets = j.integer_in("num_buckets", c.num_buckets, 4, 1 << 16);
  c.max_distance =
      j.integer_in("max_bucket_distance", c.max_distance, c.num_buckets / 4 + 1, 1 << 20);
  c.eps = float(j.number_in("layer_norm_eps", c.eps, 1e-12, 0.1));
  c.act = activation_from_name(j.string("hidden_act", "gelu"), j.file() + ": hidden_act");
  c.conv_act = activation_from_name(j.string("feat_extract_activation", "gelu"),
                                    j.file() + ": feat_extract_activation");
  if (c.conv_dim.empty() || c.conv_dim.size() > 32 || c.conv_dim.size() != c.conv_kernel.size() ||
      c.conv_dim.size() != c.conv_stride.size())
    j.bad("conv_dim", "conv_dim, conv_kernel and conv_stride must be equally long, 1-32 layers");
  for (size_t i = 0; i < c.conv_dim.size(); ++i)
    if (c.conv_dim[i] < 1 || c.conv_dim[i] > (1 << 16) || c.conv_kernel[i] < 1 ||
        c.conv_kernel[i] > 4096 || c.conv_stride[i] < 1 || c.conv_stride[i] > 4096)
      j.bad("conv_dim",
            "conv layer " + std::to_string(i) + " needs dims 1-65536, kernel and stride 1-4096");
  if (c.hidden % c.heads != 0) j.bad("num_attention_heads", "does not divide hidden_size");
  if (c.hidden % c.pos_groups != 0)
    j.bad("num_conv_pos_embedding_groups", "does not divide hidden_size");
  // The feature extractor's settings (microsoft/wavlm-large ships do_normalize true, -base
  // false). Without the file the samples go in as given, as to transformers' WavLMModel.
  const auto pre = dir / "preprocessor_config.json";
  if (std::filesystem::exists(pre)) {
    const JsonFields p(read_json_file(pre), pre.string());
    c.normalize_input = p.boolean("do_normalize", c.normalize_input);
    c.sample_rate =
        int(p.integer_in("sampling_rate", c.sample_rate, io::kMinSampleRate, io::kMaxSampleRate));
  }
  return c;
}

int64_t wavlm_bucket(int64_t relative_position, int64_t num_buckets, int64_t max_distance) {
  const int64_t half = num_buckets / 2, max_exact = half / 2;
  int64_t bucket = relative_position > 0 ? half : 0;
  const int64_t n = std::abs(relative_position);
  if (n < max_exact) return bucket + n;
  // torch: float32 log / python-float constant, times (half - max_exact), truncated.
  float v = std::log(float(n) / float(max_exact));
  v = v / float(std::log(double(max_distance) / double(max_exact)));
  v = v * float(half - max_exact);
  const int64_t large = int64_t(float(max_exact) + v);
  return bucket + std::min(large, half - 1);
}

namespace {

// gru_rel_pos_linear: 8 outputs viewed as (2, 4) and summed over the 4; summing the weight rows
// first gives the same two logits with one [head_dim, 2] product.
LinearWeights load_gate(Context& ctx, const TensorSource& w, const std::string& name,
                        int64_t head_dim) {
  const std::vector<float> W = w.get(name + ".weight", {8, head_dim});
  const std::vector<float> b = w.get(name + ".bias", {8});
  std::vector<float> wt(size_t(head_dim * 2), 0.0f), bias(2, 0.0f);
  for (int64_t r = 0; r < 8; ++r) {
    const int64_t o = r / 4;
    for (int64_t i = 0; i < head_dim; ++i) wt[size_t(i * 2 + o)] += W[size_t(r * head_dim + i)];
    bias[size_t(o)] += b[size_t(r)];
  }
  LinearWeights lw;
  lw.in = head_dim;
  lw.out = 2;
  lw.w_t = ctx.from({head_dim, 2}, wt);
  lw.bias = ctx.from({2}, bias);
  return lw;
}

// weight_norm(dim=2): w[o, i, k] = g[k] * v[o, i, k] / ||v[:, :, k]||.
std::vector<float> weight_norm_dim2(const std::vector<float>& g, const std::vector<float>& v,
                                    int64_t rows, int64_t K) {
  std::vector<double> norm(size_t(K), 0.0);
  for (int64_t r = 0; r < rows; ++r)
    for (int64_t k = 0; k < K; ++k)
      norm[size_t(k)] += double(v[size_t(r * K + k)]) * v[size_t(r * K + k)];
  std::vector<float> w(v.size());
  for (int64_t r = 0; r < rows; ++r)
    for (int64_t k = 0; k < K; ++k)
      w[size_t(r * K + k)] =
          float(double(g[size_t(k)]) * v[size_t(r * K + k)] / std::sqrt(norm[size_t(k)]));
  return w;
}

// The positional conv's weight: weight-normed as weight_g/weight_v (nn.utils.weight_norm) or
// parametrizations.weight.original0/1 (torch >= 2.1), or a plain weight.
struct PosConvNames {
  std::string g, v, plain;
};
PosConvNames pos_conv_names(const TensorSource& w) {
  const std::string pos = "encoder.pos_conv_embed.conv.";
  if (w.has(pos + "parametrizations.weight.original0"))
    return {pos + "parametrizations.weight.original0", pos + "parametrizations.weight.original1",
            ""};
  if (!w.has(pos + "weight_g") && w.has(pos + "weight")) return {"", "", pos + "weight"};
  return {pos + "weight_g", pos + "weight_v", ""};
}

// Every tensor the model reads, for one error listing all that are missing.
std::vector<std::string> required_names(const WavLMConfig& c, const PosConvNames& pn) {
  std::vector<std::string> names = {"feature_projection.layer_norm.weight",
                                    "feature_projection.layer_norm.bias",
                                    "feature_projection.projection.weight",
                                    "feature_projection.projection.bias",
                                    "encoder.pos_conv_embed.conv.bias",
                                    "encoder.layer_norm.weight",
                                    "encoder.layer_norm.bias",
                                    "encoder.layers.0.attention.rel_attn_embed.weight"};
  for (const std::string& n : {pn.g, pn.v, pn.plain})
    if (!n.empty()) names.push_back(n);
  for (size_t i = 0; i < c.conv_dim.size(); ++i) {
    const std::string p = "feature_extractor.conv_layers." + std::to_string(i) + ".";
    names.push_back(p + "conv.weight");
    if (c.conv_bias) names.push_back(p + "conv.bias");
    if (c.layer_norm_conv || i == 0) {
      names.push_back(p + "layer_norm.weight");
      names.push_back(p + "layer_norm.bias");
    }
  }
  for (int64_t i = 0; i < c.layers; ++i) {
    const std::string p = "encoder.layers." + std::to_string(i) + ".";
    for (const char* n :
         {"attention.q_proj", "attention.k_proj", "attention.v_proj", "attention.out_proj",
          "attention.gru_rel_pos_linear", "layer_norm", "final_layer_norm",
          "feed_forward.intermediate_dense", "feed_forward.output_dense"})
      for (const char* s : {".weight", ".bias"}) names.push_back(p + n + s);
    names.push_back(p + "attention.gru_rel_pos_const");
  }
  return names;
}

}  // namespace

WavLMModel WavLMModel::load(Context& ctx, const std::filesystem::path& dir) {
  io::declare_input(dir);  // every file of the folder is an input of the run (io/run_files.hpp)
  const WavLMConfig c = read_wavlm_config(dir);
  const io::WeightFile file(find_weight_file(dir));
  // WavLMModel saves bare names; WavLMForCTC / ForXVector ... nest them under "wavlm.".
  const PrefixedWeights w(
      file, file.has("wavlm.feature_extractor.conv_layers.0.conv.weight") ? "wavlm." : "");
  w.require(required_names(c, pos_conv_names(w)));
  return build(ctx, c, w);
}

WavLMModel WavLMModel::random(Context& ctx, const WavLMConfig& c, uint32_t seed) {
  return build(ctx, c, RandomWeights(seed));
}

WavLMModel WavLMModel::build(Context& ctx, const WavLMConfig& c, const TensorSource& w) {
  WavLMModel m;
  m.cfg_ = c;
  const int64_t E = c.hidden, H = c.heads, hd = E / H, L = int64_t(c.conv_dim.size());
  const std::string pos = "encoder.pos_conv_embed.conv.";
  const PosConvNames pn = pos_conv_names(w);
  for (int64_t i = 0; i < L; ++i) {
    const std::string p = "feature_extractor.conv_layers." + std::to_string(i) + ".";
    const int64_t cin = i == 0 ? 1 : c.conv_dim[size_t(i - 1)], cout = c.conv_dim[size_t(i)];
    ConvLayer cl;
    cl.w = w.tensor(ctx, p + "conv.weight", {cout, cin, c.conv_kernel[size_t(i)]});
    if (c.conv_bias) cl.bias = w.tensor(ctx, p + "conv.bias", {cout});
    // Both norms use PyTorch's default eps (HF does not pass layer_norm_eps to them).
    if (c.layer_norm_conv || i == 0) cl.norm = load_norm(ctx, w, p + "layer_norm", cout, 1e-5f);
    m.conv_.push_back(std::move(cl));
  }
  const int64_t C = c.conv_dim.back();
  m.fp_ln_ = load_norm(ctx, w, "feature_projection.layer_norm", C, c.eps);
  m.fp_ = load_linear(ctx, w, "feature_projection.projection", E, C);
  const int64_t cin_g = E / c.pos_groups, K = c.pos_kernel;
  m.pos_w_ =
      !pn.plain.empty()
          ? w.tensor(ctx, pn.plain, {E, cin_g, K})
          : ctx.from({E, cin_g, K}, weight_norm_dim2(w.get(pn.g, {1, 1, K}),
                                                     w.get(pn.v, {E, cin_g, K}), E * cin_g, K));
  m.pos_b_ = w.tensor(ctx, pos + "bias", {E});
  m.enc_ln_ = load_norm(ctx, w, "encoder.layer_norm", E, c.eps);
  m.rel_embed_ = w.get("encoder.layers.0.attention.rel_attn_embed.weight", {c.num_buckets, H});
  for (int64_t i = 0; i < c.layers; ++i) {
    const std::string p = "encoder.layers." + std::to_string(i) + ".";
    Layer l;
    l.ln = load_norm(ctx, w, p + "layer_norm", E, c.eps);
    l.final_ln = load_norm(ctx, w, p + "final_layer_norm", E, c.eps);
    l.q = load_linear(ctx, w, p + "attention.q_proj", E, E);
    l.k = load_linear(ctx, w, p + "attention.k_proj", E, E);
    l.v = load_linear(ctx, w, p + "attention.v_proj", E, E);
    l.o = load_linear(ctx, w, p + "attention.out_proj", E, E);
    l.fc1 = load_linear(ctx, w, p + "feed_forward.intermediate_dense", c.ffn, E);
    l.fc2 = load_linear(ctx, w, p + "feed_forward.output_dense", E, c.ffn);
    l.gate = load_gate(ctx, w, p + "attention.gru_rel_pos_linear", hd);
    l.gru_const = w.tensor(ctx, p + "attention.gru_rel_pos_const", {1, H, 1, 1}).reshaped({H});
    m.layers_.push_back(std::move(l));
  }
  return m;
}

std::vector<float> WavLMModel::relative_bias(int64_t T) const {
  const int64_t H = cfg_.heads;
  std::vector<float> rel(size_t((2 * T - 1) * H));
  for (int64_t d = -(T - 1); d <= T - 1; ++d) {
    const int64_t b = wavlm_bucket(d, cfg_.num_buckets, cfg_.max_distance);
    for (int64_t h = 0; h < H; ++h)
      rel[size_t((d + T - 1) * H + h)] = rel_embed_[size_t(b * H + h)];
  }
  return rel;
}

Tensor WavLMModel::conv_features(Context& ctx, const float* x, size_t n) const {
  const WavLMConfig& c = cfg_;
  Tensor h = ctx.from({1, 1, int64_t(n)}, x);
  for (size_t i = 0; i < conv_.size(); ++i) {
    const ConvLayer& cl = conv_[i];
    const bool norm = !cl.norm.gamma.empty();
    // Without a norm between them the activation is fused into the conv's epilogue.
    const Conv1dArgs a{.stride = c.conv_stride[i], .act = norm ? Activation::none : c.conv_act};
    const int64_t cout = c.conv_dim[i];
    const int64_t T = conv1d_output_length(h.dim(2), c.conv_kernel[i], a);
    Tensor y = ctx.zeros({1, cout, T});
    conv1d_forward(ctx, h, cl.w, cl.bias, y, a);
    if (norm && !c.layer_norm_conv) {  // GroupNorm(C, C): each channel over time
      groupnorm_forward(ctx, y, cout, cl.norm.gamma, cl.norm.beta, cl.norm.eps, y);
      activation_forward(ctx, y, y, c.conv_act);
    } else if (norm) {  // LayerNorm over channels, on time-major rows
      Tensor t = ctx.zeros({1, T, cout}), tn = ctx.zeros({1, T, cout});
      transpose(ctx, y, t);
      layernorm_forward(ctx, t, cl.norm.gamma, cl.norm.beta, cl.norm.eps, tn);
      activation_forward(ctx, tn, tn, c.conv_act);
      if (i + 1 == conv_.size()) {  // already in the layout the projection wants
        return tn.reshaped({T, cout});
      }
      transpose(ctx, tn, y);
    }
    h = y;
  }
  Tensor out = ctx.zeros({h.dim(2), h.dim(1)});
  transpose(ctx, h.reshaped({h.dim(1), h.dim(2)}), out);  // [C, T] -> [T, C]
  return out;
}

namespace {}  // namespace

WavLMOutput WavLMModel::run(Context& ctx, const float* x, size_t n,
                            const std::vector<bool>& keep) const {
  const WavLMConfig& c = cfg_;
  const int64_t T = c.frames(int64_t(n)), E = c.hidden, H = c.heads, hd = E / H;
  check(T >= 1, "wavlm: " + std::to_string(n) + " samples is too short, the model needs at least " +
                    std::to_string(c.receptive_field()));
  // lavapipe ends all loops of an invocation after 65535 iterations; the norm kernel walks a
  // GroupNorm row (every output step of conv layer 0) SG floats per iteration, three times.
  if (!ctx.is_cpu() && !c.layer_norm_conv && ctx.device().info().type == "cpu") {
    const int64_t T0 = (int64_t(n) - c.conv_kernel[0]) / c.conv_stride[0] + 1;
    const int64_t sg = ctx.device().subgroup_lanes();
    check(3 * T0 / sg < 60000, "wavlm: " + std::to_string(n) + " samples in one window is more " +
                                   "than lavapipe's loop limit allows; use features() windows");
  }
  // Feature projection.
  Tensor feat = conv_features(ctx, x, n);
  const int64_t C = feat.dim(1);
  Tensor fn = ctx.zeros({T, C}), h = ctx.zeros({T, E});
  layernorm_forward(ctx, feat, fp_ln_.gamma, fp_ln_.beta, fp_ln_.eps, fn);
  linear_forward(ctx, fn, fp_, h);

  // Positional conv on [E, T]: padding K/2 on the left and K/2 - 1 on the right (even K) is
  // HF's symmetric padding with the last output step removed.
  Tensor ht = ctx.zeros({E, T}), pt = ctx.zeros({1, E, T}), pos = ctx.zeros({T, E});
  transpose(ctx, h, ht);
  const Conv1dArgs pa{.groups = c.pos_groups,
                      .pad_left = c.pos_kernel / 2,
                      .pad_right = c.pos_kernel / 2 - (c.pos_kernel % 2 == 0 ? 1 : 0),
                      .act = Activation::gelu};
  conv1d_forward(ctx, ht.reshaped({1, E, T}), pos_w_, pos_b_, pt, pa);
  Tensor pt2 = pt.reshaped({E, T});
  transpose(ctx, pt2, pos);
  Tensor x0 = ctx.zeros({T, E});
  add(ctx, h, pos, x0);
  if (!c.stable_layer_norm) {
    Tensor y = ctx.zeros({T, E});
    layernorm_forward(ctx, x0, enc_ln_.gamma, enc_ln_.beta, enc_ln_.eps, y);
    x0 = y;
  }

  WavLMOutput out;
  out.hidden_states.resize(size_t(c.layers + 1));
  out.hidden_states[0] = x0;

  // Per-layer scratch, reused (the sequence orders the reuse with barriers).
  Tensor rel = ctx.from({2 * T - 1, H}, relative_bias(T));
  AttentionScratch scratch(ctx, T, E, H);
  Tensor logits = ctx.zeros({T, H, 2}), scores = ctx.zeros({H, T, scratch.Tp});
  Tensor q = ctx.zeros({T, E}), k = ctx.zeros({T, E}), v = ctx.zeros({T, E}), o = ctx.zeros({T, E}),
         xn = ctx.zeros({T, E}), f = ctx.zeros({T, c.ffn});

  Tensor cur = x0;
  for (int64_t li = 0; li < c.layers; ++li) {
    const Layer& l = layers_[size_t(li)];
    // The attention input: the layer input (post-LN) or its LayerNorm (pre-LN).
    Tensor a_in = cur;
    if (c.stable_layer_norm) {
      layernorm_forward(ctx, cur, l.ln.gamma, l.ln.beta, l.ln.eps, xn);
      a_in = xn;
    }
    linear_forward(ctx, a_in.reshaped({T * H, hd}), l.gate, logits);
    rel_pos_gate(ctx, rel, logits, l.gru_const, scores);  // the bias, summed into the scores
    linear_forward(ctx, a_in, l.q, q);
    linear_forward(ctx, a_in, l.k, k);
    linear_forward(ctx, a_in, l.v, v);
    attention_by_gemm(ctx, q, k, v, H, scores, scratch, o);
    Tensor r = ctx.zeros({T, E});
    linear_forward(ctx, o, l.o, r);
    add(ctx, r, cur, r);  // attention residual
    Tensor next;
    if (c.stable_layer_norm) {
      layernorm_forward(ctx, r, l.final_ln.gamma, l.final_ln.beta, l.final_ln.eps, xn);
      linear_forward(ctx, xn, l.fc1, f, c.act);
      linear_forward(ctx, f, l.fc2, r, Activation::none, 1.0f);  // r += FFN(LN(r))
      next = r;
    } else {
      layernorm_forward(ctx, r, l.ln.gamma, l.ln.beta, l.ln.eps, xn);
      linear_forward(ctx, xn, l.fc1, f, c.act);
      linear_forward(ctx, f, l.fc2, xn, Activation::none, 1.0f);  // xn += FFN(xn)
      next = ctx.zeros({T, E});
      layernorm_forward(ctx, xn, l.final_ln.gamma, l.final_ln.beta, l.final_ln.eps, next);
    }
    if (c.stable_layer_norm && li + 1 == c.layers) {  // HF reports the final LayerNorm's output
      Tensor y = ctx.zeros({T, E});
      layernorm_forward(ctx, next, enc_ln_.gamma, enc_ln_.beta, enc_ln_.eps, y);
      next = y;
    }
    out.hidden_states[size_t(li + 1)] = next;
    cur = next;
  }
  for (size_t i = 0; i < keep.size(); ++i)
    if (!keep[i]) out.hidden_states[i] = Tensor();
  return out;
}

namespace {

// HF Wav2Vec2FeatureExtractor.zero_mean_unit_var_norm: (x - mean) / sqrt(var + 1e-7).
std::vector<float> normalized(const std::vector<float>& x) {
  double s = 0, s2 = 0;
  for (float v : x) s += v;
  const double mean = x.empty() ? 0 : s / double(x.size());
  for (float v : x) s2 += (v - mean) * (v - mean);
  const double inv = 1.0 / std::sqrt((x.empty() ? 0 : s2 / double(x.size())) + 1e-7);
  std::vector<float> y(x.size());
  for (size_t i = 0; i < x.size(); ++i) y[i] = float((x[i] - mean) * inv);
  return y;
}

}  // namespace

WavLMOutput WavLMModel::forward(Context& ctx, const std::vector<float>& samples) const {
  const std::vector<float> x = cfg_.normalize_input ? normalized(samples) : samples;
  return run(ctx, x.data(), x.size(), std::vector<bool>(size_t(cfg_.layers + 1), true));
}

std::vector<std::vector<float>> WavLMModel::features(Context& ctx,
                                                     const std::vector<float>& samples,
                                                     const std::vector<int>& layers,
                                                     const WavLMWindowing& win) const {
  const WavLMConfig& c = cfg_;
  std::vector<int> want = layers;
  if (want.empty())
    for (int i = 0; i <= c.layers; ++i) want.push_back(i);
  std::vector<bool> keep(size_t(c.layers + 1), false);
  for (int i : want) {
    check(i >= 0 && i <= c.layers,
          "wavlm: layer " + std::to_string(i) + " is not in 0.." + std::to_string(c.layers));
    keep[size_t(i)] = true;
  }
  const std::vector<float> x = c.normalize_input ? normalized(samples) : samples;
  const int64_t n = int64_t(x.size()), S = c.total_stride(), E = c.hidden;
  const int64_t N = c.frames(n);
  check(N >= 1, "wavlm: " + std::to_string(n) + " samples is too short, the model needs at least " +
                    std::to_string(c.receptive_field()));
  // Window and overlap in whole strides, so every window's frame grid is the signal's.
  check(win.window_seconds > 0 && win.overlap_seconds >= 0, "wavlm: bad window settings");
  int64_t Fw =
      std::max<int64_t>(1, int64_t(std::llround(win.window_seconds * c.sample_rate / double(S))));
  int64_t Of = int64_t(std::llround(win.overlap_seconds * c.sample_rate / double(S)));
  // A window's attention scores [heads, T, T] must fit one storage buffer on every device
  // (Vulkan guarantees 128 MiB): shorten the window, then its context, until they do.
  const int64_t max_frames = int64_t(std::sqrt(double(kMaxScoreBytes) / (4.0 * c.heads)));
  if (Fw + 2 * Of > max_frames) {
    Of = std::min(Of, max_frames / 4);
    Fw = std::max<int64_t>(1, max_frames - 2 * Of);
  }
  const int64_t Wn = Fw * S, On = Of * S;
  const int64_t extra = c.receptive_field() - S;  // a frame reads this far past its stride
  std::vector<std::vector<float>> out(want.size(), std::vector<float>(size_t(N * E)));

  const int64_t windows = n <= Wn + 2 * On + extra ? 1 : (N + Fw - 1) / Fw;
  for (int64_t wi = 0; wi < windows; ++wi) {
    const int64_t own0 = windows == 1 ? 0 : wi * Fw,
                  own1 = windows == 1 ? N : std::min(N, own0 + Fw);
    const int64_t a = windows == 1 ? 0 : std::max<int64_t>(0, own0 * S - On);
    const int64_t b = windows == 1 ? n : std::min(n, own1 * S + On + extra);
    const WavLMOutput o = run(ctx, x.data() + a, size_t(b - a), keep);
    const int64_t first = own0 - a / S, T = c.frames(b - a);
    check(first >= 0 && first + (own1 - own0) <= T, "wavlm: internal window arithmetic");
    for (size_t li = 0; li < want.size(); ++li) {
      const std::vector<float> h = ctx.read(o.hidden_states[size_t(want[li])]);
      std::copy(h.begin() + first * E, h.begin() + (first + own1 - own0) * E,
                out[li].begin() + own0 * E);
    }
    ctx.run();
  }
  return out;
}

void attach_wavlm(ModelConfig& c, const std::filesystem::path& dir, int layer) {
  const WavLMConfig w = read_wavlm_config(dir);
  find_weight_file(dir);  // refused now, not at the first generate
  c.wavlm_path = std::filesystem::absolute(dir).lexically_normal().string();
  c.wavlm_dim = int(w.hidden);
  c.wavlm_layer = layer;
  c.wavlm_rate = w.frame_rate();
}

Tensor WavLMModel::hidden_state(Context& ctx, const std::vector<float>& samples, int layer) const {
  const int n = int(cfg_.layers) + 1;
  const int i = layer < 0 ? n + layer : layer;
  check(i >= 0 && i < n, "wavlm: hidden state " + std::to_string(layer) +
                             " out of range (the model has " + std::to_string(n) + ")");
  const std::vector<float> h = features(ctx, samples, {i}).front();
  return ctx.from({int64_t(h.size()) / cfg_.hidden, cfg_.hidden}, h);
}

}  // namespace casg::model
