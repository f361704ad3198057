#pragma once
// A tiny synthetic dataset for the training tests: a 4-joint skeleton with sinusoidal motion
// (BVH, 30 fps) and a matching 16 kHz WAV of tones, plus a tiny model config and the options
// that embed text with the bundled test CLIP.
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "model/config.hpp"
#include "train/prepare.hpp"

namespace casg::train_fixture {

inline void write_synthetic_bvh(const std::filesystem::path& p, int frames, double phase) {
  std::ofstream o(p);
  o << "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition "
       "Zrotation Yrotation Xrotation\n"
       "  JOINT Spine2\n  {\n    OFFSET 0 10 0\n    CHANNELS 3 Zrotation Yrotation Xrotation\n"
       "    JOINT LeftArm\n    {\n      OFFSET 5 5 0\n      CHANNELS 3 Zrotation Yrotation "
       "Xrotation\n"
       "      End Site\n      {\n        OFFSET 5 0 0\n      }\n    }\n"
       "    JOINT RightArm\n    {\n      OFFSET -5 5 0\n      CHANNELS 3 Zrotation Yrotation "
       "Xrotation\n"
       "      End Site\n      {\n        OFFSET -5 0 0\n      }\n    }\n  }\n}\n";
  o << "MOTION\nFrames: " << frames << "\nFrame Time: 0.0333333333\n";
  for (int f = 0; f < frames; ++f) {
    const double t = f / 30.0 + phase;
    o << 2 * std::sin(t) << " " << 90 + std::sin(2 * t) << " " << t * 3 << " "
      << 5 * std::sin(3 * t) << " " << 20 * t << " 0 " << 10 * std::sin(t) << " 0 0 "
      << 30 * std::sin(4 * t) << " 0 " << 20 * std::cos(2 * t) << " " << -30 * std::sin(3 * t)
      << " 5 0\n";
  }
}

inline void write_synthetic_wav(const std::filesystem::path& p, double seconds, double freq) {
  const int sr = 16000;
  const int n = int(seconds * sr);
  std::vector<int16_t> s(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i)
    s[size_t(i)] = int16_t(8000 * std::sin(2 * M_PI * freq * i / sr) *
                           (0.5 + 0.5 * std::sin(2 * M_PI * 2.0 * i / sr)));
  std::ofstream o(p, std::ios::binary);
  auto u32 = [&](uint32_t v) { o.write(reinterpret_cast<const char*>(&v), 4); };
  auto u16 = [&](uint16_t v) { o.write(reinterpret_cast<const char*>(&v), 2); };
  o.write("RIFF", 4);
  u32(36 + uint32_t(n) * 2);
  o.write("WAVEfmt ", 8);
  u32(16), u16(1), u16(1), u32(sr), u32(sr * 2), u16(2), u16(16);
  o.write("data", 4);
  u32(uint32_t(n) * 2);
  o.write(reinterpret_cast<const char*>(s.data()), std::streamsize(n * 2));
}

// Two good takes (3 s and 2.5 s), one with a transcript.
inline void write_synthetic_dataset(const std::filesystem::path& dir) {
  std::filesystem::create_directories(dir / "spk1");
  write_synthetic_bvh(dir / "spk1/a.bvh", 90, 0.0);
  write_synthetic_wav(dir / "spk1/a.wav", 3.0, 220);
  std::ofstream(dir / "spk1/a.txt") << "hello there this is a tiny test of the training code";
  write_synthetic_bvh(dir / "spk1/b.bvh", 75, 1.0);
  write_synthetic_wav(dir / "spk1/b.wav", 2.5, 330);
}

inline model::ModelConfig tiny_config() {
  model::ModelConfig c = model::preset_config("casg-small");
  c.audio_channels = 8;
  c.audio_dim = 8;
  c.audio_kernel = 5;
  c.style_dim = 8;
  c.style_hidden = 8;
  c.style_heads = 2;
  c.hidden = 16;
  c.sem_hidden = 8;
  c.sem_latent = 4;
  c.sem_codes = 8;
  c.sem_window = 8;
  return c;
}

// Text embeddings by the bundled tiny CLIP text model, over windows of tiny_config's SEM window
// every half window.
inline void embed_text_with_the_test_clip(train::PrepareOptions& o) {
  o.clip_dir = std::filesystem::path(CASG_TEST_DATA) / "model/clip";
  o.clip_tokenizer =
      std::filesystem::path(CASG_SOURCE_DIR) / "data/clip/bpe_simple_vocab_16e6.txt.gz";
  o.text_window = tiny_config().sem_window;
  o.text_stride = o.text_window / 2;
}

}  // namespace casg::train_fixture
