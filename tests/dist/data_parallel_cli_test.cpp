// Data-parallel training through the binary under mpirun (2 ranks, as CI runs it): 2 ranks ×
// batch 8 train the same parameters as 1 rank × batch 16, both stages, on the CPU backend and
// on lavapipe; a run resumes on another number of ranks; a rank that dies or hangs ends the job
// with an error instead of a hang; only `casg train` runs on several ranks.
#include <gtest/gtest.h>

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>
#include <vector>

#include "model/casg_model.hpp"
#include "tests/cli_run.hpp"
#include "tests/train/synthetic_data.hpp"
#include "train/checkpoint.hpp"

namespace fs = std::filesystem;
using casg::test::CliRun;
using casg::test::run_casg;
using casg::test::run_command;

#ifdef CASG_MPIEXEC

namespace {

// In the sanitizer build, without LeakSanitizer for the ranks: Open MPI's plugins allocate and
// are unloaded at MPI_Finalize, so their leaks have no module to be suppressed by
// (tools/lsan.supp); AddressSanitizer's other checks stay on.
const std::string kMpirun = "ASAN_OPTIONS=detect_leaks=0:abort_on_error=1 " +
                            std::string(CASG_MPIEXEC) + " --allow-run-as-root --oversubscribe ";
const std::string kRanks = kMpirun + "-np 2 ";

CliRun run_on_two_ranks(const std::string& args) {
  return run_command(kRanks + CASG_BINARY + " " + args);
}

// The largest |a − b| over every parameter of two model folders (same names and shapes).
double max_parameter_difference(const fs::path& a, const fs::path& b) {
  const casg::model::CasgModel ma = casg::model::load_model(a), mb = casg::model::load_model(b);
  double worst = 0;
  for (const auto& [name, p] : ma.params) {
    const auto& q = mb.params.at(name).data;
    EXPECT_EQ(p.data.size(), q.size()) << name;
    for (size_t i = 0; i < std::min(p.data.size(), q.size()); ++i)
      worst = std::max(worst, double(std::abs(p.data[i] - q[i])));
  }
  return worst;
}

std::vector<nlohmann::json> train_lines(const fs::path& log) {
  std::vector<nlohmann::json> lines;
  std::ifstream in(log);
  for (std::string l; std::getline(in, l);)
    if (auto j = nlohmann::json::parse(l); j["split"] == "train") lines.push_back(j);
  return lines;
}

// Adam moves an element by about lr a step at most, so after n steps the two runs' parameters
// differ by a fraction of lr · n when their gradients differ by float rounding (summed in
// another order); 5 % of it holds a bug (a missing part of the batch, a gradient summed but
// not averaged, another rank's noise) to account: those move parameters by whole steps.
constexpr double kLr = 1e-3;
double bound(int iterations) { return 0.05 * kLr * iterations; }

class DataParallelCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("casg_data_parallel_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    casg::train_fixture::write_synthetic_dataset(dir_ / "data");
    // With CLIP text, so that the SEM's text term (over a varying share of each part) trains.
    const CliRun r = run_casg("data prepare --data " + path("data") + " --out " + path("cache") +
                              " --val-seconds 0.8 --device cpu --quiet --clip " + CASG_TEST_DATA +
                              "/model/clip");
    ASSERT_EQ(r.status, 0) << r.output;
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static std::string path(const std::string& name) { return (dir_ / name).string(); }
  static std::string common(const std::string& device, int iterations, int batch) {
    return " --cache " + path("cache") + " --device " + device + " --iterations " +
           std::to_string(iterations) + " --batch " + std::to_string(batch) + " --lr 1e-3 --quiet";
  }

  // train sem into `one` (1 rank × 16) and `two` (2 ranks × 8); `extra` for both.
  void train_sem_both(const std::string& one, const std::string& two, const std::string& device,
                      int iterations, const std::string& extra = "") {
    CliRun r = run_casg("train sem --out " + path(one) + common(device, iterations, 16) + extra);
    ASSERT_EQ(r.status, 0) << r.output;
    r = run_on_two_ranks("train sem --out " + path(two) + common(device, iterations, 8) + extra);
    ASSERT_EQ(r.status, 0) << r.output;
  }
  // train gen from the SEM model `from`, copied into `one` and `two`, with `gen`'s options.
  void train_gen_both(const std::string& from, const std::string& one, const std::string& two,
                      const std::string& device, int iterations,
                      const std::string& gen = " --window 16 --stride 8") {
    for (const std::string& d : {one, two})
      fs::copy(dir_ / from, dir_ / d, fs::copy_options::recursive);
    CliRun r = run_casg("train gen --model " + path(one) + common(device, iterations, 16) + gen);
    ASSERT_EQ(r.status, 0) << r.output;
    r = run_on_two_ranks("train gen --model " + path(two) + common(device, iterations, 8) + gen);
    ASSERT_EQ(r.status, 0) << r.output;
  }

  static fs::path dir_;
};
fs::path DataParallelCli::dir_;

// The root alone logs: one line per iteration, with the global batch's loss terms.
void expect_same_logs(const fs::path& one, const fs::path& two, int iterations) {
  const auto a = train_lines(one), b = train_lines(two);
  ASSERT_EQ(a.size(), size_t(iterations));
  ASSERT_EQ(b.size(), size_t(iterations));
  for (size_t i = 0; i < a.size(); ++i)
    for (const auto& [k, v] : a[i].items())
      if (v.is_number_float()) {
        EXPECT_NEAR(v.get<double>(), b[i][k].get<double>(), 1e-4 * (1 + std::abs(v.get<double>())))
            << k << " at iteration " << i + 1;
      }
}

TEST_F(DataParallelCli, SemOnTwoRanksIsOneRankOfTwiceTheBatch) {
  train_sem_both("sem1", "sem2", "cpu", 4);
  EXPECT_LT(max_parameter_difference(dir_ / "sem1", dir_ / "sem2"), bound(4));
  expect_same_logs(dir_ / "sem1/train-sem.jsonl", dir_ / "sem2/train-sem.jsonl", 4);
  EXPECT_TRUE(train_lines(dir_ / "sem1/train-sem.jsonl")[0].contains("text"))
      << "the cache has no text";
  // Dead codes re-seeded from rows of both ranks' parts (one step: later steps' nearest codes
  // would tie between codes re-seeded from nearly equal rows, and rounding picks either).
  train_sem_both("reseed1", "reseed2", "cpu", 1, " --dead-after 1");
  EXPECT_GT(train_lines(dir_ / "reseed1/train-sem.jsonl")[0]["reseeded"].get<double>(), 0);
  EXPECT_LT(max_parameter_difference(dir_ / "reseed1", dir_ / "reseed2"), bound(1));
  expect_same_logs(dir_ / "reseed1/train-sem.jsonl", dir_ / "reseed2/train-sem.jsonl", 1);
}

TEST_F(DataParallelCli, GenOnTwoRanksIsOneRankOfTwiceTheBatch) {
  ASSERT_EQ(run_casg("train sem --out " + path("gen_sem") + common("cpu", 2, 16)).status, 0);
  train_gen_both("gen_sem", "gen1", "gen2", "cpu", 4);
  EXPECT_LT(max_parameter_difference(dir_ / "gen1", dir_ / "gen2"), bound(4));
  expect_same_logs(dir_ / "gen1/train-gen.jsonl", dir_ / "gen2/train-gen.jsonl", 4);
}

// The adversarial term's discriminator steps on each rank's part with the gradients averaged:
// the same discriminator, and the same adv_d / adv_g logged, as one rank's of the whole batch.
TEST_F(DataParallelCli, GenWithAdversaryOnTwoRanksIsOneRankOfTwiceTheBatch) {
  ASSERT_EQ(run_casg("train sem --out " + path("adv_sem") + common("cpu", 2, 16)).status, 0);
  train_gen_both("adv_sem", "adv1", "adv2", "cpu", 4, " --window 32 --stride 8 --adversarial 0.5");
  EXPECT_LT(max_parameter_difference(dir_ / "adv1", dir_ / "adv2"), bound(4));
  expect_same_logs(dir_ / "adv1/train-gen.jsonl", dir_ / "adv2/train-gen.jsonl", 4);
  EXPECT_TRUE(train_lines(dir_ / "adv1/train-gen.jsonl")[0].contains("adv_d"));
  const casg::train::Checkpoint d1 = casg::train::load_checkpoint(
                                    dir_ / "adv1/train_state/discriminator.safetensors"),
                                d2 = casg::train::load_checkpoint(
                                    dir_ / "adv2/train_state/discriminator.safetensors");
  for (const auto& [name, t] : d1.tensors) {
    if (name.rfind("discriminator.", 0) != 0) continue;
    const std::vector<float>& other = d2.tensors.at(name).data;
    for (size_t i = 0; i < t.data.size(); ++i)
      EXPECT_NEAR(t.data[i], other[i], bound(4)) << name << "[" << i << "]";
  }
}

// Without Vulkan's validation layers (every kernel's own test runs with them), which would make
// this test six times as long.
struct ValidationOff {
  ValidationOff()
      : had(std::getenv("CASG_VALIDATE") != nullptr), old(had ? std::getenv("CASG_VALIDATE") : "") {
    setenv("CASG_VALIDATE", "0", 1);
  }
  ~ValidationOff() { had ? setenv("CASG_VALIDATE", old.c_str(), 1) : unsetenv("CASG_VALIDATE"); }
  bool had;
  std::string old;
};

TEST_F(DataParallelCli, BothStagesOnTwoRanksOnLavapipe) {
  const ValidationOff off;
  train_sem_both("vk_sem1", "vk_sem2", "vulkan", 2);
  EXPECT_LT(max_parameter_difference(dir_ / "vk_sem1", dir_ / "vk_sem2"), bound(2));
  train_gen_both("vk_sem1", "vk_gen1", "vk_gen2", "vulkan", 2);
  EXPECT_LT(max_parameter_difference(dir_ / "vk_gen1", dir_ / "vk_gen2"), bound(2));
}

// A checkpoint holds no rank count: 2 ranks then 1, or 1 then 2, continue as one run would.
TEST_F(DataParallelCli, ResumesOnAnotherNumberOfRanks) {
  CliRun r = run_casg("train sem --out " + path("whole") + common("cpu", 4, 16));
  ASSERT_EQ(r.status, 0) << r.output;
  r = run_on_two_ranks("train sem --out " + path("halves") + common("cpu", 2, 8));
  ASSERT_EQ(r.status, 0) << r.output;
  r = run_casg("train sem --resume --out " + path("halves") + common("cpu", 4, 16));
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_LT(max_parameter_difference(dir_ / "whole", dir_ / "halves"), bound(4));
  expect_same_logs(dir_ / "whole/train-sem.jsonl", dir_ / "halves/train-sem.jsonl", 4);

  for (const char* d : {"gen_whole", "gen_halves"})
    fs::copy(dir_ / "whole", dir_ / d, fs::copy_options::recursive);
  const std::string gen = " --window 16 --stride 8";
  r = run_casg("train gen --model " + path("gen_whole") + common("cpu", 4, 16) + gen);
  ASSERT_EQ(r.status, 0) << r.output;
  r = run_casg("train gen --model " + path("gen_halves") + common("cpu", 2, 16) + gen);
  ASSERT_EQ(r.status, 0) << r.output;
  r = run_on_two_ranks("train gen --resume --model " + path("gen_halves") + common("cpu", 4, 8) +
                       gen);
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_LT(max_parameter_difference(dir_ / "gen_whole", dir_ / "gen_halves"), bound(4));
  expect_same_logs(dir_ / "gen_whole/train-gen.jsonl", dir_ / "gen_halves/train-gen.jsonl", 4);
}

// --minutes: rank 0's clock decides for both, so they stop after the same step (ranks stopping
// apart would leave one waiting in a collective until the timeout ended the job).
TEST_F(DataParallelCli, ATimeLimitStopsEveryRankAtTheSameStep) {
  const CliRun r =
      run_on_two_ranks("train sem --out " + path("timed") + " --cache " + path("cache") +
                       " --device cpu --batch 8 --minutes 0.03 --rank-timeout 20 --quiet");
  ASSERT_EQ(r.status, 0) << r.output;
  const auto lines = train_lines(dir_ / "timed/train-sem.jsonl");
  ASSERT_FALSE(lines.empty());
  EXPECT_NE(r.output.find("stage sem, " + std::to_string(lines.back()["iter"].get<int>()) +
                          " iterations"),
            std::string::npos)
      << r.output;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

TEST_F(DataParallelCli, ARankThatHangsOrDiesEndsTheJob) {
  for (const char* mode : {"stall", "die"}) {
    const auto t0 = std::chrono::steady_clock::now();
    const CliRun r = run_command(kRanks + CASG_RANK_FAULT + " " + mode);
    EXPECT_NE(r.status, 0) << mode << ": " << r.output;
    EXPECT_EQ(r.output.find("should not have"), std::string::npos) << r.output;
    EXPECT_LT(seconds_since(t0), 30.0) << mode << ": the job waited for the rank's minute";
    if (std::string(mode) == "stall") {  // rank 0's own timeout ended it, and said why
      EXPECT_NE(
          r.output.find(
              "casg: error (rank 0 of 2): no answer from the other ranks for 2 s while waiting for "
              "rank 1's value"),
          std::string::npos)
          << r.output;
    }
  }
}

// The pid of the process whose environment says it is MPI rank `rank` and whose command line
// names `marker`, or 0.
pid_t find_rank(int rank, const std::string& marker) {
  const std::string want = "OMPI_COMM_WORLD_RANK=" + std::to_string(rank);
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream cmd(e.path() / "cmdline"), env(e.path() / "environ");
    const std::string c((std::istreambuf_iterator<char>(cmd)), {}),
        v((std::istreambuf_iterator<char>(env)), {});
    if (c.find(marker) == std::string::npos || c.find("mpirun") != std::string::npos) continue;
    for (size_t at = 0; at < v.size(); at = v.find('\0', at) + 1) {
      if (v.compare(at, want.size() + 1, want + '\0') == 0) return pid_t(std::stoi(name));
      if (v.find('\0', at) == std::string::npos) break;
    }
  }
  return 0;
}

TEST_F(DataParallelCli, AKilledTrainingRankEndsTheJob) {
  const std::string model = path("killed");
  const std::string cmd = kRanks + CASG_BINARY + " train sem --out " + model +
                          common("cpu", 1000000, 8) + " > " + path("killed.out") + " 2>&1";
  std::vector<char*> argv{const_cast<char*>("sh"), const_cast<char*>("-c"),
                          const_cast<char*>(cmd.c_str()), nullptr};
  pid_t job = 0;
  ASSERT_EQ(posix_spawn(&job, "/bin/sh", nullptr, nullptr, argv.data(), environ), 0);
  const fs::path log = dir_ / "killed/train-sem.jsonl";
  for (int i = 0; i < 600 && train_lines(log).size() < 3; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ASSERT_GE(train_lines(log).size(), 3u) << "no training after 30 s";
  const pid_t rank1 = find_rank(1, model);
  ASSERT_GT(rank1, 0) << "rank 1 not found";
  const auto t0 = std::chrono::steady_clock::now();
  kill(rank1, SIGKILL);
  int st = 0;
  while (waitpid(job, &st, WNOHANG) == 0 && seconds_since(t0) < 60)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  if (seconds_since(t0) >= 60) kill(job, SIGKILL), waitpid(job, &st, 0);
  EXPECT_LT(seconds_since(t0), 60.0) << "the job went on without rank 1";
  EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) != 0);
}

