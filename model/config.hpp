#pragma once
// ModelConfig: the architecture, sizes, frame rate and feature layout of a CASG model, stored as
// a model directory's config.json (docs/MODEL.md lists every field). Two presets:
//   casg-base   ZeroEGGS-sized: generator GRU 1024 x 2, audio and style embeddings 64
//   casg-small  small and fast (tests, CI)
// Derived sizes (pose_dims, input widths, ...) are methods, never stored twice.
#include <filesystem>
#include <string>

#include "io/output_dir.hpp"

namespace casg::model {

// What makes a directory a model (config.json's format): what `init` / `train sem --out` may
// write into with --overwrite (io/output_dir.hpp's rule).
inline const io::OutputDirRule kModelDir{"model", "config.json", "casg-model"};

// config.json's version: 2 added the temporal SEM (sem.stride, sem.single_code); version 1
// files still load as the single-code SEM they were (docs/MODEL.md "Config versions").
inline constexpr int kConfigVersion = 2;

struct ModelConfig {
  std::string preset = "casg-small";
  bool trained = false;
  double fps = 30.0;
  int sample_rate = 16000;

  // Low-level audio front end (log-mel + energy) and encoder.
  int n_fft = 800, hop = 200, n_mels = 80;
  double fmin = 20.0, fmax = 7600.0;
  bool loudness_normalize = false;  // off by default: streaming equals offline exactly
  double loudness_lufs = -20.0;     // target when loudness_normalize (ZeroEGGS: -20)
  int audio_channels = 64;          // Conv1d k1 and k31 width
  int audio_kernel = 31;            // replicate padding, (k - 1) / 2 each side
  int audio_dim = 64;               // low-level embedding per frame
  // The front end's rows are standardised with the training statistics in the model
  // (norm.audio.mean, norm.audio.std), as ZeroEGGS does; models made before this read raw rows.
  bool normalize_audio = true;

  // High-level audio (WavLM hidden states); wavlm_path empty = no such branch.
  std::string wavlm_path;
  int wavlm_dim = 768;     // hidden size of the WavLM model
  int wavlm_layer = -1;    // which hidden state (-1: last)
  double wavlm_rate = 50;  // WavLM frames per second (20 ms hop)
  int wavlm_embed = 64;    // high-level embedding per frame

  // Motion features.
  int joints = 75;
  std::string root_joint, direction_joint;  // empty: motion/ defaults (Spine2, Hips)

  // Gesture (style) encoder.
  int style_dim = 64;      // z
  int style_hidden = 512;  // first conv's channels
  int style_kernel = 3;
  int style_heads = 4;
  int style_blocks = 1;

  // Generator.
  int hidden = 1024;
  int layers = 2;
  // What the output Linear predicts per frame: "regression" (the pose itself, the paper's),
  // "mdn" (a mixture of `mixtures` diagonal Gaussians over it, sampled at generation:
  // kernels/mdn.hpp, docs/MODEL.md "The mixture-density head") or "tokens" (the pose, given a
  // SEM code every sem.stride frames that a second Linear predicts and generation samples:
  // docs/MODEL.md "SEM codes as tokens"). Configs without the field are regression models.
  std::string head = "regression";
  int mixtures = 0;  // mdn: K components

  // SEM (stage-1 VQ-VAE, model/sem.hpp), crossfaded into the generated motion window by window
  // (ar_blend): a code every sem_stride frames of a sem_window-frame window.
  bool sem_enabled = true;
  int sem_hidden = 256;
  int sem_layers = 1;
  int sem_latent = 64;
  int sem_codes = 512;
  int sem_window = 32;
  int sem_stride = 4;
  // How the decoder sees the codes between their frames: "linear" (interpolated between
  // neighbouring codes' segment centres) or "hold" (each code for its r frames, which jumps at
  // every code boundary: measured in docs/TRAINING.md "The temporal SEM"); model/sem.hpp.
  std::string sem_upsample = "linear";
  // Models of config version 1: one code per window from the encoder's last state, the decoder
  // from a zero state (sem.stride = sem.window). They generate as they did; the trainer refuses.
  bool sem_single_code = false;
  // 0: off. Today's single-code SEM made every measure worse at 0.25, 0.5 and 1 (docs/TRAINING.md
  // "The SEM, crossfaded"), so new models leave it off; `generate --sem-weight` turns it on.
  double sem_weight = 0.0;

  // Derived sizes.
  int pose_dims() const { return 6 + 15 * joints; }         // encoder layout
  int prediction_dims() const { return 15 + 15 * joints; }  // prediction layout
  bool mdn_head() const { return head == "mdn"; }
  bool token_head() const { return head == "tokens"; }
  int token_dims() const { return token_head() ? sem_latent : 0; }  // the code's input columns
  // The output Linear's width: the prediction, or the mixture's [K logits | K·D means |
  // K·D log-sigmas].
  int head_dims() const {
    return mdn_head() ? mixtures * (1 + 2 * prediction_dims()) : prediction_dims();
  }
  int mel_features() const { return n_mels + 1; }  // log-mel | log energy
  bool has_wavlm() const { return !wavlm_path.empty(); }
  int audio_embed_dims() const { return audio_dim + (has_wavlm() ? wavlm_embed : 0); }
  // Generator input per frame [pose | low audio | high audio | z | the token head's code], and
  // its width padded to a multiple of 4 (zero weights in the padding) so every GEMV takes the
  // vec4 path.
  int input_dims() const { return pose_dims() + audio_embed_dims() + style_dim + token_dims(); }
  int input_padded() const { return (input_dims() + 3) / 4 * 4; }
  int gru_input_padded() const { return hidden + input_padded(); }  // [ELU(Linear(x)) | x]
  int audio_pad() const { return (audio_kernel - 1) / 2; }
  int sem_codes_per_window() const { return sem_window / sem_stride; }

  void validate() const;  // throws casg::Error naming the bad field
};

ModelConfig preset_config(const std::string& name);  // "casg-base" | "casg-small"

// config.json <-> ModelConfig; errors name the file and the field.
ModelConfig load_config(const std::filesystem::path& path);
void save_config(const std::filesystem::path& path, const ModelConfig& c);
std::string config_json(const ModelConfig& c);

}  // namespace casg::model
