// The C API (include/casg/casg.h) against the C++ code it wraps, on both backends: the same
// frames as model::generate(), streams as one-shot runs, batches as items alone, every error a
// status with a message naming what is wrong, and examples/generate.c built as C and run.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "casg/casg.h"
#include "io/atomic_file.hpp"
#include "io/audio.hpp"
#include "model/audio_encoder.hpp"
#include "model/pipeline.hpp"
#include "model/wavlm_branch.hpp"
#include "motion/bvh.hpp"
#include "tests/cli_run.hpp"
#include "tests/model/casg_helpers.hpp"
#include "tests/model/model_test_util.hpp"

using namespace casg;
namespace fs = std::filesystem;

namespace {

const std::string kZeggsWav = std::string(CASG_SOURCE_DIR) + "/data/zeggs/067_Speech_2_x_1_0.wav";

// A tiny random model saved to a directory, its style clip, and a clip on another skeleton.
struct TinyModelDir {
  test::TempDir dir{"capi"};
  fs::path model = dir.path() / "model", style = dir.path() / "style.bvh",
           alien = dir.path() / "alien.bvh";
  TinyModelDir() {
    model::save_model(model,
                      model::init_model(test::tiny_config(), test::tiny_skeleton(4, 40, 5, 5), 5));
    motion::write_bvh(style, test::tiny_skeleton(4, 30, 11, 5));
    motion::write_bvh(alien, test::tiny_skeleton(5, 30, 11, 5));
  }
};

const TinyModelDir& tiny() {
  static const TinyModelDir t;
  return t;
}

// A context on the model, failing the test (with the message) when it cannot be made.
struct Ctx {
  casg_context* c = nullptr;
  explicit Ctx(casg_backend b, const fs::path& dir = tiny().model) {
    casg_context_params p = casg_default_context_params();
    p.backend = b;
    const casg_status s = casg_init(dir.c_str(), &p, &c);
    EXPECT_EQ(s, CASG_OK) << casg_last_error();
  }
  ~Ctx() { casg_free(c); }
  int dims() const {
    casg_model_info info;
    EXPECT_EQ(casg_get_model_info(c, &info), CASG_OK);
    return info.frame_dims;
  }
};

std::vector<float> c_generate(casg_context* c, const std::vector<float>& pcm,
                              const casg_options* opt) {
  size_t n = 0;
  EXPECT_EQ(casg_generate(c, pcm.data(), pcm.size(), opt, nullptr, 0, &n), CASG_OK)
      << casg_last_error();
  casg_model_info info;
  EXPECT_EQ(casg_get_model_info(c, &info), CASG_OK);
  std::vector<float> frames(n * size_t(info.frame_dims));
  size_t got = 0;
  EXPECT_EQ(casg_generate(c, pcm.data(), pcm.size(), opt, frames.data(), n, &got), CASG_OK)
      << casg_last_error();
  EXPECT_EQ(got, n);
  return frames;
}

// model::generate on the same directory and backend, as the CLI runs it.
model::GeneratedMotion cpp_generate(Context ctx, const std::vector<float>& pcm,
                                    const model::GenerateOptions& opt,
                                    const motion::Motion* style) {
  const model::CasgModel m = model::load_model(tiny().model);
  const model::PackedModel pm = model::pack_model(ctx, m);
  return model::generate(ctx, pm, {{pcm, style, "test"}}, opt)[0];
}

Context backend_context(casg_backend b) {
  return b == CASG_BACKEND_CPU ? Context::cpu() : Context::vulkan();
}

std::string message_of(casg_status expected, casg_status got) {
  EXPECT_EQ(got, expected) << casg_status_name(got) << ": " << casg_last_error();
  return casg_last_error();
}

class CApiBackends : public ::testing::TestWithParam<casg_backend> {};

}  // namespace

TEST(CApi, VersionIsTheProjects) {
  EXPECT_STREQ(casg_version(), CASG_PROJECT_VERSION);
  EXPECT_EQ(std::to_string(CASG_VERSION_MAJOR) + "." + std::to_string(CASG_VERSION_MINOR) + "." +
                std::to_string(CASG_VERSION_PATCH),
            CASG_PROJECT_VERSION);
  EXPECT_STREQ(casg_status_name(CASG_ERROR_BUFFER_TOO_SMALL), "CASG_ERROR_BUFFER_TOO_SMALL");
  EXPECT_STREQ(casg_status_name(casg_status(99)), "unknown");
}