// Ranks that read different caches (a copy that differs between machines) stop at the start,
// rather than train apart or wait for each other at different steps.
TEST_F(DataParallelCli, RanksWithDifferentCachesStop) {
  CliRun r = run_casg("data prepare --data " + path("data") + " --out " + path("cache_other") +
                      " --val-seconds 1.2 --device cpu --quiet");
  ASSERT_EQ(r.status, 0) << r.output;
  const std::string train = std::string(CASG_BINARY) + " train sem --out " + path("apart") +
                            " --device cpu --iterations 2 --quiet --cache ";
  r = run_command(kMpirun + "-np 1 " + train + path("cache") + " : -np 1 " + train +
                  path("cache_other"));
  EXPECT_NE(r.status, 0);
  EXPECT_NE(
      r.output.find("the ranks see different training windows (1 rank(s) differ from rank 0's "),
      std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(dir_ / "apart/train-sem.jsonl"));
}

TEST_F(DataParallelCli, OnlyTrainRunsOnSeveralRanks) {
  const CliRun r = run_on_two_ranks("data prepare --data " + path("data") + " --out " +
                                    path("cache2") + " --quiet");
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.output.find("only `casg train` runs on several MPI ranks"), std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(dir_ / "cache2"));
}

}  // namespace

#else

TEST(DataParallelCli, NeedsMpi) { GTEST_SKIP() << "built without CASG_MPI: no mpirun tests"; }

#endif
