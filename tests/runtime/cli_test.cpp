// The runtime as a user meets it through the CLI: device listing, device choice, profiling,
// traces.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "tests/cli_run.hpp"

namespace {

using casg::test::CliRun;

CliRun run(const std::string& env, const std::string& args) {
  return casg::test::run_casg(args, env);
}

TEST(RuntimeCli, DevicesListsLimits) {
  const CliRun r = run("", "devices");
  EXPECT_EQ(r.status, 0) << r.output;
  for (const char* what :
       {"subgroup", "shared memory", "fp16", "int8", "heap", "max allocation", "memory: "})
    EXPECT_NE(r.output.find(what), std::string::npos) << what << " missing from:\n" << r.output;
}

TEST(RuntimeCli, MemoryPathIsShownAndForcedByName) {
  const CliRun r = run("CASG_VK_MEMORY=staging", "devices");
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("memory: staging"), std::string::npos) << r.output;
  const CliRun bad = run("CASG_VK_MEMORY=bogus", "devices");
  EXPECT_EQ(bad.status, 1) << bad.output;
  EXPECT_EQ(bad.output, "casg: error: CASG_VK_MEMORY=bogus: expected auto or staging\n");
}

TEST(RuntimeCli, VersionNamesTheProjectVersion) {
  const CliRun r = run("", "--version");
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(r.output.rfind("casg 0.2.0", 0), 0u)
      << r.output;  // then "(git <commit>)" in a checkout
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
}

TEST(RuntimeCli, UnknownDeviceIsAOneLineError) {
  const CliRun r = run("CASG_DEVICE=no-such-gpu", "bench kernels --filter dispatch");
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find("casg: error: CASG_DEVICE=no-such-gpu"), std::string::npos) << r.output;
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
}

TEST(RuntimeCli, ProfilePrintsATablePerKernel) {
  const std::string args = "bench kernels --filter dispatch --reps 4 --rounds 2";
  EXPECT_EQ(run("CASG_PROFILE=0", args).output.find("casg profile"), std::string::npos);
  const CliRun r = run("CASG_PROFILE=1", args);
  EXPECT_EQ(r.status, 0) << r.output;
  const size_t table = r.output.find("casg profile");
  ASSERT_NE(table, std::string::npos) << r.output;
  // Three submissions (one warm-up, two timed) of 4 empty dispatches: 12 calls.
  const size_t row = r.output.find("\nempty ", table);
  ASSERT_NE(row, std::string::npos) << r.output;
  EXPECT_EQ(std::stoi(r.output.substr(r.output.find_first_not_of(' ', row + 7))), 12) << r.output;
}

// CASG_PROFILE=<file>.json writes a Chrome trace: one complete event per dispatch (and per fill
// or copy), on a track per sequence, with the declared work.
TEST(RuntimeCli, ProfileWritesAChromeTrace) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("casg_trace_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto path = dir / "trace.json";
  const CliRun r =
      run("CASG_PROFILE=" + path.string(), "bench kernels --filter dispatch --reps 4 --rounds 2");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("casg profile"), std::string::npos) << r.output;  // and the table
  std::ifstream f(path);
  ASSERT_TRUE(f) << "no trace at " << path << "\n" << r.output;
  const nlohmann::json doc = nlohmann::json::parse(f);  // throws if it is not JSON
  int dispatches = 0, fills = 0;
  std::set<int64_t> tracks;
  for (const auto& e : doc.at("traceEvents")) {
    if (e.at("ph") == "M") continue;
    EXPECT_EQ(e.at("ph"), "X");
    EXPECT_GE(e.at("ts").get<double>(), 0.0);
    EXPECT_GE(e.at("dur").get<double>(), 0.0);
    EXPECT_TRUE(e.at("args").contains("flops") && e.at("args").contains("bytes"));
    tracks.insert(e.at("tid").get<int64_t>());
    if (e.at("cat") == "dispatch") {
      EXPECT_EQ(e.at("name"), "empty");
      ++dispatches;
    } else {
      EXPECT_EQ(e.at("name"), "fill");
      ++fills;
    }
  }
  // Three submissions (one warm-up, two timed) of 4 empty dispatches; one zero fill of the
  // bound tensor, in the context's own sequence.
  EXPECT_EQ(dispatches, 12);
  EXPECT_EQ(fills, 1);
  EXPECT_EQ(tracks.size(), 2u);
  std::filesystem::remove_all(dir);
}

TEST(RuntimeCli, BenchKernelsMeasuresCopyBandwidth) {
  const CliRun r = run("", "bench kernels --filter copy --reps 2 --rounds 1");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("of copy"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("copy         32 MiB"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("100%"), std::string::npos) << r.output;  // copy against itself
}

}  // namespace
