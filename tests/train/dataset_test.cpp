#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>

#include "core/error.hpp"
#include "io/atomic_file.hpp"
#include "io/audio.hpp"
#include "io/npy.hpp"
#include "kernels/resample.hpp"
#include "model/pipeline.hpp"
#include "model/wavlm.hpp"
#include "tests/error_of.hpp"
#include "tests/leftovers.hpp"
#include "tests/train/synthetic_data.hpp"
#include "train/cache.hpp"
#include "train/prepare.hpp"
#include "train/windows.hpp"

namespace fs = std::filesystem;
using namespace casg;

namespace {

// Each test's folder under the system temp dir, removed after the test however it ends.
class Dataset : public ::testing::Test {
 protected:
  void TearDown() override {
    if (!dir_.empty()) fs::remove_all(dir_);
  }
  // A fresh, empty folder for this test.
  fs::path tmpdir(const std::string& name) {
    dir_ = fs::temp_directory_path() /
           ("casg_dataset_test_" + name + "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    return dir_;
  }
  // A fresh folder holding the synthetic dataset in data/.
  fs::path synthetic_dataset_dir(const std::string& name) {
    const fs::path d = tmpdir(name);
    train_fixture::write_synthetic_dataset(d / "data");
    return d;
  }

 private:
  fs::path dir_;
};

// Options for the synthetic dataset under d/data into d/cache, without progress output.
train::PrepareOptions synthetic_options(const fs::path& d) {
  train::PrepareOptions o;
  o.data = d / "data";
  o.out = d / "cache";
  o.verbose = false;
  return o;
}
}  // namespace

TEST_F(Dataset, PrepareSkipsBadFilesAndCountsThem) {
  const fs::path d = synthetic_dataset_dir("prep");
  std::ofstream(d / "data/spk1/bad.bvh") << "HIERARCHY\nROOT Hips\n{ garbage";
  train_fixture::write_synthetic_wav(d / "data/spk1/bad.wav", 1.0, 100);
  train_fixture::write_synthetic_bvh(d / "data/spk1/nowav.bvh", 40, 0.0);
  train::PrepareOptions o = synthetic_options(d);
  o.val_seconds = 0.5;
  train_fixture::embed_text_with_the_test_clip(o);
  const train::PrepareReport r = train::prepare_cache(o, train_fixture::tiny_config());
  EXPECT_EQ(r.takes, 2);
  EXPECT_EQ(r.skipped, 2);
  EXPECT_FALSE(casg::test::has_leftovers(d / "cache"));
  const train::Cache c = train::load_cache(d / "cache");
  ASSERT_EQ(c.clips.size(), 4u);  // two takes + mirrors
  EXPECT_EQ(c.skipped, 2);
  EXPECT_EQ(c.Dp, 6 + 15 * c.joints);
  EXPECT_EQ(c.Dpred, 15 + 15 * c.joints);
  EXPECT_EQ(c.F, 81);
  EXPECT_EQ(c.text_dim, 24);
  EXPECT_EQ(c.clips[0].frames, 90);
  EXPECT_EQ(c.clips[0].val_from, 90 - 15);
  EXPECT_TRUE(c.clips[1].mirrored);
  EXPECT_EQ(int64_t(c.clips[0].text.size()), ((90 - 8) / 4 + 1) * 24);
  // Take b has no transcript: its windows' rows are zero, read as no words.
  EXPECT_NE(train::window_text(c, {0, 40}), nullptr);
  EXPECT_EQ(train::window_text(c, {2, 40}), nullptr);
  EXPECT_TRUE(std::all_of(c.clips[2].text.begin(), c.clips[2].text.end(),
                          [](float v) { return v == 0.0f; }));
  EXPECT_FALSE(std::all_of(c.clips[0].text.begin(), c.clips[0].text.end(),
                           [](float v) { return v == 0.0f; }));
  EXPECT_EQ(c.in_stats.dims(), c.Dp);
  // The mirror differs from its source but has the same audio.
  EXPECT_NE(c.clips[0].pose, c.clips[1].pose);
  EXPECT_EQ(c.clips[0].audio, c.clips[1].audio);
  // A version-1 cache embedded "" for a window without words: with text, it is refused.
  const std::string index = io::read_file(d / "cache/index.json");
  std::string v1 = index;
  const size_t at = v1.find("\"version\": 2");
  ASSERT_NE(at, std::string::npos);
  v1.replace(at, 12, "\"version\": 1");
  io::write_file_atomic(d / "cache/index.json", v1);
  const std::string e = test::error_of([&] { train::load_cache(d / "cache"); });
  EXPECT_NE(e.find("version-1 cache with text embeddings"), std::string::npos) << e;
  io::write_file_atomic(d / "cache/index.json", index);
  // Preparing again needs --overwrite, then replaces the cache whole.
  EXPECT_THROW(train::prepare_cache(o, train_fixture::tiny_config()), Error);
  o.overwrite = true;
  const train::PrepareReport r2 = train::prepare_cache(o, train_fixture::tiny_config());
  EXPECT_EQ(r2.takes, 2);
  EXPECT_TRUE(fs::exists(d / "cache/index.json"));
  EXPECT_FALSE(casg::test::has_leftovers(d / "cache"));
}

// --out never deletes what casg did not write: the dataset itself, a folder holding it, a
// user's folder or file, even with --overwrite; each is refused before any work, untouched.
TEST_F(Dataset, PrepareRefusesAnOutThatIsNotACache) {
  const fs::path d = synthetic_dataset_dir("out_policy");
  fs::create_directories(d / "mine");
  std::ofstream(d / "mine/thesis.tex") << "years of work";
  std::ofstream(d / "notes.txt") << "mine";
  train::PrepareOptions o = synthetic_options(d);
  o.val_seconds = 0.5;
  o.overwrite = true;
  const size_t data_files = std::distance(fs::recursive_directory_iterator(d / "data"), {});
  for (const auto& [out, why] : std::vector<std::pair<fs::path, std::string>>{
           {d / "data", "an input of this run"},
           {d, "an input of this run"},
           {d / "mine", "is not a casg cache"},
           {d / "notes.txt", "is not a directory"},
           {d / "missing/parent/cache", "cannot create the cache directory"}}) {
    o.out = out;
    const std::string e =
        test::error_of([&] { train::prepare_cache(o, train_fixture::tiny_config()); });
    EXPECT_NE(e.find(why), std::string::npos) << e;
    EXPECT_NE(e.find(out.string()), std::string::npos) << e;
  }
  EXPECT_EQ(size_t(std::distance(fs::recursive_directory_iterator(d / "data"), {})), data_files);
  EXPECT_EQ(io::read_file(d / "mine/thesis.tex"), "years of work");
  EXPECT_EQ(io::read_file(d / "notes.txt"), "mine");
  EXPECT_FALSE(casg::test::has_leftovers(d / "data"));
  EXPECT_FALSE(casg::test::has_leftovers(d / "mine"));
}

TEST_F(Dataset, NoUsableTakeFailsAndLeavesNothing) {
  const fs::path d = tmpdir("empty");
  fs::create_directories(d / "data");
  std::ofstream(d / "data/x.bvh") << "nonsense";
  train_fixture::write_synthetic_wav(d / "data/x.wav", 1.0, 100);
  train::PrepareOptions o = synthetic_options(d);
  // One line, with why the take was refused (--quiet hides nothing).
  const std::string e =
      test::error_of([&] { train::prepare_cache(o, train_fixture::tiny_config()); });
  EXPECT_NE(e.find("1 file(s) skipped (first: " + (d / "data/x.bvh").string()), std::string::npos)
      << e;
  EXPECT_FALSE(fs::exists(d / "cache"));
  EXPECT_FALSE(casg::test::has_leftovers(d / "cache"));
}

// No split given: fewer than 10 takes get the last 10 % of each as validation (split by whole
// takes they would have none); 10 or more, every 10th take.
TEST_F(Dataset, DefaultSplitAlwaysHasValidation) {
  const fs::path d = synthetic_dataset_dir("default_split");
  train::PrepareOptions o = synthetic_options(d);
  const train::PrepareReport r = train::prepare_cache(o, train_fixture::tiny_config());
  EXPECT_EQ(r.split, "the last 10 % of every take");
  const train::Cache c = train::load_cache(d / "cache");
  for (const train::CacheClip& k : c.clips)
    EXPECT_EQ(k.val_from, k.frames - std::llround(0.1 * k.frames)) << k.name;
}

TEST_F(Dataset, SplitByFileAndSeededSampler) {
  const fs::path d = synthetic_dataset_dir("split");
  train::PrepareOptions o = synthetic_options(d);
  o.val_every = 2;  // the second take is validation
  train::prepare_cache(o, train_fixture::tiny_config());
  const train::Cache c = train::load_cache(d / "cache");
  ASSERT_EQ(c.clips.size(), 4u);
  EXPECT_EQ(c.clips[0].val_from, c.clips[0].frames);
  EXPECT_EQ(c.clips[2].val_from, 0);
  const auto tw = train::make_windows(c, 16, 4, false), vw = train::make_windows(c, 16, 4, true);
  for (const auto& w : tw) EXPECT_LT(w.clip, 2);
  for (const auto& w : vw) EXPECT_GE(w.clip, 2);
  train::WindowSampler a(tw, 7), b(tw, 7);
  std::vector<train::Window> x = a.next(50), y = b.next(50);
  for (size_t i = 0; i < x.size(); ++i) EXPECT_EQ(x[i].start, y[i].start);
  // Seeking to a saved position continues identically.
  train::WindowSampler s(tw, 7);
  s.next(23);
  train::WindowSampler t(tw, 7);
  t.seek(s.epoch(), s.cursor());
  const auto p = s.next(30), q = t.next(30);
  for (size_t i = 0; i < p.size(); ++i)
    EXPECT_TRUE(p[i].start == q[i].start && p[i].clip == q[i].clip);
}

// --time-scales: a copy at speed 0.8 is the take's training part resampled: source frame 4 is
// copy frame 5, features between are interpolated, velocities scale with the speed, the words
// are those of the source time, and the copy holds no validation frames.
TEST_F(Dataset, TimeScaledCopiesResampleTheTrainingPart) {
  const fs::path d = synthetic_dataset_dir("speed");
  train::PrepareOptions o = synthetic_options(d);
  o.val_seconds = 0.5;
  o.mirror = false;
  o.time_scales = {1.0, 0.8};
  train_fixture::embed_text_with_the_test_clip(o);
  const train::PrepareReport r = train::prepare_cache(o, train_fixture::tiny_config());
  EXPECT_EQ(r.clips, 4);
  const train::Cache c = train::load_cache(d / "cache");
  ASSERT_EQ(c.clips.size(), 4u);
  const train::CacheClip &src = c.clips[0], &slow = c.clips[1];
  EXPECT_EQ(src.time_scale, 1.0);
  EXPECT_EQ(slow.time_scale, 0.8);
  EXPECT_EQ(slow.name, "0_x0.8");
  ASSERT_EQ(src.val_from, 75);
  EXPECT_EQ(slow.frames, (75 - 1) * 5 / 4 + 1);
  EXPECT_EQ(slow.val_from, slow.frames);
  const auto vw = train::make_windows(c, 8, 4, true);
  EXPECT_FALSE(vw.empty());
  for (const train::Window& w : vw)
    EXPECT_EQ(w.clip % 2, 0) << "a time-scaled copy has validation windows";
  const int J = c.joints, F = c.F;
  auto pose = [&](const train::CacheClip& k, int64_t f, int i) {
    return k.pose[size_t(f * c.Dp + i)];
  };
  // Local positions and rotations of copy frame 5 are source frame 4's; velocities are 0.8x.
  for (int i = 6; i < 6 + 9 * J; ++i) EXPECT_NEAR(pose(slow, 5, i), pose(src, 4, i), 1e-4f) << i;
  double ratio = 0, norm = 0;
  for (int i = 6 + 9 * J; i < 6 + 12 * J; ++i) {
    ratio += pose(slow, 20, i) * pose(src, 16, i);
    norm += pose(src, 16, i) * pose(src, 16, i);
  }
  EXPECT_NEAR(ratio / norm, 0.8, 0.05);
  // Audio rows: frame 5 = source 4, frame 1 = 0.2 source 0 + 0.8 source 1.
  for (int i = 0; i < F; ++i) {
    EXPECT_NEAR(slow.audio[size_t(5 * F + i)], src.audio[size_t(4 * F + i)], 1e-5f);
    EXPECT_NEAR(slow.audio[size_t(F + i)],
                0.2f * src.audio[size_t(i)] + 0.8f * src.audio[size_t(F + i)], 1e-4f);
  }
  EXPECT_EQ(int64_t(slow.text.size()), ((slow.frames - 8) / 4 + 1) * c.text_dim);
  // The transcript's 11 untimed words spread over 3 s: copy window 10 (source time 1.07-1.28 s)
  // holds "is a", as source window 8 does; window 10 at the copy's own time would be "a tiny".
  auto text = [&](const train::CacheClip& k, int w) {
    return std::vector<float>(k.text.begin() + w * c.text_dim,
                              k.text.begin() + (w + 1) * c.text_dim);
  };
  EXPECT_EQ(text(slow, 10), text(src, 8));
  EXPECT_NE(text(slow, 10), text(src, 10));
  // Bad speeds are refused before anything is written.
  for (std::vector<double> bad : {std::vector<double>{}, {0.3}, {1.0, 1.0}}) {
    o.time_scales = bad;
    o.out = d / "bad";
    EXPECT_THROW(train::prepare_cache(o, train_fixture::tiny_config()), Error);
    EXPECT_FALSE(casg::test::has_leftovers(d / "bad"));
  }
}

// --wavlm: every clip gets the WavLM hidden state generation would compute, at the motion rate;
// a model's WavLM branch must match the cache's features.
TEST_F(Dataset, PrepareWithWavlmStoresMotionRateHiddenStates) {
  const fs::path d = synthetic_dataset_dir("wavlm");
  const fs::path wdir =
      fs::path(CASG_TEST_DATA) / "model/wavlm_base";  // 32 wide, 2 layers, 800 fps
  train::PrepareOptions o = synthetic_options(d);
  o.val_seconds = 0.5;
  o.wavlm_dir = wdir;
  o.wavlm_layer = -2;
  o.wavlm_on_cpu = true;
  const model::ModelConfig tiny = train_fixture::tiny_config();
  train::prepare_cache(o, tiny);
  const train::Cache c = train::load_cache(d / "cache");
  EXPECT_EQ(c.wavlm.dim, 32);
  EXPECT_EQ(c.wavlm.layers, 2);
  EXPECT_EQ(c.wavlm.hidden_state, 1);
  EXPECT_DOUBLE_EQ(c.wavlm.rate, 800.0);
  ASSERT_EQ(c.clips.size(), 4u);
  ASSERT_EQ(int64_t(c.clips[0].wavlm.size()), c.clips[0].frames * 32);
  EXPECT_EQ(c.clips[0].wavlm, c.clips[1].wavlm);  // the mirror hears the same audio
  // The same numbers computed directly: hidden state 1, resampled 800 -> 30 frames/s.
  Context cpu = Context::cpu();
  const model::WavLMModel w = model::WavLMModel::load(cpu, wdir);
  const io::Audio a = model::load_model_audio((d / "data/spk1/a.wav").string(), tiny);
  const Tensor h = w.hidden_state(cpu, a.samples, 1);
  Tensor y = cpu.zeros({1, c.clips[0].frames, 32});
  resample_forward(cpu, h.reshaped({1, h.dim(0), 32}), 800.0, 30.0, y);
  const std::vector<float> want = cpu.read(y);
  double worst = 0;
  for (size_t i = 0; i < want.size(); ++i)
    worst = std::max(worst, double(std::abs(want[i] - c.clips[0].wavlm[i])));
  EXPECT_LT(worst, 1e-5);
  // A config without the branch gets the cache's; a different layer or width is refused.
  model::ModelConfig m = tiny;
  m.joints = c.joints;
  train::check_cache_matches(c, m);
  train::attach_cache_wavlm(c, m);
  EXPECT_TRUE(m.has_wavlm());
  EXPECT_EQ(m.wavlm_dim, 32);
  EXPECT_EQ(m.wavlm_layer, 1);
  EXPECT_DOUBLE_EQ(m.wavlm_rate, 800.0);
  train::check_cache_matches(c, m);
  model::ModelConfig other = m;
  other.wavlm_layer = -1;
  EXPECT_THROW(train::check_cache_matches(c, other), Error);
  other = m;
  other.wavlm_dim = 64;
  EXPECT_THROW(train::check_cache_matches(c, other), Error);
  // A WavLM-branch model and a cache without WavLM features.
  o.wavlm_dir.clear();
  o.out = d / "plain";
  train::prepare_cache(o, tiny);
  const std::string e =
      test::error_of([&] { train::check_cache_matches(train::load_cache(d / "plain"), m); });
  EXPECT_NE(e.find("--wavlm"), std::string::npos) << e;
  // A layer the WavLM does not have fails before anything is written.
  o.wavlm_dir = wdir;
  o.wavlm_layer = 3;
  o.out = d / "bad";
  EXPECT_THROW(train::prepare_cache(o, tiny), Error);
  EXPECT_FALSE(fs::exists(d / "bad"));
  EXPECT_FALSE(casg::test::has_leftovers(d / "bad"));
}

// A damaged cache fails naming its file, before training starts: a missing or mistyped field,
// val_from beyond the frames (it used to crash), a clip name that leaves the folder, NaN rows
// (they used to train a model of NaN weights saved as trained).
TEST_F(Dataset, DamagedCacheIsRefused) {
  const fs::path d = synthetic_dataset_dir("damaged");
  train::PrepareOptions o = synthetic_options(d);
  train::prepare_cache(o, train_fixture::tiny_config());
  const fs::path index = d / "cache/index.json";
  const nlohmann::json good = nlohmann::json::parse(io::read_file(index));
  auto error_with = [&](const std::function<void(nlohmann::json&)>& damage) {
    nlohmann::json j = good;
    damage(j);
    io::write_file_atomic(index, j.dump());
    return test::error_of([&] { train::load_cache(d / "cache"); });
  };
  EXPECT_NE(error_with([](nlohmann::json& j) { j.erase("fps"); }).find(index.string() + ": "),
            std::string::npos);
  EXPECT_NE(
      error_with([](nlohmann::json& j) { j["joints"] = "four"; }).find("the cache is damaged"),
      std::string::npos);
  // A float where an integer belongs (1e90 used to reach int by nlohmann's undefined cast).
  EXPECT_NE(error_with([](nlohmann::json& j) {
              j["joints"] = 1e90;
            }).find(index.string() + ": joints must be an integer, got 1e+90"),
            std::string::npos);
  EXPECT_NE(error_with([](nlohmann::json& j) {
              j["clips"][0]["frames"] = 2.5;
            }).find("clip 0: frames must be an integer"),
            std::string::npos);
  EXPECT_NE(error_with([](nlohmann::json& j) {
              j["clips"][0]["val_from"] = 100000;
            }).find("val_from 100000 outside"),
            std::string::npos);
  EXPECT_NE(error_with([](nlohmann::json& j) {
              j["clips"][0]["name"] = "../../x";
            }).find("is not a file name"),
            std::string::npos);
  // A cache prepared before casg recorded every audio setting: refused naming the one missing,
  // never read with a default that may not be what made its features.
  for (const char* key :
       {"n_fft", "hop", "n_mels", "fmin", "fmax", "loudness_normalize", "loudness_lufs"})
    EXPECT_NE(error_with([&](nlohmann::json& j) { j["audio"].erase(key); })
                  .find(index.string() + ": audio." + key +
                        " is missing (a cache prepared before casg recorded it): run `casg data "
                        "prepare` again"),
              std::string::npos)
        << key;
  EXPECT_NE(error_with([](nlohmann::json& j) {
              j["audio"]["fmax"] = "high";
            }).find(index.string() + ": audio.fmax must be a finite number"),
            std::string::npos);
  // Found by fuzz_cache_index: an index that is JSON but not an object ("2") escaped as
  // nlohmann's type_error, without the file's name.
  for (const char* not_an_object : {"2", "[]", "\"casg-cache\""}) {
    io::write_file_atomic(index, not_an_object);
    const std::string e = test::error_of([&] { train::load_cache(d / "cache"); });
    EXPECT_NE(e.find(index.string() + ": not a casg cache index"), std::string::npos) << e;
  }
  io::write_file_atomic(index, good.dump());
  const fs::path pose =
      d / "cache/clips" / (good["clips"][0]["name"].get<std::string>() + ".pose.npy");
  io::NpyArray a = io::read_npy(pose);
  a.data[a.shape[1] * 3 + 2] = std::nanf("");
  // Damage as a disk error would: write_npy itself refuses NaN.
  io::write_file_atomic(
      pose, io::npy_bytes(a.shape, "<f4", 4,
                          {reinterpret_cast<const char*>(a.data.data()), a.data.size() * 4}));
  const std::string e = test::error_of([&] { train::load_cache(d / "cache"); });
  EXPECT_NE(e.find(pose.string() + ": row 3, column 2 is not finite"), std::string::npos) << e;
}

// index.json records every audio setting the features were made with: the cache loads them all,
// and a model of other settings is refused.
TEST_F(Dataset, IndexRecordsEveryAudioSetting) {
  const fs::path d = synthetic_dataset_dir("audio_settings");
  model::ModelConfig m = train_fixture::tiny_config();
  m.fmin = 40;
  m.fmax = 7000;
  m.loudness_normalize = true;
  m.loudness_lufs = -23;
  train::prepare_cache(synthetic_options(d), m);
  const train::Cache c = train::load_cache(d / "cache");
  EXPECT_EQ(c.sample_rate, m.sample_rate);
  EXPECT_EQ(c.n_fft, m.n_fft);
  EXPECT_EQ(c.hop, m.hop);
  EXPECT_EQ(c.n_mels, m.n_mels);
  EXPECT_EQ(c.fmin, 40);
  EXPECT_EQ(c.fmax, 7000);
  EXPECT_TRUE(c.loudness_normalize);
  EXPECT_EQ(c.loudness_lufs, -23);
  m.joints = c.joints;
  train::check_cache_matches(c, m);
  const std::string e =
      test::error_of([&] { train::check_cache_matches(c, train_fixture::tiny_config()); });
  EXPECT_NE(e.find("fmin 40 (cache) vs 20 (model), fmax 7000 vs 7600, loudness_normalize true vs "
                   "false, loudness_lufs -23 vs -20"),
            std::string::npos)
      << e;
}

namespace {
// The resident bytes of this process's mappings of files under `dir` (/proc/self/smaps): the
// clip files' pages, whatever the heap does (a sanitizer's quarantine keeps megabytes of it).
int64_t mapped_resident_bytes(const fs::path& dir) {
  std::ifstream in("/proc/self/smaps");
  const std::string prefix = fs::canonical(dir).string();
  int64_t total = 0;
  bool ours = false;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("Rss:", 0) == 0) {
      if (ours) total += std::stoll(line.substr(4)) * 1024;  // "Rss:   123 kB"
    } else if (!line.empty() && std::isxdigit(static_cast<unsigned char>(line[0])) &&
               line.find('-') < 17) {
      const size_t slash = line.find('/');  // a mapping's header line; its path, if any, last
      ours = slash != std::string::npos && line.compare(slash, prefix.size(), prefix) == 0;
    }
  }
  return total;
}
}  // namespace

