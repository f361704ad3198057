#pragma once
// The extractor's network on casg's kernels, its loss, its input windows and its trainer
// (eval/extractor.hpp is the API; docs/EVAL_EXTRACTOR.md the design). With C = channels,
// L = latent, Cd = decoder_channels, D = input dims, W = window:
//   encoder (BEAT's PoseEncoderConv), x [B, D, W]:
//     conv1 D->C k3, conv2 C->2C k3, conv3 2C->2C k4 s2 (each + LeakyReLU 0.2), conv4 2C->C k3,
//     flatten [B, C T4], fc1 -> 4C, fc2 -> 2C, fc3 -> L, mu -> L; the embedding is mu.
//     BEAT writes LeakyReLU(True) between its Linears: slope True = 1, the identity, kept so.
//   decoder (BEAT's PoseDecoderConv): fc1 L->2C, fc2 -> Cd W, viewed [B, Cd, W], tconv1 Cd->C k3,
//     tconv2 C->C k3 (each + LeakyReLU 0.2), conv1 C->2C k3, conv2 2C->D k3 -> [B, D, W].
//     BEAT's ConvTranspose1d(k3, stride 1, no padding) is the Conv1d with padding 2 on each side
//     and the flipped, transposed kernel: stored and trained in that Conv1d form.
// No normalisation layers (BEAT's BatchNorm): see docs/EVAL_EXTRACTOR.md.
#include <memory>
#include <string>
#include <vector>

#include "eval/extractor.hpp"
#include "kernels/conv1d.hpp"
#include "kernels/linear.hpp"
#include "train/trainable.hpp"
#include "train/trainer.hpp"
#include "train/windows.hpp"

namespace casg::eval {

// The layer table: the one description of the architecture (specs, packing, forward).
struct ConvSpec {
  std::string name;
  int64_t in = 0, out = 0, kernel = 0, stride = 1, pad = 0;
  bool leaky = false;  // followed by LeakyReLU(0.2)
};
struct LinearSpec {
  std::string name;
  int64_t in = 0, out = 0;
};
struct LayerTable {
  std::vector<ConvSpec> enc_conv, dec_conv;
  std::vector<LinearSpec> enc_fc, dec_fc;
};
LayerTable extractor_layers(const ExtractorConfig& c);

// "<layer>.weight" / "<layer>.bias" with PyTorch's default initialisation bounds (uniform in
// +-1/sqrt(fan_in), fan_in = in * kernel).
std::vector<model::ParamSpec> extractor_param_specs(const ExtractorConfig& c);
model::HostParams init_extractor_params(const ExtractorConfig& c, uint64_t seed);

struct ConvLayer {
  ConvSpec spec;
  Tensor w, b;  // [out, in, kernel], [out]
  Conv1dArgs args() const;
};
struct LinearLayer {
  LinearSpec spec;
  LinearWeights lw;
};
struct ExtractorNet {
  std::vector<ConvLayer> enc_conv, dec_conv;
  std::vector<LinearLayer> enc_fc, dec_fc;
  int64_t D = 0, W = 0, Cd = 0, L = 0;
};
// The host weights onto ctx's backend (names and shapes as extractor_param_specs).
ExtractorNet pack_extractor(Context& ctx, const ExtractorConfig& c, const model::HostParams& p);

// What the forward keeps for the backward: each conv's input, output z and activation y (y is
// z without an activation), each Linear's input.
struct ConvTrace {
  Tensor x, z, y;
};
struct Trace {
  std::vector<ConvTrace> enc_conv, dec_conv;
  std::vector<Tensor> enc_fc_in, dec_fc_in;
  Tensor z, recon;  // [B, L], [B, D, W]
};
// x [B, D, W] -> t.z [B, L].
void encode_forward(Context& ctx, const ExtractorNet& n, const Tensor& x, Trace& t);
// t.z -> t.recon [B, D, W].
void decode_forward(Context& ctx, const ExtractorNet& n, Trace& t);

// Gradients of every trained tensor, in the layouts the backward produces (Linear: w_t).
struct ConvGrads {
  Tensor w, b;
};
struct ExtractorGrads {
  std::vector<ConvGrads> enc_conv, dec_conv;
  std::vector<LinearGrads> enc_fc, dec_fc;
};
// Registers every tensor of `n` with `tr` under its parameter name.
ExtractorGrads register_extractor(Context& ctx, ExtractorNet& n, train::Trainable& tr);
// d recon -> gradients accumulated into g (through the decoder and the encoder).
void autoencoder_backward(Context& ctx, const ExtractorNet& n, const Trace& t, const Tensor& drecon,
                          ExtractorGrads& g);

// BEAT's loss: value[0] = mean |recon - x|, value[1] = delta_weight mean (Δrecon - Δx)² with Δ
// the difference of consecutive frames (the last axis). drecon (may be null) is overwritten
// with d(value[0] + value[1]) / d recon.
void reconstruction_loss(Context& ctx, const Tensor& recon, const Tensor& x, float delta_weight,
                         Tensor& value, Tensor* drecon);

// One normalised input window [D, W] (row-major, time last) from W consecutive encoder-layout
// rows of Dp floats starting at `rows`.
void fill_window(const Extractor& e, const std::vector<int>& columns, const float* rows, int64_t Dp,
                 float* out);

// A fresh extractor for the cache: o.config with the cache's frame rate and joints, the joint
// names of its skeleton.bvh, its input statistics for the chosen columns, weights seeded by o.seed.
Extractor initial_extractor(const train::Cache& cache, const ExtractorTrainOptions& o);

// Stage "extractor" of train::run_training: the autoencoder on the cache's windows.
class ExtractorTrainer : public train::Trainer {
 public:
  // e: config (fps and joints of the cache), joints, mean and std set; its params are the
  // starting weights.
  ExtractorTrainer(Context& ctx, const train::Cache& cache, const Extractor& e,
                   const ExtractorTrainOptions& o);
  ~ExtractorTrainer() override;
  const char* stage() const override { return "extractor"; }
  train::Terms step() override;
  train::Terms validate() override;
  train::Terms probe(bool with_grads) override;
  train::Trainable& trainable() override;
  // The extractor trains in minutes and is written once, at the end: no checkpoints, and it is
  // not a CASG model (these fail with a message saying so).
  train::Checkpoint save_state() override;
  void load_state(const train::Checkpoint& c) override;
  void write_back(model::CasgModel& m) override;

  // Loss terms averaged over `windows` (forward only).
  train::Terms evaluate(const std::vector<train::Window>& windows);
  const std::vector<train::Window>& train_windows() const;
  model::HostParams weights();  // the current weights, PyTorch layouts

 private:
  struct State;
  std::unique_ptr<State> s_;
};

}  // namespace casg::eval