TEST(CApi, ModelInfoAndFrameCountAreTheConfigs) {
  Ctx c(CASG_BACKEND_CPU);
  casg_model_info info;
  ASSERT_EQ(casg_get_model_info(c.c, &info), CASG_OK);
  const model::ModelConfig cfg = test::tiny_config();
  EXPECT_EQ(info.sample_rate, cfg.sample_rate);
  EXPECT_EQ(info.frame_rate, cfg.fps);
  EXPECT_EQ(info.joints, 4);
  EXPECT_EQ(info.frame_dims, 15 + 15 * 4);
  EXPECT_EQ(info.trained, 0);
  size_t n = 0;
  ASSERT_EQ(casg_frames_for_samples(c.c, 16000 * 2 + 100, &n), CASG_OK);
  EXPECT_EQ(n, 60u);
  ASSERT_EQ(casg_frames_for_samples(c.c, 16000 * 2 + 300, &n), CASG_OK);
  EXPECT_EQ(n, 61u);  // rounded, not cut
}

TEST_P(CApiBackends, FramesEqualTheCppGenerate) {
  Ctx c(GetParam());
  const auto pcm = test::sine_audio(1.7, 16000, 3);
  const motion::Motion style = motion::read_bvh(tiny().style);
  struct Case {
    bool sem, with_style;
    float temperature;
    uint64_t seed;
  };
  for (const Case k :
       {Case{true, false, 0, 0}, Case{false, false, 0, 0}, Case{true, true, 0.7f, 9}}) {
    casg_options o = casg_default_options();
    o.sem = k.sem;
    o.temperature = k.temperature;
    o.seed = k.seed;
    const std::string style_path = tiny().style.string();
    o.style_bvh = k.with_style ? style_path.c_str() : nullptr;
    model::GenerateOptions opt;
    opt.sem = k.sem;
    opt.temperature = k.temperature;
    opt.seed = k.seed;
    const auto ref =
        cpp_generate(backend_context(GetParam()), pcm, opt, k.with_style ? &style : nullptr);
    const auto got = c_generate(c.c, pcm, &o);
    ASSERT_EQ(got.size(), ref.rows.size());
    EXPECT_EQ(got, ref.rows) << "sem " << k.sem << " style " << k.with_style;
  }
}

TEST_P(CApiBackends, TooSmallBufferIsAnErrorAndNothingIsWritten) {
  Ctx c(GetParam());
  const auto pcm = test::sine_audio(1.0, 16000, 4);
  size_t n = 0;
  ASSERT_EQ(casg_generate(c.c, pcm.data(), pcm.size(), nullptr, nullptr, 0, &n), CASG_OK);
  ASSERT_EQ(n, 30u);
  std::vector<float> frames((n - 1) * size_t(c.dims()), 12345.0f);
  size_t got = 0;
  const std::string msg =
      message_of(CASG_ERROR_BUFFER_TOO_SMALL,
                 casg_generate(c.c, pcm.data(), pcm.size(), nullptr, frames.data(), n - 1, &got));
  EXPECT_EQ(got, n);
  EXPECT_NE(msg.find("29 frames, 30 needed"), std::string::npos) << msg;
  for (float v : frames) ASSERT_EQ(v, 12345.0f);
}

TEST_P(CApiBackends, StreamEqualsOneShot) {
  Ctx c(GetParam());
  const auto pcm = test::sine_audio(2.3, 16000, 8);
  const int D = c.dims();
  for (int sem : {1, 0}) {
    casg_options o = casg_default_options();
    o.sem = sem;
    const auto offline = c_generate(c.c, pcm, &o);
    casg_stream* s = nullptr;
    ASSERT_EQ(casg_stream_begin(c.c, &o, &s), CASG_OK) << casg_last_error();
    std::vector<float> rows, buf(size_t(7 * D));
    size_t early = 0;
    auto pull_all = [&] {
      size_t pending = 0, n = 0;
      ASSERT_EQ(casg_stream_pending(s, &pending), CASG_OK);
      do {  // in pieces of at most 7 frames: a partial pull leaves the rest queued
        ASSERT_EQ(casg_stream_pull(s, buf.data(), 7, &n), CASG_OK);
        rows.insert(rows.end(), buf.begin(), buf.begin() + std::ptrdiff_t(n * D));
        pending -= n;
      } while (n > 0);
      EXPECT_EQ(pending, 0u);
    };
    for (size_t at = 0; at < pcm.size(); at += 1234) {
      const size_t n = std::min<size_t>(1234, pcm.size() - at);
      ASSERT_EQ(casg_stream_push(s, pcm.data() + at, n), CASG_OK) << casg_last_error();
      pull_all();
      if (at + n < pcm.size()) early = rows.size() / size_t(D);
    }
    EXPECT_GT(early, 30u);  // frames come out before the end
    ASSERT_EQ(casg_stream_finish(s), CASG_OK) << casg_last_error();
    pull_all();
    ASSERT_EQ(rows.size(), offline.size());
    EXPECT_LT(test::rel_err(rows, offline), 1e-5) << "sem " << sem;
    message_of(CASG_ERROR_STATE, casg_stream_push(s, pcm.data(), 10));
    message_of(CASG_ERROR_STATE, casg_stream_finish(s));
    casg_stream_free(s);
  }
}

