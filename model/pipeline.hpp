#pragma once
// Audio in, motion out: the whole CASG generation on one Context (Vulkan records everything and
// submits once; the CPU backend runs the same calls on the references).
//   host:   decode + resample the audio, log-mel + energy at 80 frames/s, resampled to 30 fps,
//           replicate-padded by the k31 conv's reach; the style clip's features, normalised
//   device: low-level (and WavLM) audio encoders, gesture encoder -> z, cell-state encoder, the
//           autoregressive loop with root integration and SEM refinement
//   host:   the final motion, trimmed per item, decoded to BVH.
// Batches pad every item to the longest with its own last feature frame, so an item's frames do
// not depend on what it is batched with.
#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "io/audio.hpp"
#include "kernels/context.hpp"
#include "model/casg_model.hpp"
#include "motion/bvh.hpp"

namespace casg::model {

struct GenerateInput {
  std::vector<float> samples;             // mono, at the model's sample rate
  const motion::Motion* style = nullptr;  // reference clip (the model's skeleton), or none
  std::string name;                       // for messages
};

// Beyond it a sample is noise, and an mdn head's σ · T overflows long before float does.
inline constexpr float kMaxTemperature = 10.0f;

struct GenerateOptions {
  bool sem = true;           // --no-sem turns the SEM refinement off
  float sem_weight = -1.0f;  // --sem-weight: the SEM's blend weight (< 0: the config's sem.weight)
  // The sampling temperature: of z (0: z = mu; else z = mu + temperature * sigma * eps, for a
  // style clip), of a token head's codes and of an mdn head's frames (0: the most likely).
  float temperature = 0;
  uint64_t seed = 0;  // eps's seed, and the mdn and token heads' Philox key
  int64_t top_k = 0;  // the token head draws among the k most likely codes (0: all)
  const WavlmHiddenFn* wavlm = nullptr;  // required by models with a WavLM branch
};

struct GeneratedMotion {
  int64_t frames = 0;
  std::vector<float> rows;  // frames x prediction_dims (raw units, integrated root)
};

// Decoded, resampled to the model's rate, loudness-normalised when the config says so. Errors
// name the file: unreadable, empty, or shorter than one STFT window.
io::Audio load_model_audio(const std::filesystem::path& path, const ModelConfig& c);
// The same steps for audio already in memory (the Python bindings' PCM): resampled to the
// model's rate, loudness-normalised when the config says so, length checked; `name` in errors.
io::Audio prepare_model_audio(io::Audio a, const ModelConfig& c, const std::string& name);
void check_audio_length(size_t n_samples, const ModelConfig& c, const std::string& name);

std::vector<GeneratedMotion> generate(Context& ctx, const PackedModel& m,
                                      const std::vector<GenerateInput>& in,
                                      const GenerateOptions& opt);

// generate()'s first half: the items' audio embeddings [B, A, Tmax] (padded as above), their
// style codes z [B, S] and their frame counts.
struct EncodedInputs {
  Tensor audio, z;
  std::vector<int64_t> frames;
};
EncodedInputs encode_inputs(Context& ctx, const PackedModel& m,
                            const std::vector<GenerateInput>& in, const GenerateOptions& opt);
// The model's skeleton at the model's frame rate.
motion::Motion to_bvh(const CasgModel& m, const GeneratedMotion& g);

// z [B, S] for the items' style clips (temperature and seed as in opt).
Tensor style_codes(Context& ctx, const PackedModel& m,
                   const std::vector<const motion::Motion*>& styles, const GenerateOptions& opt);

// Streaming: samples arrive in chunks; frames come out as soon as every input they depend on is
// there (the STFT window, the resampling neighbours, the k31 conv's +-15 frames and, with SEM,
// the end of their SEM window). The frames equal generate()'s for the same audio (up to float
// rounding of differently blocked CPU GEMMs in the mel front end). A stream keeps only what its
// next frames need (the samples of STFT windows to come, the mel and feature rows their
// resampling and conv read, the frames SEM may still change), so its memory does not grow
// with its length.
class StreamGenerator {
 public:
  StreamGenerator(Context& ctx, const PackedModel& m, const GenerateOptions& opt,
                  const motion::Motion* style);
  // Appends samples (model rate); returns the frames that became final (maybe none).
  GeneratedMotion push(const float* samples, size_t n);
  GeneratedMotion finish();  // end of stream: everything left
  int64_t frames_out() const { return emitted_; }

  // push() on several streams at once, chunks[i] to streams[i]: their work and the read back of
  // their motion are recorded into `ctx` and submitted once (Vulkan), one wait for n streams
  // instead of n. Each stream's frames equal its own push() (the same kernels in the same
  // order); the streams may use different models of one backend.
  static std::vector<GeneratedMotion> push_together(
      Context& ctx, const std::vector<StreamGenerator*>& streams,
      const std::vector<std::pair<const float*, size_t>>& chunks);

 private:
  GeneratedMotion advance(bool ended);
  void record(Context& rec, bool ended);  // steps 1-3 of advance, recorded into rec
  int64_t final_frames(bool ended) const;
  GeneratedMotion take_final(const std::vector<float>& motion, bool ended);
  void forget_used();  // drops the samples and rows no frame to come reads
  int64_t samples_in() const { return sample_base_ + int64_t(samples_.size()); }
  Context& ctx_;
  const PackedModel& m_;
  GenerateOptions opt_;
  ArSession session_;
  // samples_ holds samples [sample_base_, samples_in()), mel_ rows [mel_base_, mel_done_) and
  // feats_ rows [feat_base_, feat_done_), F floats a row.
  std::vector<float> samples_, mel_, feats_;
  int64_t sample_base_ = 0, mel_base_ = 0, feat_base_ = 0;
  int64_t mel_done_ = 0, feat_done_ = 0, emitted_ = 0;
  bool finished_ = false;
};

}  // namespace casg::model
