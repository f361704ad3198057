// The C API's loading, inputs and errors: audio decoded as the CLI decodes it, every error a
// status with a message naming what is wrong, per-thread messages, and models with a WavLM
// branch or loudness normalisation. Generation itself: capi_generate_test.cpp.
#include <gtest/gtest.h>

#include "tests/capi/capi_fixture.hpp"

using namespace casg;
using namespace casg::test;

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
  // Real frames (zeros are no rotation, refused before the path is tried).
  ASSERT_EQ(casg_generate(c.c, pcm1.data(), pcm1.size(), nullptr, out.data(), 1000, &frames),
            CASG_OK);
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