// Three streams of different lengths, options and chunk sizes, pushed together call by call,
// queue exactly the frames each queues pushed alone (the same kernels, one submission).
TEST_P(CApiBackends, StreamBatchEqualsEachStreamAlone) {
  Ctx c(GetParam());
  const int D = c.dims();
  const std::string style_path = tiny().style.string();
  std::vector<casg_options> opts(3, casg_default_options());
  opts[1].sem = 0;
  opts[2].style_bvh = style_path.c_str();
  opts[2].temperature = 0.5f;
  opts[2].seed = 4;
  const std::vector<std::vector<float>> pcm = {test::sine_audio(2.3, 16000, 8),
                                               test::sine_audio(1.4, 16000, 2),
                                               test::sine_audio(1.9, 16000, 5)};
  const size_t chunk[3] = {1234, 800, 2000};
  auto begin = [&](std::vector<casg_stream*>& s) {
    s.assign(3, nullptr);
    for (size_t i = 0; i < 3; ++i)
      ASSERT_EQ(casg_stream_begin(c.c, &opts[i], &s[i]), CASG_OK) << casg_last_error();
  };
  auto drain = [&](casg_stream* s, std::vector<float>& rows) {
    size_t pending = 0, n = 0;
    ASSERT_EQ(casg_stream_pending(s, &pending), CASG_OK);
    std::vector<float> buf(pending * size_t(D));
    ASSERT_EQ(casg_stream_pull(s, buf.data(), pending, &n), CASG_OK);
    rows.insert(rows.end(), buf.begin(), buf.end());
  };
  std::vector<casg_stream*> alone, together;
  begin(alone);
  begin(together);
  std::vector<std::vector<float>> want(3), got(3);
  size_t calls_with_frames = 0;
  for (size_t step = 0;; ++step) {
    std::vector<const float*> ptr(3);
    std::vector<size_t> len(3);
    bool any = false;
    for (size_t i = 0; i < 3; ++i) {
      const size_t at = std::min(step * chunk[i], pcm[i].size());
      ptr[i] = pcm[i].data() + at;
      len[i] = std::min(chunk[i], pcm[i].size() - at);  // 0 once a stream's audio is all pushed
      any = any || len[i] > 0;
    }
    if (!any) break;
    for (size_t i = 0; i < 3; ++i)
      ASSERT_EQ(casg_stream_push(alone[i], ptr[i], len[i]), CASG_OK) << casg_last_error();
    ASSERT_EQ(casg_stream_push_batch(together.data(), ptr.data(), len.data(), 3), CASG_OK)
        << casg_last_error();
    size_t before = got[0].size() + got[1].size() + got[2].size();
    for (size_t i = 0; i < 3; ++i) {
      drain(alone[i], want[i]);
      drain(together[i], got[i]);
    }
    calls_with_frames += got[0].size() + got[1].size() + got[2].size() > before;
  }
  EXPECT_GT(calls_with_frames, 3u);  // frames came out along the way, not only at the end
  for (size_t i = 0; i < 3; ++i) {
    ASSERT_EQ(casg_stream_finish(alone[i]), CASG_OK) << casg_last_error();
    ASSERT_EQ(casg_stream_finish(together[i]), CASG_OK) << casg_last_error();
    drain(alone[i], want[i]);
    drain(together[i], got[i]);
    ASSERT_FALSE(want[i].empty());
    EXPECT_EQ(got[i], want[i]) << "stream " << i;
  }
  // A finished stream, a stream named twice, a NULL one: refused, naming it.
  const float* p[2] = {pcm[0].data(), pcm[0].data()};
  const size_t n[2] = {100, 100};
  EXPECT_NE(message_of(CASG_ERROR_STATE, casg_stream_push_batch(together.data(), p, n, 1))
                .find("streams[0] is finished"),
            std::string::npos);
  casg_stream* fresh = nullptr;
  ASSERT_EQ(casg_stream_begin(c.c, nullptr, &fresh), CASG_OK);
  casg_stream* twice[2] = {fresh, fresh};
  EXPECT_NE(message_of(CASG_ERROR_INVALID_ARGUMENT, casg_stream_push_batch(twice, p, n, 2))
                .find("named twice"),
            std::string::npos);
  casg_stream* with_null[2] = {fresh, nullptr};
  EXPECT_NE(message_of(CASG_ERROR_INVALID_ARGUMENT, casg_stream_push_batch(with_null, p, n, 2))
                .find("streams[1] is NULL"),
            std::string::npos);
  // Streams of another backend cannot share a submission.
  Ctx other(GetParam() == CASG_BACKEND_CPU ? CASG_BACKEND_VULKAN : CASG_BACKEND_CPU);
  casg_stream* foreign = nullptr;
  ASSERT_EQ(casg_stream_begin(other.c, nullptr, &foreign), CASG_OK);
  casg_stream* mixed[2] = {fresh, foreign};
  EXPECT_NE(message_of(CASG_ERROR_INVALID_ARGUMENT, casg_stream_push_batch(mixed, p, n, 2))
                .find("another backend"),
            std::string::npos);
  casg_stream_free(foreign);
  casg_stream_free(fresh);
  for (size_t i = 0; i < 3; ++i) {
    casg_stream_free(alone[i]);
    casg_stream_free(together[i]);
  }
}

