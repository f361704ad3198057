// Issue 31, finite values: no NaN or infinity is written with exit 0. Weights are checked when
// loaded, input samples bounded, features checked when read and every output before it is
// written; each refusal names where the bad value came from.
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "io/atomic_file.hpp"
#include "io/npy.hpp"
#include "io/safetensors_writer.hpp"
#include "io/weights.hpp"
#include "motion/bvh.hpp"
#include "motion/feature_file.hpp"
#include "motion/features.hpp"
#include "tests/cli/hostile.hpp"

namespace casg::test {
namespace {

namespace fs = std::filesystem;

// A mono 16 kHz IEEE-float WAV (format 3) holding `samples` as they are, huge values included.
void write_float_wav(const std::string& path, const std::vector<float>& samples) {
  std::ofstream f(path, std::ios::binary);
  auto u32 = [&](uint32_t v) { f.write(reinterpret_cast<const char*>(&v), 4); };
  auto u16 = [&](uint16_t v) { f.write(reinterpret_cast<const char*>(&v), 2); };
  const uint32_t bytes = uint32_t(4 * samples.size());
  f.write("RIFF", 4);
  u32(36 + bytes);
  f.write("WAVEfmt ", 8);
  u32(16);
  u16(3);  // WAVE_FORMAT_IEEE_FLOAT
  u16(1);
  u32(16000);
  u32(16000 * 4);
  u16(4);
  u16(32);
  f.write("data", 4);
  u32(bytes);
  f.write(reinterpret_cast<const char*>(samples.data()), std::streamsize(bytes));
}

// One second of a quiet tone with sample `at` set to `value`.
std::vector<float> tone_with(size_t at, float value) {
  std::vector<float> s(16000);
  for (size_t i = 0; i < s.size(); ++i) s[i] = 0.1f * std::sin(float(i) * 0.05f);
  s[at] = value;
  return s;
}

// The model folder's weights with element `at` of tensor `name` set to `value` (F32 tensors).
void poison_weight(const std::string& model_dir, const std::string& name, size_t at, float value) {
  const fs::path file = fs::path(model_dir) / "model.safetensors";
  io::SafetensorsWriter out;
  {
    const io::WeightFile w(file);
    for (const std::string& n : w.names()) {
      const io::TensorView& t = w.get(n);
      std::vector<uint8_t> bytes = w.get_bytes(n);
      if (n == name) {
        ASSERT_EQ(t.dtype, io::DType::F32) << n;
        ASSERT_LT(at, size_t(t.numel())) << n;
        std::memcpy(bytes.data() + 4 * at, &value, 4);
      }
      out.add_bytes(n, t.dtype, t.shape, std::move(bytes));
    }
  }
  out.write(file);
}

// The first F32 tensor of the model whose name holds `part`.
std::string tensor_named(const std::string& model_dir, const std::string& part) {
  const io::WeightFile w(fs::path(model_dir) / "model.safetensors");
  for (const std::string& n : w.names())
    if (n.find(part) != std::string::npos && w.get(n).dtype == io::DType::F32) return n;
  ADD_FAILURE() << "no tensor named *" << part << "*";
  return "";
}

class HostileFinite : public HostileCli {
 protected:
  // A few frames of the ZEGGS take encoded (prediction layout, what generate emits), with its
  // sidecar, and the skeleton they decode onto: what a motion decode case damages.
  static std::string features(const std::string& name, motion::FeatureClip* out = nullptr) {
    motion::Motion m = motion::read_bvh(kZeggsTake + ".bvh");
    m.frames = 4;
    m.values.resize(size_t(4) * size_t(m.skeleton.channel_count));
    motion::FeatureClip clip =
        motion::encode_features(m, {}, motion::FeatureLayout::Kind::Prediction);
    if (out) *out = clip;
    motion::save_features(path(name + ".npy"), clip, m.skeleton);
    return path(name + ".npy");
  }
  static void resave(const std::string& npy, const motion::FeatureClip& clip) {
    io::write_file_atomic(npy, io::npy_bytes({clip.frames, clip.layout.dims}, "<f4", 4,
                                             {reinterpret_cast<const char*>(clip.data.data()),
                                              clip.data.size() * 4}));
  }
  static CliRun decode(const std::string& npy, const std::string& extra = "") {
    return run_casg("motion decode --features " + npy + " --skeleton " + kZeggsTake + ".bvh -o " +
                    path("d.bvh") + " " + extra);
  }
};

TEST_F(HostileFinite, HugeFloatSamplesAreRefusedByGenerateStreamAndMel) {
  const std::string wav = path("huge.wav");
  write_float_wav(wav, tone_with(1234, 1e30f));
  const std::string needle = wav + ": sample 1234";
  EXPECT_TRUE(refused(
      run_casg("generate -m " + model() + " -f " + wav + " -o " + path("g.bvh") + " --device cpu"),
      needle));
  EXPECT_TRUE(refused(run_casg("generate --stream -m " + model() + " -f " + wav + " -o " +
                               path("s.bvh") + " --device cpu"),
                      "sample 1234"));
  EXPECT_TRUE(refused(run_casg("features mel --audio " + wav + " -o " + path("mel.npy")), needle));
  EXPECT_FALSE(fs::exists(path("g.bvh")) || fs::exists(path("s.bvh")) ||
               fs::exists(path("mel.npy")));
}

// `--lufs 1000` gave all NaN. The option's range refuses it now; the gain check behind it (for a
// target in range that would still overflow) is Audio.HugeSamplesAndOverflowingGains's.
TEST_F(HostileFinite, ALoudnessTargetThatWouldOverflowIsRefused) {
  const std::string wav = path("tone.wav");
  write_float_wav(wav, tone_with(0, 0.0f));
  EXPECT_TRUE(refused(run_casg("features mel --audio " + wav + " --lufs 1000 -o " + path("l.npy")),
                      "--lufs: must be in [-70, 0]"));
  EXPECT_FALSE(fs::exists(path("l.npy")));
}

TEST_F(HostileFinite, ANanWeightOrAnInfStyleRowIsRefusedAtLoadNamingTheTensor) {
  for (const auto& [part, value] :
       {std::pair<std::string, float>{"bias", std::numeric_limits<float>::quiet_NaN()},
        {"style", std::numeric_limits<float>::infinity()}}) {
    const std::string m = model_copy("poisoned_" + part);
    const std::string tensor = tensor_named(m, part);
    poison_weight(m, tensor, 1, value);
    const CliRun r = run_casg("generate -m " + m + " -f " + kSpeechWav + " -o " + path("p.bvh") +
                              " --device cpu");
    EXPECT_TRUE(
        refused(r, "tensor '" + tensor + "': element 1 is " + (std::isnan(value) ? "nan" : "inf")))
        << part;
    EXPECT_FALSE(fs::exists(path("p.bvh")));
  }
}

TEST_F(HostileFinite, DecodeRefusesNanZeroRotationsAndHugeFeatures) {
  motion::FeatureClip clip;
  const std::string npy = features("f", &clip);
  ASSERT_EQ(decode(npy).status, 0);  // the undamaged clip decodes

  motion::FeatureClip nan = clip;
  nan.data[size_t(2) * size_t(clip.layout.dims) + 7] = std::numeric_limits<float>::quiet_NaN();
  resave(npy, nan);
  EXPECT_TRUE(refused(decode(npy), npy + ": frame 2, feature 7 is nan"));

  motion::FeatureClip zero = clip;
  std::fill_n(zero.data.begin() + clip.layout.dims + clip.layout.rotation(3), 6, 0.0f);
  resave(npy, zero);
  EXPECT_TRUE(
      refused(decode(npy), "frame 1, joint " +
                               motion::read_bvh(kZeggsTake + ".bvh").skeleton.joints[3].name +
                               ": the rotation's two axes are zero"));

  motion::FeatureClip huge = clip;
  std::fill(huge.data.begin(), huge.data.end(), 1e30f);
  resave(npy, huge);
  const CliRun r = decode(npy);
  // Equal axes are parallel: refused; whatever is written must hold no NaN.
  EXPECT_TRUE(refused(r, npy)) << r.output;
  fs::remove(path("d.bvh"));
}

TEST_F(HostileFinite, DecodeRefusesAnIntegerFeatureFile) {
  motion::FeatureClip clip;
  const std::string npy = features("ints", &clip);
  const std::vector<int32_t> ints(clip.data.size(), 1);
  io::write_file_atomic(
      npy, io::npy_bytes({clip.frames, clip.layout.dims}, "<i4", 4,
                         {reinterpret_cast<const char*>(ints.data()), ints.size() * 4}));
  EXPECT_TRUE(refused(decode(npy), npy + ": features must be float32 or float64"));
}

TEST_F(HostileFinite, DecimalsBeyondWhatTheWriterPrintsAreRefused) {
  const std::string npy = features("dec");
  for (const char* d : {"2147483647", "500", "1000", "18"}) {
    EXPECT_TRUE(refused(decode(npy, std::string("--decimals ") + d), "decimals")) << d;
    EXPECT_FALSE(fs::exists(path("d.bvh"))) << d;
  }
  ASSERT_EQ(decode(npy, "--decimals 17").status, 0);
  const std::string text = io::read_file(path("d.bvh"));
  EXPECT_EQ(text.find('\0'), std::string::npos);
  EXPECT_NO_THROW(motion::read_bvh(path("d.bvh")));
  fs::remove(path("d.bvh"));
}

TEST_F(HostileFinite, EncodeRefusesAPositionBeyondFloat) {
  std::string bvh = io::read_file(kZeggsTake + ".bvh");
  // Four frames, the root's Xposition of the third 1e308 (a finite double, not a float).
  const size_t motion_at = bvh.find("MOTION");
  const size_t rows = bvh.find('\n', bvh.find("Frame Time:", motion_at)) + 1;
  std::vector<std::string> frames;
  for (size_t at = rows; frames.size() < 4;) {
    const size_t end = bvh.find('\n', at);
    frames.push_back(bvh.substr(at, end - at));
    at = end + 1;
  }
  frames[2] = "1e308" + frames[2].substr(frames[2].find(' '));
  std::string text = bvh.substr(0, motion_at) + "MOTION\nFrames: 4\nFrame Time: 0.0333333\n";
  for (const std::string& f : frames) text += f + "\n";
  const std::string in = path("huge.bvh");
  io::write_file_atomic(in, text);
  EXPECT_TRUE(refused(run_casg("motion encode --bvh " + in + " -o " + path("e.npy")),
                      in + ": features: frame "));
  EXPECT_FALSE(fs::exists(path("e.npy")) || fs::exists(path("e.json")));
}

TEST_F(HostileFinite, FrechetRefusesMoreDimensionsThanItCanSolve) {
  const std::vector<float> wide(size_t(3) * 5000, 0.5f);
  const std::string npy = path("wide.npy");
  io::write_npy(npy, {3, 5000}, wide.data());
  EXPECT_TRUE(refused(run_casg("eval frechet " + npy + " " + npy), npy + ": 5000 feature"));
}

TEST_F(HostileFinite, AnOverflowingDelayIsNotScoredAsNoDelay) {
  const CliRun r = run_casg("eval --baseline reference-delayed --delay 1e308 -f " + kZeggsTake +
                            ".wav --reference " + kZeggsTake + ".bvh");
  EXPECT_TRUE(refused(r, "--delay")) << r.output;
}

}  // namespace
}  // namespace casg::test