// A loaded cache is memory-mapped, not read into memory: after loading (which checks every
// value) its clip files' pages are given back; reading every row pages them in, and the clips'
// release() gives them back again; the audio statistics are a streaming pass that does too.
TEST_F(Dataset, LoadedCacheHoldsNoClipInMemory) {
  const fs::path d = tmpdir("mapped");
  fs::create_directories(d / "data");
  for (int k = 0; k < 4; ++k) {  // 4 takes of 90 s: about 19 MB of clip files with the mirrors
    train_fixture::write_synthetic_bvh(d / "data" / ("t" + std::to_string(k) + ".bvh"), 2700,
                                       0.3 * k);
    train_fixture::write_synthetic_wav(d / "data" / ("t" + std::to_string(k) + ".wav"), 90.0,
                                       150.0 + 20 * k);
  }
  train::prepare_cache(synthetic_options(d), train_fixture::tiny_config());
  int64_t files = 0;
  for (const auto& e : fs::directory_iterator(d / "cache/clips")) files += int64_t(e.file_size());
  ASSERT_GT(files, 16 << 20);
  const fs::path clips = d / "cache/clips";

  const train::Cache c = train::load_cache(d / "cache");
  EXPECT_LT(mapped_resident_bytes(clips), files / 16) << "of " << files << " bytes of clips";
  double sum = 0;  // every row read: paged in ...
  for (const train::CacheClip& k : c.clips)
    for (const train::ClipRows* r : {&k.pose, &k.pred, &k.audio})
      for (float v : *r) sum += v;
  EXPECT_TRUE(std::isfinite(sum));
  EXPECT_GT(mapped_resident_bytes(clips), files / 2);
  for (const train::CacheClip& k : c.clips) k.release();  // ... and given back
  EXPECT_LT(mapped_resident_bytes(clips), files / 16);
  const motion::NormStats audio = train::audio_statistics(c);
  EXPECT_EQ(audio.mean.size(), size_t(c.F));
  EXPECT_LT(mapped_resident_bytes(clips), files / 16);
}

TEST_F(Dataset, ValidationWindowsAreSpreadEvenly) {
  std::vector<train::Window> all;
  for (int i = 0; i < 10; ++i) all.push_back({i / 5, int64_t(i % 5) * 16});
  const auto four = train::spread_windows(all, 4);
  ASSERT_EQ(four.size(), 4u);
  for (size_t k = 0; k < 4; ++k) {
    const size_t i = k * 10 / 4;  // 0, 2, 5, 7
    EXPECT_EQ(four[k].clip, all[i].clip);
    EXPECT_EQ(four[k].start, all[i].start);
  }
  EXPECT_EQ(train::spread_windows(all, 0).size(), 10u);
  EXPECT_EQ(train::spread_windows(all, 10).size(), 10u);
  EXPECT_EQ(train::spread_windows(all, 99).size(), 10u);
}