TEST_P(CApiBackends, BatchEqualsItemsAlone) {
  Ctx c(GetParam());
  const size_t D = size_t(c.dims());
  const std::vector<std::vector<float>> pcm = {test::sine_audio(1.0, 16000, 1),
                                               test::sine_audio(0.7, 16000, 2),
                                               test::sine_audio(1.3, 16000, 3)};
  const std::string style = tiny().style.string();
  std::vector<std::vector<float>> out(3);
  std::vector<casg_batch_item> items(3);
  for (size_t i = 0; i < 3; ++i) {
    size_t n = 0;
    ASSERT_EQ(casg_frames_for_samples(c.c, pcm[i].size(), &n), CASG_OK);
    out[i].assign(n * D, -1.0f);
    items[i] = {
        pcm[i].data(), pcm[i].size(), i == 1 ? style.c_str() : nullptr, out[i].data(), n, 0};
  }
  // One buffer too small: every count set, nothing generated.
  items[2].max_frames -= 1;
  const std::string msg =
      message_of(CASG_ERROR_BUFFER_TOO_SMALL, casg_generate_batch(c.c, items.data(), 3, nullptr));
  EXPECT_NE(msg.find("items[2]"), std::string::npos) << msg;
  EXPECT_EQ(items[0].n_frames, 30u);
  EXPECT_EQ(items[1].n_frames, 21u);
  EXPECT_EQ(out[0][0], -1.0f);
  items[2].max_frames += 1;
  ASSERT_EQ(casg_generate_batch(c.c, items.data(), 3, nullptr), CASG_OK) << casg_last_error();
  for (size_t i = 0; i < 3; ++i) {
    casg_options o = casg_default_options();
    o.style_bvh = i == 1 ? style.c_str() : nullptr;
    const auto alone = c_generate(c.c, pcm[i], &o);
    ASSERT_EQ(alone.size(), out[i].size());
    EXPECT_LT(test::rel_err(out[i], alone), 1e-5) << "item " << i;
  }
}

TEST_P(CApiBackends, BvhTextParsesBackAsTheFrames) {
  Ctx c(GetParam());
  const auto pcm = test::sine_audio(1.2, 16000, 6);
  const auto frames = c_generate(c.c, pcm, nullptr);
  char* text = nullptr;
  ASSERT_EQ(casg_generate_bvh(c.c, pcm.data(), pcm.size(), nullptr, &text), CASG_OK)
      << casg_last_error();
  const motion::Motion parsed = motion::parse_bvh(text, "generated");
  const model::CasgModel m = model::load_model(tiny().model);
  EXPECT_EQ(parsed.frames, 36);
  EXPECT_NEAR(parsed.frame_time, 1.0 / 30.0, 1e-6);
  ASSERT_EQ(parsed.skeleton.joints.size(), m.skeleton.joints.size());
  for (size_t j = 0; j < parsed.skeleton.joints.size(); ++j)
    EXPECT_EQ(parsed.skeleton.joints[j].name, m.skeleton.joints[j].name);
  model::GeneratedMotion g;
  g.frames = 36;
  g.rows = frames;
  EXPECT_EQ(std::string(text), motion::format_bvh(model::to_bvh(m, g), 6));
  char* again = nullptr;
  ASSERT_EQ(casg_frames_to_bvh(c.c, frames.data(), 36, &again), CASG_OK);
  EXPECT_STREQ(again, text);
  const fs::path out = tiny().dir.path() / ("written_" + std::to_string(int(GetParam())) + ".bvh");
  ASSERT_EQ(casg_write_bvh(c.c, frames.data(), 36, out.c_str()), CASG_OK) << casg_last_error();
  std::ifstream in(out);
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(in), {}), std::string(text));
  casg_free_buffer(text);
  casg_free_buffer(again);
}

