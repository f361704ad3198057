#pragma once
// WavLM (Hugging Face WavLMModel layout: microsoft/wavlm-base, -base-plus, -large) from a model
// directory, on the Context's backend. Both variants, chosen by config.json:
//   base  (feat_extract_norm "group", do_stable_layer_norm false): GroupNorm on conv layer 0,
//         encoder LayerNorm after the positional conv, post-LN layers;
//   large (feat_extract_norm "layer", do_stable_layer_norm true): LayerNorm in every conv layer,
//         pre-LN layers, final LayerNorm.
// Conv feature encoder -> feature projection (LayerNorm + Linear) -> weight-normed grouped
// positional conv (+ GELU, added) -> transformer layers with WavLM's gated relative position
// bias (buckets from layer 0's rel_attn_embed, gated per layer and head from the layer input).
//
// Layouts: the conv stack and the positional conv run channel-major [C, T] (kernels/conv1d);
// everything else time-major [T, C]. Batch 1: the position bias gate depends on the sequence.
//
// Long audio: features() runs windows of `window_seconds` that each see `overlap_seconds` of
// extra audio on both sides and keeps only its own frames, so memory is bounded by one window.
// Window edges fall on multiples of the conv stack's total stride (320 samples), where the conv
// features of a window equal those of the whole signal; attention, GroupNorm and the positional
// conv do see only the window, so a windowed result approximates the single pass (the overlap
// gives every kept frame at least that much context).
#include <filesystem>
#include <vector>

#include "kernels/context.hpp"
#include "kernels/linear.hpp"
#include "model/config.hpp"
#include "model/hf_config.hpp"

namespace casg::model {

struct WavLMConfig {
  int64_t hidden = 768, layers = 12, heads = 12, ffn = 3072;
  std::vector<int64_t> conv_dim = std::vector<int64_t>(7, 512);
  std::vector<int64_t> conv_kernel = {10, 3, 3, 3, 3, 2, 2};
  std::vector<int64_t> conv_stride = {5, 2, 2, 2, 2, 2, 2};
  bool conv_bias = false;
  bool layer_norm_conv = false;    // feat_extract_norm == "layer"
  bool stable_layer_norm = false;  // do_stable_layer_norm: pre-LN layers + final LayerNorm
  int64_t pos_kernel = 128, pos_groups = 16;
  int64_t num_buckets = 320, max_distance = 800;
  float eps = 1e-5f;
  Activation act = Activation::gelu, conv_act = Activation::gelu;
  bool normalize_input = false;  // zero mean, unit variance over the whole input
  int sample_rate = 16000;

  int64_t total_stride() const;           // 320 for the published models
  int64_t receptive_field() const;        // 400
  int64_t frames(int64_t samples) const;  // conv output length, 0 if too short
  double frame_rate() const {
    return double(sample_rate) / double(total_stride());
  }  // 50 published
};

// config.json (WavLMConfig fields and defaults) + preprocessor_config.json when present
// (do_normalize, sampling_rate); without it the input is not normalised (WavLMModel's own
// forward: normalising is the feature extractor's job, which that file configures).
WavLMConfig read_wavlm_config(const std::filesystem::path& dir);

// HF hidden_states: layers + 1 entries of [T, hidden]; entry 0 is the encoder input (after
// the positional conv, and the encoder LayerNorm for base), the last is the model's output.
struct WavLMOutput {
  std::vector<Tensor> hidden_states;
};

// Windows are shortened where a window's attention scores would exceed 64 MiB (WavLM-base at
// 50 frames/s: past about 23 s), so every window fits one storage buffer.
struct WavLMWindowing {
  double window_seconds = 10;
  double overlap_seconds = 1;  // extra context on each side of a window
};

class WavLMModel {
 public:
  static WavLMModel load(Context& ctx, const std::filesystem::path& dir);
  // Seeded random weights at the config's sizes (benchmarks; see RandomWeights).
  static WavLMModel random(Context& ctx, const WavLMConfig& config, uint32_t seed = 1);
  const WavLMConfig& config() const { return cfg_; }

  // One pass over the whole input (16 kHz mono samples), normalised first if the model wants it.
  WavLMOutput forward(Context& ctx, const std::vector<float>& samples) const;

  // Host features of the requested hidden-state indices (0..layers; empty: all), each
  // [frames * hidden] row-major, computed window by window (see the header comment).
  std::vector<std::vector<float>> features(Context& ctx, const std::vector<float>& samples,
                                           const std::vector<int>& layers,
                                           const WavLMWindowing& windowing = {}) const;
  // The one hidden state a CASG model reads (config wavlm.layer; negative counts from the end,
  // -1 = the output), windowed: [frames, hidden] on ctx's backend.
  Tensor hidden_state(Context& ctx, const std::vector<float>& samples, int layer) const;

 private:
  struct ConvLayer {
    Tensor w, bias;    // [Cout, Cin, K], [Cout] or empty
    NormWeights norm;  // GroupNorm (layer 0, base) or LayerNorm (large); empty otherwise
  };
  struct Layer {
    NormWeights ln, final_ln;
    LinearWeights q, k, v, o, fc1, fc2;
    LinearWeights gate;  // gru_rel_pos_linear folded to [head_dim, 2]
    Tensor gru_const;    // [heads]
  };
  static WavLMModel build(Context& ctx, const WavLMConfig& c, const TensorSource& w);
  // keep[i]: return hidden state i (the others are released with the window's scratch).
  WavLMOutput run(Context& ctx, const float* x, size_t n, const std::vector<bool>& keep) const;
  Tensor conv_features(Context& ctx, const float* x, size_t n) const;  // [T, conv_dim[-1]]
  std::vector<float> relative_bias(int64_t T) const;                   // [2T-1, heads]

  WavLMConfig cfg_;
  std::vector<ConvLayer> conv_;
  NormWeights fp_ln_, enc_ln_;
  LinearWeights fp_;
  Tensor pos_w_, pos_b_;          // effective (weight-normed) positional conv weight
  std::vector<float> rel_embed_;  // [num_buckets, heads], host: gathered per sequence
  std::vector<Layer> layers_;
};

// Gives the model config a WavLM branch reading hidden state `layer` of the WavLM in `dir`
// (path made absolute; dim and frame rate from its config.json).
void attach_wavlm(ModelConfig& c, const std::filesystem::path& dir, int layer = -1);

// HF WavLMAttention._relative_positions_bucket for relative position (key - query), in float32
// as torch computes it.
int64_t wavlm_bucket(int64_t relative_position, int64_t num_buckets, int64_t max_distance);

}  // namespace casg::model
