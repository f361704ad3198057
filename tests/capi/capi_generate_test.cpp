// The C API (include/casg/casg.h) against the C++ code it wraps, on both backends: the same
// frames as model::generate(), streams as one-shot runs, batches as items alone, and
// examples/generate.c built as C and run. Loading, inputs and errors: capi_inputs_test.cpp.
#include <gtest/gtest.h>

#include "tests/capi/capi_fixture.hpp"

using namespace casg;
using namespace casg::test;

namespace {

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
