// The training commands end to end through the binary: data prepare --wavlm --time-scales ->
// train sem -> train gen -> generate with the WavLM branch, the errors a user meets on the way,
// and kill -9 during training.
#include <gtest/gtest.h>

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <thread>
#include <vector>

#include "motion/bvh.hpp"
#include "tests/cli_run.hpp"
#include "tests/leftovers.hpp"
#include "tests/train/synthetic_data.hpp"

namespace fs = std::filesystem;
using casg::test::CliRun;
using casg::test::run_casg;

TEST(TrainCli, WavlmBranchFromPrepareToGenerate) {
  const fs::path d = fs::temp_directory_path() / ("casg_train_cli_" + std::to_string(::getpid()));
  fs::remove_all(d);
  casg::train_fixture::write_synthetic_dataset(d / "data");
  const std::string wavlm = std::string(CASG_TEST_DATA) + "/model/wavlm_base";
  auto p = [&](const char* name) { return (d / name).string(); };

  CliRun r =
      run_casg("data prepare --data " + p("data") + " --out " + p("cache") +
               " --val-seconds 0.8 --wavlm " + wavlm + " --device cpu --time-scales 0.9,1 --quiet");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("8 clip(s)"), std::string::npos)
      << r.output;  // 2 takes x 2 speeds x mirror
  EXPECT_TRUE(fs::exists(d / "cache/clips/0.wavlm.npy"));
  EXPECT_TRUE(fs::exists(d / "cache/clips/0_mirror_x0.9.wavlm.npy"));
  const std::string common =
      " --cache " + p("cache") + " --device cpu --iterations 3 --batch 4 --quiet";
  r = run_casg("train sem --out " + p("model") + common);
  ASSERT_EQ(r.status, 0) << r.output;
  // The model took the cache's WavLM branch: 32 wide, hidden state 2 of the 2-layer test model.
  const auto cfg = nlohmann::json::parse(std::ifstream(d / "model/config.json"));
  ASSERT_TRUE(cfg.contains("wavlm") && !cfg["wavlm"].is_null()) << cfg.dump();
  EXPECT_EQ(cfg["wavlm"]["dim"], 32);
  EXPECT_EQ(cfg["wavlm"]["layer"], 2);
  EXPECT_EQ(cfg["wavlm"]["rate"], 800.0);
  // The temporal SEM alone: 8 codes a 32-frame window; no text in this cache.
  r = run_casg("eval sem --model " + p("model") + " --cache " + p("cache") +
               " --part train --joints Spine2,LeftArm,RightArm --json " + p("sem.json"));
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("codes per window      8"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("(the cache has no text)"), std::string::npos) << r.output;
  const auto sem = nlohmann::json::parse(std::ifstream(d / "sem.json"));
  EXPECT_EQ(sem["codes_per_window"], 8);
  EXPECT_EQ(sem["dead_codes"].get<int>(), sem["codes"].get<int>() - sem["codes_used"].get<int>());
  EXPECT_EQ(sem["same_word_pairs"], 0);
  r = run_casg("train gen --model " + p("model") + common + " --window 16 --stride 16");
  ASSERT_EQ(r.status, 0) << r.output;
  r = run_casg("generate --model " + p("model") + " --audio " + p("data/spk1/a.wav") + " --out " +
               p("a.bvh") + " --device cpu");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(r.output.find("untrained"), std::string::npos) << r.output;
  EXPECT_EQ(casg::motion::read_bvh(d / "a.bvh").frames, 90);
  r = run_casg("generate --model " + p("model") + " --audio " + p("data/spk1/a.wav") + " --out " +
               p("s.bvh") + " --device cpu --sem-weight 1");  // the temporal SEM crossfaded in
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(casg::motion::read_bvh(d / "s.bvh").frames, 90);

  // A quantised model generates (WavLM branch and all) but does not train.
  r = run_casg("quantize --model " + p("model") + " --to q8 --out " + p("model-q8"));
  ASSERT_EQ(r.status, 0) << r.output;
  r = run_casg("generate --model " + p("model-q8") + " --audio " + p("data/spk1/a.wav") +
               " --out " + p("q.bvh") + " --device cpu");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(casg::motion::read_bvh(d / "q.bvh").frames, 90);
  r = run_casg("train gen --model " + p("model-q8") + common);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.output.find(p("model-q8") +
                          ": its weights are q8 (casg quantize); train the f32 model it came from"),
            std::string::npos)
      << r.output;

  // A WavLM-branch model cannot train on a cache without WavLM features.
  r = run_casg("data prepare --data " + p("data") + " --out " + p("plain") +
               " --val-seconds 0.8 --quiet");
  ASSERT_EQ(r.status, 0) << r.output;
  r = run_casg("train gen --model " + p("model") + " --cache " + p("plain") +
               " --device cpu --iterations 1 --quiet");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.output.find("--wavlm"), std::string::npos) << r.output;
  // A WavLM directory that is not one: one line naming it, no cache left behind.
  r = run_casg("data prepare --data " + p("data") + " --out " + p("bad") + " --wavlm " +
               p("nowhere") + " --quiet");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.output.find("nowhere"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(d / "bad"));
  EXPECT_FALSE(casg::test::has_leftovers(d / "bad"));
  fs::remove_all(d);
}

