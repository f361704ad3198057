// Issue 31, outputs: no output replaces an input of its run (a file it reads, or a file of a folder
// it loads: model, cache, WavLM, CLIP), another output of the run, or a file of a casg folder; an
// output's format is one its command writes; logs that cannot be written are errors; init keeps
// nothing of the model it replaces. Each case: a one-line error naming the path, a non-zero exit,
// and the protected file's bytes unchanged.
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "io/atomic_file.hpp"
#include "tests/cli/hostile.hpp"

namespace casg::test {
namespace {

namespace fs = std::filesystem;

const std::string kWavlm = std::string(CASG_TEST_DATA) + "/model/wavlm_base";
const std::string kClip = std::string(CASG_TEST_DATA) + "/model/clip";

class HostileOutputs : public HostileCli {
 protected:
  // A folder that passes for a cache up to its loading: the output checks come before it.
  static std::string fake_cache(const std::string& name) {
    fs::create_directories(dir() / name);
    std::ofstream(dir() / name / "index.json") << R"({"format": "casg-cache"})";
    return path(name);
  }
  static std::string copy_of(const std::string& from, const std::string& name) {
    fs::copy_file(from, dir() / name, fs::copy_options::overwrite_existing);
    return path(name);
  }
  // `args` is refused naming `protect` (or `needle`), and `protect` keeps its bytes.
  static void expect_refused_keeping(const std::string& args, const std::string& protect,
                                     const std::string& needle = "") {
    const std::string before = io::read_file(protect);
    const CliRun r = run_casg(args);
    EXPECT_TRUE(refused(r, needle.empty() ? protect : needle)) << args;
    EXPECT_EQ(io::read_file(protect), before) << args << ": " << protect << " was written";
  }
};

TEST_F(HostileOutputs, GenerateNeverWritesOverTheModelsOwnFiles) {
  const std::string m = model_copy("gen_model");
  for (const char* file : {"config.json", "skeleton.bvh", "model.safetensors"})
    expect_refused_keeping(
        "generate --device cpu -m " + m + " -f " + kSpeechWav + " -o " + m + "/" + file,
        m + "/" + file);
}

TEST_F(HostileOutputs, ASidecarNeverReplacesAModelConfig) {
  const std::string m = model_copy("sidecar_model");
  expect_refused_keeping("motion encode --bvh " + kZeggsTake + ".bvh -o " + m + "/config.npy",
                         m + "/config.json");
  EXPECT_FALSE(fs::exists(m + "/config.npy"));
}

TEST_F(HostileOutputs, ALogOrCheckpointNeverLandsOnTheCache) {
  const std::string c = fake_cache("log_cache");
  for (const char* option : {"--log", "--checkpoint"})
    expect_refused_keeping("train sem --device cpu --cache " + c + " -o " + path("log_new") + " " +
                               option + " " + c + "/index.json",
                           c + "/index.json");
  EXPECT_FALSE(fs::exists(path("log_new") + "/config.json"));
}

TEST_F(HostileOutputs, AReportNeverReplacesItsInput) {
  const std::string bvh = copy_of(kZeggsTake + ".bvh", "report.bvh");
  expect_refused_keeping("bench motion --rounds 1 --bvh " + bvh + " --json " + bvh, bvh);
}

TEST_F(HostileOutputs, TrainGenLogNeverEqualsTheModelsConfig) {
  const std::string m = model_copy("gen_log_model");
  expect_refused_keeping("train gen --device cpu --cache " + fake_cache("gen_log_cache") + " -m " +
                             m + " --log " + m + "/config.json",
                         m + "/config.json", "this run writes it twice");
}

TEST_F(HostileOutputs, ALogThatCannotBeWrittenIsRefused) {
  const CliRun r = run_casg("train sem --device cpu --cache " + fake_cache("full_cache") + " -o " +
                            path("full_new") + " --log /dev/full");
  EXPECT_TRUE(refused(r, "/dev/full"));
}

TEST_F(HostileOutputs, AnEmptyOutputIsRefusedBeforeTheModelLoads) {
  // A model folder that would fail to load: the empty --out must be refused first.
  const CliRun r =
      run_casg("generate --device cpu -m " + path("no_model") + " -f " + kSpeechWav + " -o ''");
  EXPECT_TRUE(refused(r, "--out is empty"));
}

TEST_F(HostileOutputs, AnOutputFormatTheCommandCannotWriteIsRefused) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"generate --device cpu -m " + path("no_model") + " -f " + kSpeechWav + " -o ", "g.glb"},
      {"motion encode --bvh " + kZeggsTake + ".bvh -o ", "e.bvh"},
      {"features mel --device cpu -f " + kSpeechWav + " -o ", "mel.wav"},
      {"plot --log " + path("no_log.jsonl") + " -o ", "plot.svg"},
      {"convert --to glb --bvh " + kZeggsTake + ".bvh -o ", "c.bvh"}};
  for (const auto& [args, out] : cases) {
    const CliRun r = run_casg(args + path(out));
    EXPECT_TRUE(refused(r, path(out))) << args;
    EXPECT_NE(r.output.find("writes"), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(path(out))) << out;
  }
}

TEST_F(HostileOutputs, InitRefusesAFolderThatIsNotWavlm) {
  const CliRun r = run_casg("init --skeleton " + kZeggsTake + ".bvh --wavlm " + model() + " -o " +
                            path("init_wavlm"));
  EXPECT_TRUE(refused(r, "is not a WavLM folder"));
  EXPECT_NE(r.output.find(model()), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(path("init_wavlm")));
}

