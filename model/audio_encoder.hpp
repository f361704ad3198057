#pragma once
// Audio encoders (paper §3; ZeroEGGS' speech encoder).
//   Front end (host, audio/mel's CPU reference, on either backend): log-mel ln(max(mel, 1e-10))
//   of n_mels bands plus log frame energy ln(max(sum of the power spectrum, 1e-10)) per STFT
//   frame (16 kHz, n_fft 800, hop 200: 80 frames/s), linearly resampled to the motion frame rate
//   (kernels/resample's convention) -> [T, n_mels + 1]. Offline and streaming generation both
//   use it, not audio/mel_gpu (`casg features mel`, `bench wavlm`): `train prepare` writes its
//   caches with this same function, so generation sees exactly the features training saw;
//   mel_gpu gives neither the energy row nor the natural log; and on lavapipe it is the slower
//   (10 s of audio: 0.067 s against the CPU's 0.010 s, docs/BENCHMARKS.md "WavLM and mel on
//   Vulkan"), milliseconds either way beside the generator's frames.
//   Low-level encoder (device): [B, F, T] -> Conv1d k1 + ELU -> Conv1d k31 replicate pad + ELU ->
//   frame-wise Linear (a Conv1d k1) + ELU -> [B, A, T].
//   High-level encoder (device): WavLM hidden states [B, Tw, Dw] at 50 frames/s -> resampled to T
//   frames -> Linear + ELU -> [B, A2, T].
#include <functional>
#include <vector>

#include "kernels/context.hpp"
#include "kernels/linear.hpp"
#include "model/config.hpp"
#include "model/params.hpp"
#include "model/weights_init.hpp"

namespace casg::model {

struct AudioEncoderWeights {
  Tensor c1w, c1b, c2w, c2b, lw, lb;  // conv weights [out, in, k]
  LinearWeights high;
  bool has_high = false;
  int64_t F = 0, C = 0, A = 0, K = 0, A2 = 0;
  std::vector<float> row_mean, row_std;  // [F] each, host; empty: rows go in raw
  struct Grads {
    Tensor c1w, c1b, c2w, c2b, lw, lb;
    LinearGrads high;
  } grad;  // training's (train/trainable), accumulated by the backwards below
};
// The module's parameter list (model/params.hpp).
void visit_audio_encoder_params(ParamVisitor& v, const ModelConfig& c, AudioEncoderWeights& w);
AudioEncoderWeights pack_audio_encoder(Context& ctx, const HostParams& p, const ModelConfig& c);

// Front-end rows [n, F] standardised in place, (x − mean) / std per feature, with the model's
// statistics (nothing when the model reads raw rows): what the low-level encoder is fed, in
// training and at generation.
void normalize_audio_rows(const AudioEncoderWeights& w, std::vector<float>& rows);

// Motion frames for n samples at the model's sample rate: round(duration * fps).
int64_t motion_frame_count(size_t n_samples, const ModelConfig& c);
int64_t mel_frame_count(size_t n_samples, const ModelConfig& c);  // 1 + n / hop (centred STFT)

// Front-end rows [first, first + count) of the STFT frames for the first n samples (the rest of
// the signal treated as zeros): [count, n_mels + 1].
std::vector<float> mel_energy_frames(const float* samples, size_t n, int64_t first, int64_t count,
                                     const ModelConfig& c);
// Motion-rate rows [i0, i1) resampled from mel-rate rows [0, Tm) (exact for any i whose source
// rows are inside [0, Tm); needs only rows floor(i * ratio) and the next). `mel` holds rows
// [row_base, Tm): a stream keeps only those it still needs.
std::vector<float> resample_rows(const std::vector<float>& mel, int64_t Tm, int64_t F, int64_t i0,
                                 int64_t i1, const ModelConfig& c, int64_t row_base = 0);
// The whole front end for one clip: [T, F] with T = motion_frame_count.
std::vector<float> audio_features(const std::vector<float>& samples, const ModelConfig& c);

// What the low-level encoder's backward needs: each conv's output before its ELU (pre) and
// after (post; the third's is `out`).
struct AudioLowActivations {
  Tensor pre1, post1, pre2, post2, pre3;
};

// feats [B, F, Tw]; pad frames of replicate padding each side of the k31 conv (pad_full =
// (K - 1) / 2 for a whole clip, 0 for a window that already holds its neighbours);
// out [B, A, Tw + 2 pad - (K - 1)]. With `saved` (training) each ELU runs apart from its conv and
// both tensors are kept; without (generation) the ELU is fused into the conv. The same values.
void audio_low_forward(Context& ctx, const AudioEncoderWeights& w, const Tensor& feats, int64_t pad,
                       Tensor& out, AudioLowActivations* saved = nullptr);
// dout [B, A, To] -> the encoder's weight gradients (w.grad, accumulated); the features take
// none (they are data). The k31 conv's padding must be 0 (training's windows hold their context).
void audio_low_backward(Context& ctx, AudioEncoderWeights& w, const Tensor& feats,
                        const AudioLowActivations& s, const Tensor& dout);

// What the high-level branch's backward needs: its input at the motion rate and the Linear's
// output before the ELU.
struct AudioHighActivations {
  Tensor rows, pre;  // [B·T, Dw], [B·T, A2]
};
// hidden [B, Tw, Dw] at `rate` frames/s -> out [B, A2, T] at the motion rate. With `saved`
// (training) the ELU runs apart from the Linear and both are kept; the same values.
void audio_high_forward(Context& ctx, const AudioEncoderWeights& w, const Tensor& hidden,
                        double rate, double fps, Tensor& out,
                        AudioHighActivations* saved = nullptr);
// dout [B, A2, T] -> the branch's weight gradients (w.grad.high, accumulated).
void audio_high_backward(Context& ctx, AudioEncoderWeights& w, const AudioHighActivations& s,
                         const Tensor& dout);

// The WavLM boundary (model/wavlm, another module): hidden states [Tw, Dw] of the configured
// layer for 16 kHz samples, as a tensor on ctx's backend.
using WavlmHiddenFn = std::function<Tensor(Context& ctx, const std::vector<float>& samples)>;

}  // namespace casg::model