// A model whose config sets other band edges than the cache's features were made with is refused
// by `train gen` in one line naming the setting and both values; a cache prepared with that
// config (data prepare --config) trains.
TEST(TrainCli, CacheOfOtherAudioSettingsIsRefused) {
  const fs::path d = fs::temp_directory_path() / ("casg_train_audio_" + std::to_string(::getpid()));
  fs::remove_all(d);
  casg::train_fixture::write_synthetic_dataset(d / "data");
  auto p = [&](const char* name) { return (d / name).string(); };
  CliRun r = run_casg("data prepare --data " + p("data") + " --out " + p("cache") +
                      " --val-seconds 0.8 --quiet");
  ASSERT_EQ(r.status, 0) << r.output;
  r = run_casg("init --skeleton " + p("cache/skeleton.bvh") + " --out " + p("model"));
  ASSERT_EQ(r.status, 0) << r.output;
  nlohmann::json cfg = nlohmann::json::parse(std::ifstream(d / "model/config.json"));
  ASSERT_EQ(cfg["audio"]["fmax"], 7600.0) << cfg.dump();
  cfg["audio"]["fmax"] = 7000.0;
  std::ofstream(d / "model/config.json") << cfg.dump(1);
  const std::string train = " --device cpu --iterations 1 --batch 2 --window 16 --quiet";
  r = run_casg("train gen --model " + p("model") + " --cache " + p("cache") + train);
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find(p("cache") +
                          ": the cache's audio settings differ from the model's config: fmax "
                          "7600 (cache) vs 7000 (model); prepare a cache with the model's config"),
            std::string::npos)
      << r.output;
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  r = run_casg("data prepare --data " + p("data") + " --out " + p("cache7000") + " --config " +
               p("model/config.json") + " --val-seconds 0.8 --quiet");
  ASSERT_EQ(r.status, 0) << r.output;
  r = run_casg("train gen --model " + p("model") + " --cache " + p("cache7000") + train);
  EXPECT_EQ(r.status, 0) << r.output;
  fs::remove_all(d);
}