TEST_F(HostileOutputs, InitOverwriteLeavesNoOldTrainingState) {
  const std::string m = model_copy("overwritten");
  std::ofstream(m + "/train-sem.ckpt") << "the old model's state";
  std::ofstream(m + "/train-gen.jsonl") << "{}\n";
  const CliRun r = run_casg("init --skeleton " + kZeggsTake + ".bvh --seed 9 --overwrite -o " + m);
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_FALSE(fs::exists(m + "/train-sem.ckpt"));
  EXPECT_FALSE(fs::exists(m + "/train-gen.jsonl"));
  EXPECT_TRUE(fs::exists(m + "/config.json"));
}

TEST_F(HostileOutputs, GenerateRefusesAWavlmItCannotUse) {
  const std::string base = "generate --device cpu -m " + model() + " -f " + kSpeechWav + " -o " +
                           path("wavlm_out.bvh") + " --wavlm ";
  EXPECT_TRUE(refused(run_casg(base + path("no_such_wavlm")), "no such folder"));
  EXPECT_TRUE(refused(run_casg(base + kWavlm), "has no WavLM branch"));
  EXPECT_FALSE(fs::exists(path("wavlm_out.bvh")));
}

// Every command's output options, each pointed at an input of the same run: refused naming it,
// the input unchanged.
TEST_F(HostileOutputs, EveryOutputOptionRefusesAnInputOfItsRun) {
  const std::string m = model_copy("walk_model"), c = fake_cache("walk_cache");
  const std::string bvh = copy_of(kZeggsTake + ".bvh", "walk.bvh"),
                    wav = copy_of(kSpeechWav, "walk.wav");
  io::write_file_atomic(path("walk.jsonl"), R"({"stage": "sem", "iter": 1, "loss": 1})"
                                            "\n");
  const std::string log = path("walk.jsonl");
  fs::create_directories(dir() / "walk_data");
  const std::string data = path("walk_data");
  fs::copy_file(bvh, data + "/take.bvh");
  const std::string gen = "generate --device cpu -m " + m + " -f " + wav + " -o ";
  const std::string sem = "train sem --device cpu --cache " + c + " -o " + path("walk_new");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {gen + m + "/config.json", m + "/config.json"},
      {gen + wav, wav},
      {"motion encode --bvh " + bvh + " -o " + bvh, bvh},
      {"motion encode --bvh " + bvh + " -o " + m + "/config.npy", m + "/config.json"},
      {"motion decode --features " + bvh + " --skeleton " + bvh + " -o " + bvh, bvh},
      {"features mel --device cpu -f " + wav + " -o " + wav, wav},
      {"features onsets -f " + wav + " -o " + wav, wav},
      {"features wavlm --device cpu -m " + kWavlm + " -f " + wav + " -o " + kWavlm + "/config.json",
       kWavlm + "/config.json"},
      {"features clip --device cpu -m " + kClip + " --text hi -o " + kClip + "/config.json",
       kClip + "/config.json"},
      {"render --bvh " + bvh + " -o " + bvh, bvh},
      {"plot --log " + log + " -o " + log, log},
      {"eval --audio " + wav + " --motion " + bvh + " --json " + bvh, bvh},
      {"eval --audio " + wav + " --motion " + bvh + " --plot " + bvh, bvh},
      {"eval sem --device cpu -m " + m + " --cache " + c + " --json " + c + "/index.json",
       c + "/index.json"},
      {"eval sem --device cpu -m " + m + " --cache " + c + " --json " + m + "/skeleton.bvh",
       m + "/skeleton.bvh"},
      {"eval train-extractor --device cpu --cache " + c + " -o " + c, c + "/index.json"},
      {"bench motion --rounds 1 --bvh " + bvh + " --json " + bvh, bvh},
      {"bench eval --rounds 1 -f " + wav + " --bvh " + bvh + " --json " + bvh, bvh},
      {sem + " --log " + c + "/index.json", c + "/index.json"},
      {sem + " --checkpoint " + c + "/index.json", c + "/index.json"},
      {"train sem --device cpu --cache " + c + " -o " + c, c + "/index.json"},
      {"train gen --device cpu --cache " + c + " -m " + m + " --log " + c + "/index.json",
       c + "/index.json"},
      {"train gen --device cpu --cache " + c + " -m " + m + " --checkpoint " + m +
           "/model.safetensors",
       m + "/model.safetensors"},
      {"data prepare --data " + data + " -o " + data, data + "/take.bvh"},
      {"convert --bvh " + bvh + " -o " + bvh, bvh},
      {"quantize --to q8 -m " + m + " -o " + m, m + "/config.json"},
      {"init --skeleton " + m + "/skeleton.bvh --overwrite -o " + m, m + "/skeleton.bvh"}};
  for (const auto& [args, input] : cases) {
    const std::string before = io::read_file(input);
    const CliRun r = run_casg(args);
    const std::string needle = input.substr(0, input.rfind('/'));  // the file, or its folder
    EXPECT_TRUE(refused(r, needle)) << args;
    EXPECT_EQ(io::read_file(input), before) << args << ": " << input << " was written";
  }
}

}  // namespace
}  // namespace casg::test