TEST_P(CApiBackends, ContextsOnThreadsGiveTheSameFrames) {
  const auto a = test::sine_audio(1.0, 16000, 1), b = test::sine_audio(1.4, 16000, 2);
  Ctx c1(GetParam()), c2(GetParam());
  const auto ra = c_generate(c1.c, a, nullptr), rb = c_generate(c2.c, b, nullptr);
  std::vector<float> ta, tb, tc;
  std::thread t1([&] { ta = c_generate(c1.c, a, nullptr); });
  std::thread t2([&] { tb = c_generate(c2.c, b, nullptr); });
  std::thread t3([&] { tc = c_generate(c1.c, b, nullptr); });  // the same context as t1
  t1.join();
  t2.join();
  t3.join();
  EXPECT_EQ(ta, ra);
  EXPECT_EQ(tb, rb);
  EXPECT_EQ(tc, rb);
}

TEST_P(CApiBackends, StreamOutlivesItsContext) {
  const auto pcm = test::sine_audio(1.0, 16000, 5);
  std::vector<float> offline;
  casg_stream* s = nullptr;
  {
    Ctx c(GetParam());
    offline = c_generate(c.c, pcm, nullptr);
    ASSERT_EQ(casg_stream_begin(c.c, nullptr, &s), CASG_OK) << casg_last_error();
  }
  ASSERT_EQ(casg_stream_push(s, pcm.data(), pcm.size()), CASG_OK) << casg_last_error();
  ASSERT_EQ(casg_stream_finish(s), CASG_OK) << casg_last_error();
  std::vector<float> rows(offline.size() + 100);
  size_t n = 0;
  ASSERT_EQ(casg_stream_pull(s, rows.data(), 1000, &n), CASG_OK);
  rows.resize(offline.size());
  EXPECT_EQ(n, 30u);
  EXPECT_LT(test::rel_err(rows, offline), 1e-5);
  casg_stream_free(s);
}

INSTANTIATE_TEST_SUITE_P(Backends, CApiBackends,
                         ::testing::Values(CASG_BACKEND_CPU, CASG_BACKEND_VULKAN),
                         [](const auto& info) {
                           return info.param == CASG_BACKEND_CPU ? "Cpu" : "Vulkan";
                         });

TEST(CApi, DecodesAudioAsTheCliDoes) {
  Ctx c(CASG_BACKEND_CPU);
  float* pcm = nullptr;
  size_t n = 0;
  ASSERT_EQ(casg_decode_audio(c.c, kZeggsWav.c_str(), &pcm, &n), CASG_OK) << casg_last_error();
  const io::Audio ref =
      model::load_model_audio(kZeggsWav, test::tiny_config());  // no loudness step
  ASSERT_EQ(n, ref.samples.size());
  EXPECT_EQ(std::memcmp(pcm, ref.samples.data(), n * sizeof(float)), 0);
  casg_free_buffer(pcm);
}