// kill -9 at arbitrary moments of a run that checkpoints every iteration: the checkpoint left
// behind always loads, and --resume continues from it.
TEST(TrainCli, KillNineLeavesALoadableCheckpoint) {
  const fs::path d = fs::temp_directory_path() / ("casg_train_kill_" + std::to_string(::getpid()));
  fs::remove_all(d);
  casg::train_fixture::write_synthetic_dataset(d / "data");
  const std::string cache = (d / "cache").string(), model = (d / "model").string();
  CliRun r = run_casg("data prepare --data " + (d / "data").string() + " --out " + cache +
                      " --val-seconds 0.8 --quiet");
  ASSERT_EQ(r.status, 0) << r.output;
  const fs::path ckpt = d / "model/train-gen.ckpt";
  r = run_casg("train sem --out " + model + " --cache " + cache +
               " --device cpu --iterations 2 --quiet");
  ASSERT_EQ(r.status, 0) << r.output;
  // A second new model over it needs --overwrite; the cache itself is never a model's folder.
  r = run_casg("train sem --out " + model + " --cache " + cache +
               " --device cpu --iterations 2 --quiet");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.output.find("holds a casg model already: pass --overwrite"), std::string::npos)
      << r.output;
  r = run_casg("train sem --out " + cache + " --cache " + cache +
               " --device cpu --iterations 2 --overwrite --quiet");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.output.find("is an input of this run"), std::string::npos) << r.output;
  for (int round = 0; round < 3; ++round) {
    std::vector<std::string> args{CASG_BINARY, "train",        "gen",     "--model",
                                  model,       "--cache",      cache,     "--device",
                                  "cpu",       "--iterations", "1000000", "--checkpoint-every",
                                  "1",         "--batch",      "2",       "--window",
                                  "16",        "--val-every",  "1000000", "--quiet"};
    if (round > 0) args.push_back("--resume");
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    pid_t pid = 0;
    ASSERT_EQ(posix_spawn(&pid, CASG_BINARY, nullptr, nullptr, argv.data(), environ), 0);
    // Wait for a checkpoint (or a newer one), then kill at a different moment each round.
    const auto before = fs::exists(ckpt) ? fs::last_write_time(ckpt) : fs::file_time_type::min();
    for (int i = 0; i < 600 && !(fs::exists(ckpt) && fs::last_write_time(ckpt) > before); ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    ASSERT_TRUE(fs::exists(ckpt)) << "no checkpoint after 30 s";
    std::this_thread::sleep_for(std::chrono::milliseconds(37 * round + 11));
    kill(pid, SIGKILL);
    int st = 0;
    waitpid(pid, &st, 0);
    ASSERT_TRUE(WIFSIGNALED(st)) << "train gen ended before the kill";
  }
  // --resume where there is no checkpoint is an error, not a fresh start.
  r = run_casg("train gen --model " + model + " --cache " + cache +
               " --device cpu --iterations 1 --batch 2 --window 16 --resume --checkpoint " +
               (d / "none.ckpt").string());
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find("none.ckpt: no checkpoint to resume from"), std::string::npos)
      << r.output;
  // The last checkpoint loads and training continues from it.
  r = run_casg("train gen --model " + model + " --cache " + cache +
               " --device cpu --minutes 0.005 --batch 2 --window 16 --resume");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("resumed from"), std::string::npos) << r.output;
  fs::remove_all(d);
}

// `bench train` times each recipe named, on each backend, in one process.
TEST(TrainCli, BenchTrainTimesEachRecipe) {
  const fs::path json =
      fs::temp_directory_path() / ("casg_bench_train_" + std::to_string(::getpid()) + ".json");
  const CliRun r = run_casg(
      "bench train --preset casg-small --stage gen --batch 2 --frames 8 --rounds 1 "
      "--recipe casg,zeggs --backends vulkan,cpu --json " +
      json.string());
  ASSERT_EQ(r.status, 0) << r.output;
  std::ifstream in(json);
  const nlohmann::json j = nlohmann::json::parse(in);
  fs::remove(json);
  ASSERT_EQ(j.size(), 4u) << j.dump();
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(j[i]["recipe"], i < 2 ? "casg" : "zeggs") << j.dump();
    EXPECT_EQ(j[i]["backend"], i % 2 == 0 ? "vulkan" : "cpu") << j.dump();
    EXPECT_GT(j[i]["ms"].get<double>(), 0.0);
  }
  EXPECT_EQ(j[0]["submits_per_step"], 1.0)
      << j.dump();  // the whole step, every term, one submission
  EXPECT_NE(run_casg("bench train --stage gen --recipe fancy --backends cpu").status, 0);
}

namespace {
// Every file under `dir`, relative path -> bytes.
std::map<std::string, std::string> tree_bytes(const fs::path& dir) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) {
      std::ifstream in(e.path(), std::ios::binary);
      out[fs::relative(e.path(), dir).string()] =
          std::string(std::istreambuf_iterator<char>(in), {});
    }
  return out;
}
}  // namespace

