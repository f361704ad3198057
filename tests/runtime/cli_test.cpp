// The runtime as a user meets it through the CLI: device listing, device choice, profiling.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>

#include "tests/cli_run.hpp"

namespace {

using casg::test::CliRun;

CliRun run(const std::string& env, const std::string& args) { return casg::test::run_casg(args, env); }

TEST(RuntimeCli, DevicesListsLimits) {
  const CliRun r = run("", "devices");
  EXPECT_EQ(r.status, 0) << r.output;
  for (const char* what : {"subgroup", "shared memory", "fp16", "int8", "heap", "max allocation"})
    EXPECT_NE(r.output.find(what), std::string::npos) << what << " missing from:\n" << r.output;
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

}  // namespace