TEST(CApi, ModelErrorsNameTheDirectoryOrFile) {
  casg_context* c = reinterpret_cast<casg_context*>(1);
  const std::string missing = (tiny().dir.path() / "no_model").string();
  std::string msg = message_of(CASG_ERROR_NOT_FOUND, casg_init(missing.c_str(), nullptr, &c));
  EXPECT_EQ(c, nullptr);
  EXPECT_NE(msg.find(missing), std::string::npos) << msg;
  // A directory with a broken config.json.
  test::TempDir broken("capi_broken");
  fs::copy(tiny().model, broken.path(), fs::copy_options::recursive);
  std::ofstream(broken.path() / "config.json") << "{ not json";
  msg = message_of(CASG_ERROR_BAD_MODEL, casg_init(broken.path().c_str(), nullptr, &c));
  EXPECT_NE(msg.find("config.json"), std::string::npos) << msg;
  msg = message_of(CASG_ERROR_INVALID_ARGUMENT, casg_init(nullptr, nullptr, &c));
  EXPECT_NE(msg.find("model_dir is NULL"), std::string::npos) << msg;
  casg_context_params p = casg_default_context_params();
  p.backend = casg_backend(7);
  msg = message_of(CASG_ERROR_INVALID_ARGUMENT, casg_init(tiny().model.c_str(), &p, &c));
  EXPECT_NE(msg.find("params->backend is 7"), std::string::npos) << msg;
  p = casg_default_context_params();
  int count = 0;
  ASSERT_EQ(casg_device_count(&count), CASG_OK);
  EXPECT_GE(count, 1);  // lavapipe at least
  if (count == 1) {     // then index 0 is the device in use (CI: lavapipe alone)
    p.device_index = 0;
    ASSERT_EQ(casg_init(tiny().model.c_str(), &p, &c), CASG_OK) << casg_last_error();
    casg_free(c);
  }
  p.device_index = 99;
  msg = message_of(CASG_ERROR_DEVICE, casg_init(tiny().model.c_str(), &p, &c));
  EXPECT_NE(msg.find("Vulkan device 99"), std::string::npos) << msg;
}

TEST(CApi, AudioAndArgumentErrorsNameTheirThing) {
  Ctx c(CASG_BACKEND_CPU);
  float* pcm = nullptr;
  size_t n = 0, frames = 0;
  const std::string missing = (tiny().dir.path() / "none.wav").string();
  std::string msg =
      message_of(CASG_ERROR_NOT_FOUND, casg_decode_audio(c.c, missing.c_str(), &pcm, &n));
  EXPECT_NE(msg.find(missing), std::string::npos) << msg;
  const fs::path bad = tiny().dir.path() / "bad.wav";
  std::ofstream(bad) << "this is not a wav file";
  msg = message_of(CASG_ERROR_BAD_AUDIO, casg_decode_audio(c.c, bad.c_str(), &pcm, &n));
  EXPECT_NE(msg.find(bad.string()), std::string::npos) << msg;
  EXPECT_EQ(pcm, nullptr);

  std::vector<float> out(1000 * size_t(c.dims()));
  std::vector<float> short_pcm(100, 0.1f);
  msg = message_of(CASG_ERROR_BAD_AUDIO, casg_generate(c.c, short_pcm.data(), short_pcm.size(),
                                                       nullptr, out.data(), 1000, &frames));
  EXPECT_NE(msg.find("too short"), std::string::npos) << msg;
  auto nan_pcm = test::sine_audio(1.0, 16000, 1);
  nan_pcm[3] = std::nanf("");
  msg = message_of(CASG_ERROR_INVALID_ARGUMENT, casg_generate(c.c, nan_pcm.data(), nan_pcm.size(),
                                                              nullptr, out.data(), 1000, &frames));
  EXPECT_NE(msg.find("samples[3]"), std::string::npos) << msg;
  const auto pcm1 = test::sine_audio(1.0, 16000, 1);
  msg = message_of(CASG_ERROR_INVALID_ARGUMENT, casg_generate(nullptr, pcm1.data(), pcm1.size(),
                                                              nullptr, out.data(), 1000, &frames));
  EXPECT_NE(msg.find("casg_generate: ctx is NULL"), std::string::npos) << msg;
  msg = message_of(CASG_ERROR_INVALID_ARGUMENT, casg_generate(c.c, pcm1.data(), pcm1.size(),
                                                              nullptr, out.data(), 1000, nullptr));
  EXPECT_NE(msg.find("n_frames is NULL"), std::string::npos) << msg;
  msg = message_of(CASG_ERROR_INVALID_ARGUMENT,
                   casg_generate(c.c, nullptr, 16000, nullptr, out.data(), 1000, &frames));
  EXPECT_NE(msg.find("samples is NULL"), std::string::npos) << msg;

  casg_options o = casg_default_options();
  o.temperature = -1;
  msg = message_of(CASG_ERROR_INVALID_ARGUMENT,
                   casg_generate(c.c, pcm1.data(), pcm1.size(), &o, out.data(), 1000, &frames));
  EXPECT_NE(msg.find("options->temperature"), std::string::npos) << msg;
  o = casg_default_options();
  o.sem_weight = 2;
  msg = message_of(CASG_ERROR_INVALID_ARGUMENT,
                   casg_generate(c.c, pcm1.data(), pcm1.size(), &o, out.data(), 1000, &frames));
  EXPECT_NE(msg.find("options->sem_weight"), std::string::npos) << msg;
  o = casg_default_options();
  const std::string alien = tiny().alien.string(),
                    no_style = (tiny().dir.path() / "none.bvh").string();
  o.style_bvh = alien.c_str();
  msg = message_of(CASG_ERROR_BAD_STYLE,
                   casg_generate(c.c, pcm1.data(), pcm1.size(), &o, out.data(), 1000, &frames));
  EXPECT_NE(msg.find(alien), std::string::npos) << msg;
  o.style_bvh = no_style.c_str();
  msg = message_of(CASG_ERROR_NOT_FOUND,
                   casg_generate(c.c, pcm1.data(), pcm1.size(), &o, out.data(), 1000, &frames));
  EXPECT_NE(msg.find(no_style), std::string::npos) << msg;

  message_of(CASG_ERROR_INVALID_ARGUMENT, casg_generate_batch(c.c, nullptr, 2, nullptr));
  message_of(CASG_ERROR_INVALID_ARGUMENT, casg_frames_to_bvh(c.c, nullptr, 3, nullptr));
  message_of(CASG_ERROR_INVALID_ARGUMENT, casg_stream_push(nullptr, pcm1.data(), 1));
  const fs::path into_dir = tiny().dir.path();
  msg = message_of(CASG_ERROR_IO, casg_write_bvh(c.c, out.data(), 2, into_dir.c_str()));
  EXPECT_NE(msg.find(into_dir.string()), std::string::npos) << msg;

  // A stream too short to generate from is refused at finish.
  casg_stream* s = nullptr;
  ASSERT_EQ(casg_stream_begin(c.c, nullptr, &s), CASG_OK);
  ASSERT_EQ(casg_stream_push(s, short_pcm.data(), short_pcm.size()), CASG_OK);
  msg = message_of(CASG_ERROR_BAD_AUDIO, casg_stream_finish(s));
  EXPECT_NE(msg.find("too short"), std::string::npos) << msg;
  casg_stream_free(s);
}

