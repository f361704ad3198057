// Model I/O: the safetensors writer, config.json, model directories and their errors.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/error.hpp"
#include "io/atomic_file.hpp"
#include "io/safetensors_writer.hpp"
#include "io/weights.hpp"
#include "model/casg_model.hpp"
#include "model/quantize.hpp"
#include "tests/error_of.hpp"
#include "tests/model/casg_helpers.hpp"

namespace fs = std::filesystem;
using namespace casg;

namespace {
fs::path temp_dir(const std::string& name) {
  fs::path p = fs::temp_directory_path() / ("casg_io_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}
}  // namespace

TEST(CasgSafetensorsWriter, RoundTripsThroughWeightFile) {
  const fs::path dir = temp_dir("st");
  io::SafetensorsWriter w;
  w.add("a.weight", {2, 3}, std::vector<float>{1, 2, 3, 4, 5, 6});
  w.add("b", {3}, std::vector<float>{-1.5f, 0.0f, 1e-30f});
  w.add("scalar", {}, std::vector<float>{7});
  w.metadata("format", "test");
  w.write(dir / "x.safetensors");
  // Data start 8-byte aligned.
  std::ifstream in(dir / "x.safetensors", std::ios::binary);
  uint64_t n = 0;
  in.read(reinterpret_cast<char*>(&n), 8);
  EXPECT_EQ(n % 8, 0u);
  io::WeightFile f(dir / "x.safetensors");
  EXPECT_EQ(f.get_f32("a.weight", {2, 3}), (std::vector<float>{1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(f.get_f32("b", {3}), (std::vector<float>{-1.5f, 0.0f, 1e-30f}));
  EXPECT_EQ(f.get_f32("scalar"), (std::vector<float>{7}));
  EXPECT_EQ(f.names().size(), 3u);
  EXPECT_THROW(w.add("b", {1}, std::vector<float>{1}), Error);
  EXPECT_THROW(w.add("c", {2}, std::vector<float>{1}), Error);
  fs::remove_all(dir);
}

TEST(CasgConfig, RoundTripsAndPresets) {
  const fs::path dir = temp_dir("cfg");
  model::ModelConfig c = model::preset_config("casg-base");
  EXPECT_EQ(c.hidden, 1024);
  EXPECT_EQ(c.layers, 2);
  EXPECT_EQ(c.audio_dim, 64);
  EXPECT_EQ(c.style_dim, 64);
  EXPECT_EQ(c.pose_dims(), 1131);
  EXPECT_EQ(c.prediction_dims(), 1140);
  EXPECT_EQ(c.input_padded() % 4, 0);
  // About 75 MB of fp32 weights (FACTS: ZeroEGGS about 23 M parameters with a bigger style
  // encoder).
  const double mb = model::parameter_count(c) * 4.0 / 1e6;
  EXPECT_GT(mb, 60);
  EXPECT_LT(mb, 110);
  EXPECT_EQ(c.sem_stride, 4);
  EXPECT_FALSE(c.sem_single_code);
  EXPECT_EQ(c.sem_upsample, "linear");
  c.sem_window = 20;
  c.sem_stride = 5;
  c.wavlm_path = "/somewhere/wavlm";
  model::save_config(dir / "config.json", c);
  const model::ModelConfig r = model::load_config(dir / "config.json");
  EXPECT_EQ(r.sem_window, 20);
  EXPECT_EQ(r.sem_stride, 5);
  EXPECT_EQ(r.sem_codes_per_window(), 4);
  EXPECT_EQ(r.wavlm_path, "/somewhere/wavlm");
  EXPECT_EQ(r.hidden, 1024);
  EXPECT_EQ(model::config_json(r), model::config_json(c));
  EXPECT_TRUE(r.normalize_audio);
  // A config from before audio normalisation (no audio.normalize) reads raw rows and has no
  // norm.audio.* tensors to load.
  io::write_file_atomic(dir / "old.json",
                        R"({"format": "casg-model", "version": 1, "audio": {"n_mels": 80}})");
  const model::ModelConfig old = model::load_config(dir / "old.json");
  EXPECT_FALSE(old.normalize_audio);
  // Version 1 had the single-code SEM: one code per window, the decoder from zero, no
  // sem.decoder.initial to load.
  EXPECT_EQ(old.sem_stride, old.sem_window);
  EXPECT_TRUE(old.sem_single_code);
  for (const model::ParamSpec& s : model::parameter_specs(old))
    EXPECT_NE(s.name.rfind("sem.decoder.initial", 0), 0u);
  bool initial = false;
  for (const model::ParamSpec& s : model::parameter_specs(r))
    initial = initial || s.name == "sem.decoder.initial.weight";
  EXPECT_TRUE(initial);
  size_t audio_stats = 0;
  for (const model::ParamSpec& s : model::parameter_specs(old))
    audio_stats += s.name.rfind("norm.audio", 0) == 0;
  EXPECT_EQ(audio_stats, 0u);
  for (const model::ParamSpec& s : model::parameter_specs(r))
    audio_stats += s.name.rfind("norm.audio", 0) == 0;
  EXPECT_EQ(audio_stats, 2u);
  EXPECT_THROW(model::preset_config("casg-huge"), Error);
  io::write_file_atomic(
      dir / "bad.json",
      "{\"format\": \"casg-model\", \"version\": 1, \"generator\": {\"hidden\": -3}}");
  try {
    model::load_config(dir / "bad.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("hidden"), std::string::npos) << e.what();
  }
  // Values of the wrong type or range: refused, not truncated (256.9, 2^40 + 256) or trusted
  // (1e308).
  for (const auto& [field, says] : std::vector<std::pair<std::string, std::string>>{
           {R"("generator": {"hidden": 256.9})", "hidden must be an integer, got 256.9"},
           {R"("generator": {"hidden": 1099511628032})", "hidden = 1099511628032 is out of range"},
           {R"("fps": 1e308)", "fps must be in (0, 1000]"},
           {R"("sample_rate": 1)", "sample_rate must be 4000-768000 Hz"},
           {R"("generator": {"layers": 1000000})", "layers = 1000000 is more than 64"},
           {R"("trained": "yes")", "trained must be true or false"},
           {R"("version": 3)", "config version 3 is not one this casg reads (1-2)"},
           {R"("version": 2, "sem": {"upsample": "cubic"})",
            "sem.upsample must be \"hold\" or \"linear\", got \"cubic\""},
           {R"("version": 2, "sem": {"window": 32, "stride": 5})",
            "sem.stride must be positive and divide sem.window (32), got 5"}}) {
    const std::string version =
        field.find("\"version\"") == std::string::npos ? R"("version": 1, )" : "";
    io::write_file_atomic(dir / "typed.json",
                          R"({"format": "casg-model", )" + version + field + "}");
    const std::string e = test::error_of([&] { model::load_config(dir / "typed.json"); });
    EXPECT_NE(e.find((dir / "typed.json").string() + ": "), std::string::npos) << e;
    EXPECT_NE(e.find(says), std::string::npos) << e;
  }
  io::write_file_atomic(dir / "junk.json", "{ not json");
  EXPECT_THROW(model::load_config(dir / "junk.json"), Error);
  fs::remove_all(dir);
}

TEST(CasgModelDir, SaveLoadAndErrors) {
  const fs::path dir = temp_dir("model");
  const motion::Motion sk = test::tiny_skeleton(5, 20, 3);
  const model::CasgModel m = model::init_model(test::tiny_config(), sk, 42);
  EXPECT_FALSE(m.config.trained);
  EXPECT_EQ(m.config.joints, 5);
  model::save_model(dir / "m", m);
  const model::CasgModel r = model::load_model(dir / "m");
  EXPECT_EQ(r.config.joints, 5);
  EXPECT_EQ(r.params.size(), m.params.size());
  for (const auto& [name, p] : m.params) EXPECT_EQ(r.params.at(name).data, p.data) << name;
  // Same seed, same weights; another seed, others.
  EXPECT_EQ(model::init_model(test::tiny_config(), sk, 42).params.at("generator.input.weight").data,
            m.params.at("generator.input.weight").data);
  EXPECT_NE(model::init_model(test::tiny_config(), sk, 43).params.at("generator.input.weight").data,
            m.params.at("generator.input.weight").data);

  auto expect_error = [&](const fs::path& d, const std::string& needle) {
    const std::string e = test::error_of([&] { model::load_model(d); });
    EXPECT_NE(e.find(needle), std::string::npos) << e;
  };
  // Missing file.
  fs::copy(dir / "m", dir / "m2", fs::copy_options::recursive);
  fs::remove(dir / "m2" / "skeleton.bvh");
  expect_error(dir / "m2", "skeleton.bvh");
  // Corrupt weights.
  fs::copy(dir / "m", dir / "m3", fs::copy_options::recursive);
  io::write_file_atomic(dir / "m3" / "model.safetensors", "garbage");
  expect_error(dir / "m3", "model.safetensors");
  // A tensor missing.
  fs::copy(dir / "m", dir / "m4", fs::copy_options::recursive);
  {
    io::SafetensorsWriter w;
    for (const auto& s : model::parameter_specs(m.config))
      if (s.name != "generator.output.weight") w.add(s.name, s.shape, m.params.at(s.name).data);
    w.write(dir / "m4" / "model.safetensors");
  }
  expect_error(dir / "m4", "generator.output.weight");
  // Not a directory.
  expect_error(dir / "nope", "nope");
  fs::remove_all(dir);
}

// A version-1 model (the single-code SEM, no sem.decoder.initial) loads as that design; its
// weights under a version-2 config (a temporal SEM) are refused, naming the missing tensor.
TEST(CasgModelDir, VersionOneModelsLoadAsTheSingleCodeSem) {
  const fs::path dir = temp_dir("v1");
  model::ModelConfig c = test::tiny_config();
  c.sem_single_code = true;
  c.sem_stride = c.sem_window;
  model::save_model(dir / "m", model::init_model(c, test::tiny_skeleton(5, 20, 3), 42));
  nlohmann::json j = nlohmann::json::parse(io::read_file(dir / "m/config.json"));
  j["version"] = 1;
  j["sem"].erase("stride");
  j["sem"].erase("single_code");
  io::write_file_atomic(dir / "m/config.json", j.dump(2));
  const model::CasgModel v1 = model::load_model(dir / "m");
  EXPECT_TRUE(v1.config.sem_single_code);
  EXPECT_EQ(v1.config.sem_codes_per_window(), 1);
  EXPECT_EQ(v1.params.count("sem.decoder.initial.weight"), 0u);
  j["version"] = 2;
  io::write_file_atomic(dir / "m/config.json", j.dump(2));
  const std::string e = test::error_of([&] { model::load_model(dir / "m"); });
  EXPECT_NE(e.find("sem.decoder.initial.weight"), std::string::npos) << e;
  fs::remove_all(dir);
}

// casg quantize's files (model/quantize.hpp): the GEMV weights as F16, or I8 with F32 scales,
// everything else F32; loading gives back the same packed words and dequantised values.
TEST(CasgModelDir, QuantisedModelsRoundTripThroughTheirFiles) {
  const fs::path dir = temp_dir("quantised");
  const motion::Motion sk = test::tiny_skeleton(5, 20, 3);
  const model::CasgModel f32 = model::init_model(test::tiny_config(), sk, 42);
  for (WeightFormat f : {WeightFormat::f16, WeightFormat::q8}) {
    model::CasgModel m = f32;
    ASSERT_GT(model::quantize_params(m.params, f), 0);
    const fs::path d = dir / weight_format_name(f);
    model::save_model(d, m);
    const io::WeightFile file(d / "model.safetensors");
    const model::CasgModel r = model::load_model(d);
    EXPECT_EQ(model::params_format(r.params), f);
    for (const auto& [name, p] : m.params) {
      const model::HostParam& back = r.params.at(name);
      EXPECT_EQ(back.data, p.data) << name;
      ASSERT_EQ(bool(back.quantized), bool(p.quantized)) << name;
      const io::DType stored = file.get(name).dtype;
      if (!p.quantized) {
        EXPECT_EQ(stored, io::DType::F32) << name;
        continue;
      }
      EXPECT_EQ(stored, f == WeightFormat::f16 ? io::DType::F16 : io::DType::I8) << name;
      EXPECT_EQ(file.has(name + ".scale"), f == WeightFormat::q8) << name;
      EXPECT_EQ(back.quantized->words, p.quantized->words) << name;
      EXPECT_EQ(back.quantized->scales, p.quantized->scales) << name;
    }
  }
  fs::remove_all(dir);
}

TEST(CasgModelDir, BadQuantisedTensorsNameTheFileAndTensor) {
  const fs::path dir = temp_dir("bad_quantised");
  const motion::Motion sk = test::tiny_skeleton(5, 20, 3);
  model::CasgModel m = model::init_model(test::tiny_config(), sk, 42);
  model::quantize_params(m.params, WeightFormat::q8);
  model::save_model(dir / "q8", m);
  const std::string file = (dir / "bad" / "model.safetensors").string();
  // Rewrites q8's weight file with `edit` applied to the writer before the listed tensors.
  const auto variant = [&](auto&& edit) {
    fs::remove_all(dir / "bad");
    fs::copy(dir / "q8", dir / "bad", fs::copy_options::recursive);
    io::SafetensorsWriter w;
    edit(w);
    w.write(file);
  };
  const auto expect_error = [&](const std::string& says) {
    try {
      model::load_model(dir / "bad");
      ADD_FAILURE() << "no error; expected: " << says;
    } catch (const Error& e) {
      EXPECT_EQ(std::string(e.what()), file + ": " + says);
    }
  };
  const auto all_but = [&](io::SafetensorsWriter& w, const std::string& skip) {
    for (const auto& s : model::parameter_specs(m.config))
      if (s.name != skip) model::write_param(w, s.name, m.params.at(s.name));
  };
  const model::HostParam& gi = m.params.at("generator.input.weight");
  variant([&](io::SafetensorsWriter& w) {  // the scales left out
    all_but(w, "generator.input.weight");
    w.add_bytes("generator.input.weight", io::DType::I8, gi.shape, stored_values(*gi.quantized));
  });
  expect_error(
      "tensor 'generator.input.weight' is I8 (q8) but its scales, "
      "'generator.input.weight.scale', are missing");
  variant([&](io::SafetensorsWriter& w) {  // scales of the wrong shape
    all_but(w, "generator.input.weight");
    w.add_bytes("generator.input.weight", io::DType::I8, gi.shape, stored_values(*gi.quantized));
    w.add("generator.input.weight.scale", {1}, std::vector<float>{1.0f});
  });
  expect_error("tensor 'generator.input.weight.scale' is F32 [1], expected F32 [" +
               std::to_string(gi.shape[0]) + ", " + std::to_string((gi.shape[1] + 31) / 32) + "]");
  variant([&](io::SafetensorsWriter& w) {  // an int8 codebook: not a GEMV weight
    all_but(w, "sem.codebook");
    const auto& cb = m.params.at("sem.codebook");
    w.add_bytes("sem.codebook", io::DType::I8, cb.shape, std::vector<uint8_t>(cb.data.size(), 1));
  });
  expect_error(
      "tensor 'sem.codebook' is I8, but only the weights the GEMV path streams are stored "
      "quantised (docs/MODEL.md)");
  variant([&](io::SafetensorsWriter& w) {  // one matrix f16 among q8 ones
    all_but(w, "generator.output.weight");
    model::HostParam half = m.params.at("generator.output.weight");
    half.quantized = std::make_shared<QuantizedMatrix>(
        quantize(half.data.data(), half.shape[0], half.shape[1], WeightFormat::f16));
    model::write_param(w, "generator.output.weight", half);
  });
  expect_error(
      "tensor 'generator.output.weight' is f16 where others are q8 (one model holds one format)");
  fs::remove_all(dir);
}

// Only an f32 model converts: rounding a rounded weight again would compound the error.
TEST(CasgModelDir, OnlyTheF32ModelConverts) {
  const motion::Motion sk = test::tiny_skeleton(5, 20, 3);
  model::CasgModel m = model::init_model(test::tiny_config(), sk, 42);
  const model::HostParams f32 = m.params;
  model::convert_params(m.params, WeightFormat::f32, "m");
  EXPECT_EQ(model::params_format(m.params), WeightFormat::f32);
  model::convert_params(m.params, WeightFormat::q8, "m");
  EXPECT_EQ(model::params_format(m.params), WeightFormat::q8);
  model::convert_params(m.params, WeightFormat::q8, "m");  // already: unchanged
  EXPECT_EQ(model::params_format(m.params), WeightFormat::q8);
  for (WeightFormat f : {WeightFormat::f16, WeightFormat::f32}) {
    try {
      model::convert_params(m.params, f, "dir/m");
      ADD_FAILURE() << "q8 converted to " << weight_format_name(f);
    } catch (const Error& e) {
      EXPECT_EQ(std::string(e.what()), std::string("dir/m: its weights are q8; ") +
                                           weight_format_name(f) +
                                           " weights come from the f32 model");
    }
  }
}
