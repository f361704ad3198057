#pragma once
// One take of a dataset made into cache clips (train/prepare.cpp runs it on a batch of takes at
// a time): decoded at the model rate, then copied at each speed and mirrored, with its text
// embeddings.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "io/transcript.hpp"
#include "kernels/context.hpp"
#include "kernels/resample.hpp"
#include "model/clip_text.hpp"
#include "model/config.hpp"
#include "model/session.hpp"
#include "model/wavlm.hpp"
#include "motion/bvh.hpp"
#include "motion/smplx.hpp"
#include "text/bundled_vocab.hpp"
#include "text/clip_tokenizer.hpp"
#include "train/cache.hpp"
#include "train/prepare.hpp"
#include "train/takes.hpp"

namespace casg::train {

struct TextEncoder {
  Context ctx = Context::cpu();
  std::unique_ptr<model::ClipTextModel> model;
  std::optional<text::ClipTokenizer> own_tok;
  const text::ClipTokenizer* tok = nullptr;
  int64_t dim = 0;

  TextEncoder(const std::filesystem::path& dir, const std::filesystem::path& tok_path) {
    model = std::make_unique<model::ClipTextModel>(model::ClipTextModel::load(ctx, dir));
    tok = model->tokenizer();
    if (!tok || !tok_path.empty()) {
      std::filesystem::path p = tok_path;
      if (p.empty()) p = text::bundled_clip_vocab();
      own_tok = text::ClipTokenizer::load(p);
      tok = &*own_tok;
    }
    dim = int64_t(model->embed(ctx, fold({tok->bos(), tok->eos()}), true).size());
  }
  // A stand-in model with a smaller vocabulary than the tokenizer's: ids fold into
  // [0, vocab - 1) and EOS becomes vocab - 1 so it stays the argmax (HF's pool position).
  std::vector<int32_t> fold(std::vector<int32_t> ids) const {
    const auto& c = model->config();
    if (int64_t(ids.size()) > c.positions) {
      ids.resize(size_t(c.positions));
      ids.back() = tok->eos();
    }
    if (int64_t(tok->vocab_size()) > c.vocab)
      for (int32_t& id : ids)
        id = id == tok->eos() ? int32_t(c.vocab - 1) : int32_t(id % (c.vocab - 1));
    return ids;
  }
  std::vector<float> embed(const std::string& text) {
    return model->embed(ctx, fold(tok->tokenize(text, size_t(model->config().positions))), true);
  }
};

// The high-level audio features generation computes (model/pipeline: WavLMModel::hidden_state,
// then audio_high_forward's resample to the motion rate), once per take.
struct WavlmEncoder {
  Context ctx;
  std::unique_ptr<model::WavLMModel> model;
  CacheWavlm info;

  WavlmEncoder(const PrepareOptions& o, const model::ModelConfig& mc)
      : ctx(model::make_context(o.wavlm_on_cpu ? Backend::cpu : Backend::vulkan)) {
    model = std::make_unique<model::WavLMModel>(model::WavLMModel::load(ctx, o.wavlm_dir));
    const model::WavLMConfig& w = model->config();
    check(w.sample_rate == mc.sample_rate,
          o.wavlm_dir.string() + ": WavLM expects " + std::to_string(w.sample_rate) +
              " Hz audio, the model reads " + std::to_string(mc.sample_rate) + " Hz");
    const int n = int(w.layers) + 1;
    info.hidden_state = o.wavlm_layer < 0 ? n + o.wavlm_layer : o.wavlm_layer;
    check(info.hidden_state >= 0 && info.hidden_state < n,
          o.wavlm_dir.string() + ": --wavlm-layer " + std::to_string(o.wavlm_layer) +
              " is not one of its " + std::to_string(n) + " hidden states");
    info.model = std::filesystem::absolute(o.wavlm_dir).lexically_normal().string();
    info.dim = int(w.hidden);
    info.layers = int(w.layers);
    info.rate = w.frame_rate();
  }
  // [frames, dim] at fps.
  std::vector<float> features(const std::vector<float>& samples, int64_t frames, double fps) {
    const Tensor h = model->hidden_state(ctx, samples, info.hidden_state);
    Tensor y = ctx.zeros({1, frames, info.dim});
    resample_forward(ctx, h.reshaped({1, h.dim(0), h.dim(1)}), info.rate, fps, y);
    ctx.run();
    return ctx.read(y);
  }
};

// One take decoded at the model rate: motion, audio features (+ WavLM rows), words and split.
struct DecodedTake {
  motion::Motion motion;
  std::string source, speaker;
  int index = 0;
  int64_t frames = 0, val_from = 0;
  double duration = 0;  // seconds, what untimed words spread over
  std::vector<float> audio, wavlm;
  std::vector<float> labels;  // [frames, kLabelColumns] (beat), else empty
  std::vector<io::Word> words;
};

// `smplx`: the body model of a beat2 dataset's takes, else null. `labels`: BEAT's per-frame
// annotations, zero where the take has no file of them.
DecodedTake decode_take(const Take& t, int index, const PrepareOptions& opt,
                        const model::ModelConfig& mc, WavlmEncoder* wavlm,
                        const motion::SmplxModel* smplx, bool labels);

// The take's clip at `speed` and its mirror. The take as recorded keeps its split; a faster or
// slower copy is made of the training part only, so no validation frame reaches training at
// another speed (none when the training part is under kMinTakeFrames).
std::vector<CacheClip> copies_at_speed(const DecodedTake& d, double speed,
                                       const PrepareOptions& opt, const model::ModelConfig& mc,
                                       TextEncoder* text, int F, int Dw);

}  // namespace casg::train