// Takes are prepared on the CPU threads a batch at a time and enter the cache in order: 1, 2
// and 3 threads write the same bytes, a bad take in a batch included (the takes after it are
// numbered, and split every 2nd, as if it had never been there).
TEST(TrainCli, PrepareIsTheSameOnAnyThreadCount) {
  const fs::path d =
      fs::temp_directory_path() / ("casg_prepare_threads_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d / "data");
  for (int k = 0; k < 7; ++k) {
    const std::string n = "t" + std::to_string(k);
    casg::train_fixture::write_synthetic_bvh(d / "data" / (n + ".bvh"), 60 + 7 * k, 0.4 * k);
    casg::train_fixture::write_synthetic_wav(d / "data" / (n + ".wav"), 2.5, 200.0 + 15 * k);
  }
  std::ofstream(d / "data/t2.bvh") << "HIERARCHY\nROOT Hips\n{ garbage";
  std::map<std::string, std::string> first;
  for (int threads : {1, 2, 3}) {
    const std::string out = (d / ("c" + std::to_string(threads))).string();
    const CliRun r = run_casg("data prepare --data " + (d / "data").string() + " --out " + out +
                              " --val-every 2 --quiet -t " + std::to_string(threads));
    ASSERT_EQ(r.status, 0) << r.output;
    EXPECT_NE(r.output.find("6 take(s)"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("t2.bvh"), std::string::npos) << r.output;  // listed as skipped
    const auto files = tree_bytes(out);
    if (first.empty()) {
      first = files;
      EXPECT_TRUE(files.count("clips/5.pose.npy")) << "six takes, numbered 0-5";
      continue;
    }
    ASSERT_EQ(files.size(), first.size()) << threads << " threads";
    for (const auto& [name, bytes] : first)
      EXPECT_EQ(files.at(name), bytes) << name << ", " << threads << " threads";
  }
  fs::remove_all(d);
}

// kill -9 during `data prepare`, then `--resume`: the finished takes are kept, the rest done, and
// the cache is the same bytes as an uninterrupted run's; the leftover is refused without
// --resume, and resuming with other options is refused.
TEST(TrainCli, KilledPrepareResumes) {
  const fs::path d =
      fs::temp_directory_path() / ("casg_prepare_resume_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d / "data");
  for (int k = 0; k < 40; ++k) {
    const std::string n = "t" + std::to_string(k / 10) + std::to_string(k % 10);
    casg::train_fixture::write_synthetic_bvh(d / "data" / (n + ".bvh"), 600, 0.1 * k);
    casg::train_fixture::write_synthetic_wav(d / "data" / (n + ".wav"), 20.0, 150.0 + 5 * k);
  }
  std::ofstream(d / "data/t05.bvh")
      << "HIERARCHY\nROOT Hips\n{ garbage";  // skipped, in the journal too
  const std::string data = (d / "data").string(), whole = (d / "whole").string(),
                    cache = (d / "cache").string();
  const std::string opts = " --time-scales 0.9,1 --quiet -t 1";
  CliRun r = run_casg("data prepare --data " + data + " --out " + whole + opts);
  ASSERT_EQ(r.status, 0) << r.output;

  std::vector<std::string> args{CASG_BINARY, "data",          "prepare", "--data",  data, "--out",
                                cache,       "--time-scales", "0.9,1",   "--quiet", "-t", "1"};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  ASSERT_EQ(posix_spawn(&pid, CASG_BINARY, nullptr, nullptr, argv.data(), environ), 0);
  const fs::path journal = d / "cache.partial/journal.jsonl";
  const auto lines = [&] {
    std::ifstream in(journal);
    return std::count(std::istreambuf_iterator<char>(in), {}, '\n');
  };
  for (int i = 0; i < 20000 && lines() < 8; ++i)
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  kill(pid, SIGKILL);
  int st = 0;
  waitpid(pid, &st, 0);
  ASSERT_TRUE(WIFSIGNALED(st)) << "data prepare ended before the kill";
  ASSERT_GE(lines(), 8);
  EXPECT_FALSE(fs::exists(cache));

  r = run_casg("data prepare --data " + data + " --out " + cache + opts);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.output.find("cache.partial: an unfinished run left it: --resume continues it"),
            std::string::npos)
      << r.output;
  r = run_casg("data prepare --data " + data + " --out " + cache + " --no-mirror --resume" + opts);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.output.find("started with other options or takes"), std::string::npos) << r.output;
  r = run_casg("data prepare --data " + data + " --out " + cache + " --resume" + opts);
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("39 take(s)"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(d / "cache.partial"));
  const auto want = tree_bytes(whole), got = tree_bytes(cache);
  ASSERT_EQ(got.size(), want.size());
  for (const auto& [name, bytes] : want) EXPECT_EQ(got.at(name), bytes) << name;
  r = run_casg("data prepare --data " + data + " --out " + (d / "fresh").string() + " --resume" +
               opts);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.output.find("--resume: there is no"), std::string::npos) << r.output;
  fs::remove_all(d);
}