TEST(CApi, LastErrorIsPerThread) {
  Ctx c(CASG_BACKEND_CPU);
  size_t n = 0;
  message_of(CASG_ERROR_INVALID_ARGUMENT, casg_frames_for_samples(nullptr, 1, &n));
  const std::string mine = casg_last_error();
  std::thread([] { casg_frames_for_samples(nullptr, 1, nullptr); }).join();
  EXPECT_EQ(std::string(casg_last_error()), mine);
  std::string other = "unset";
  std::thread([&] { other = casg_last_error(); }).join();
  EXPECT_EQ(other, "");
}

// examples/generate.c, compiled as C99 with -pedantic -Werror, on the bundled ZEGGS take.
TEST(CApi, ExampleProgramWritesTheBvh) {
  const fs::path out = tiny().dir.path() / "example.bvh";
  const std::string run = std::string(CASG_EXAMPLE_BINARY) + " " + tiny().model.string() + " " +
                          kZeggsWav + " " + out.string() + " 2>&1";
  FILE* pipe = popen(run.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  std::string text;
  char buf[4096];
  while (size_t k = fread(buf, 1, sizeof buf, pipe)) text.append(buf, k);
  ASSERT_EQ(WEXITSTATUS(pclose(pipe)), 0) << text;
  const motion::Motion m = motion::read_bvh(out);
  EXPECT_EQ(m.frames, int(std::llround(1101333.0 * 30 / 16000))) << text;
  EXPECT_NE(text.find("frames at 30 fps"), std::string::npos) << text;
  // The same file, byte for byte, as `casg generate` writes on the same (default Vulkan) device.
  const fs::path cli = tiny().dir.path() / "cli.bvh";
  const test::CliRun r = test::run_casg("generate --model " + tiny().model.string() + " --audio " +
                                        kZeggsWav + " --out " + cli.string());
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(io::read_file(cli), io::read_file(out));
  // A missing model: exit 1 and the status, no output.
  const std::string bad = std::string(CASG_EXAMPLE_BINARY) + " /nonexistent/model " + kZeggsWav +
                          " " + (tiny().dir.path() / "never.bvh").string() + " 2>&1";
  pipe = popen(bad.c_str(), "r");
  text.clear();
  while (size_t k = fread(buf, 1, sizeof buf, pipe)) text.append(buf, k);
  EXPECT_EQ(WEXITSTATUS(pclose(pipe)), 1);
  EXPECT_NE(text.find("/nonexistent/model: no such model directory (CASG_ERROR_NOT_FOUND)"),
            std::string::npos)
      << text;
  EXPECT_FALSE(fs::exists(tiny().dir.path() / "never.bvh"));
}

// A model with a WavLM branch loads the WavLM its config names (tests/data's tiny one) and
// generates as the C++ code does; a missing or mismatched WavLM is a model error naming it.
TEST(CApi, WavlmModelsLoadTheirWavlm) {
  test::TempDir dir("capi_wavlm");
  model::ModelConfig cfg = test::tiny_config();
  cfg.wavlm_path = std::string(CASG_TEST_DATA) + "/model/wavlm_base";
  cfg.wavlm_dim = 32;
  cfg.wavlm_rate = 800;  // the tiny WavLM's convolutions stride 20 samples
  cfg.wavlm_embed = 4;
  const fs::path good = dir.path() / "good", missing = dir.path() / "missing",
                 wide = dir.path() / "wide";
  model::save_model(good, model::init_model(cfg, test::tiny_skeleton(4, 40, 5, 5), 5));
  const auto pcm = test::sine_audio(1.0, 16000, 4);
  for (casg_backend b : {CASG_BACKEND_CPU, CASG_BACKEND_VULKAN}) {
    Ctx c(b, good);
    Context ctx = backend_context(b);
    const model::CasgModel m = model::load_model(good);
    const model::PackedModel pm = model::pack_model(ctx, m);
    const model::WavlmBranch w = model::load_wavlm_branch(ctx, m);
    model::GenerateOptions opt;
    opt.wavlm = w.fn();
    ASSERT_NE(opt.wavlm, nullptr);
    const auto ref = model::generate(ctx, pm, {{pcm, nullptr, "w"}}, opt)[0].rows;
    EXPECT_EQ(c_generate(c.c, pcm, nullptr), ref) << int(b);
    casg_stream* s = nullptr;
    const std::string msg = message_of(CASG_ERROR_UNSUPPORTED, casg_stream_begin(c.c, nullptr, &s));
    EXPECT_NE(msg.find("WavLM"), std::string::npos) << msg;
  }
  model::ModelConfig bad = cfg;
  bad.wavlm_path = (dir.path() / "no_wavlm").string();
  model::save_model(missing, model::init_model(bad, test::tiny_skeleton(4, 40, 5, 5), 5));
  casg_context* c = nullptr;
  std::string msg = message_of(CASG_ERROR_BAD_MODEL, casg_init(missing.c_str(), nullptr, &c));
  EXPECT_NE(msg.find(bad.wavlm_path), std::string::npos) << msg;
  bad = cfg;
  bad.wavlm_dim = 48;
  model::save_model(wide, model::init_model(bad, test::tiny_skeleton(4, 40, 5, 5), 5));
  msg = message_of(CASG_ERROR_BAD_MODEL, casg_init(wide.c_str(), nullptr, &c));
  EXPECT_NE(msg.find("WavLM hidden size 32, the model expects 48"), std::string::npos) << msg;
  EXPECT_EQ(c, nullptr);
}

// A stream on a model that normalises loudness over the whole clip is refused, as in the CLI.
TEST(CApi, LoudnessModelsNormaliseCallerPcmAndDoNotStream) {
  test::TempDir dir("capi_loud");
  model::ModelConfig loud = test::tiny_config();
  loud.loudness_normalize = true;
  model::save_model(dir.path() / "loud_model",
                    model::init_model(loud, test::tiny_skeleton(4, 40, 5, 5), 5));
  Ctx ctx(CASG_BACKEND_CPU, dir.path() / "loud_model");
  casg_stream* s = reinterpret_cast<casg_stream*>(1);
  const std::string msg = message_of(CASG_ERROR_UNSUPPORTED, casg_stream_begin(ctx.c, nullptr, &s));
  EXPECT_NE(msg.find("loudness_normalize"), std::string::npos) << msg;
  EXPECT_EQ(s, nullptr);
  // One-shot generation normalises the whole clip, as the CLI does after decoding a file.
  const auto pcm = test::sine_audio(1.0, 16000, 2);
  io::Audio loud_pcm{16000, pcm};
  io::normalize_loudness(loud_pcm, loud.loudness_lufs);
  const model::CasgModel m = model::load_model(dir.path() / "loud_model");
  Context cpu = Context::cpu();
  const model::PackedModel pm = model::pack_model(cpu, m);
  const auto normalised = model::generate(cpu, pm, {{loud_pcm.samples, nullptr, "n"}}, {})[0].rows;
  const auto raw = model::generate(cpu, pm, {{pcm, nullptr, "r"}}, {})[0].rows;
  const auto got = c_generate(ctx.c, pcm, nullptr);
  EXPECT_EQ(got, normalised);
  EXPECT_NE(got, raw);
}
