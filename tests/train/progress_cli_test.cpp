// The progress reporter as `data prepare` and `train` use it, in a log (stderr not a TTY):
// plain lines with the count, rate and the commands' own figures, no carriage returns.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "tests/cli_run.hpp"
#include "tests/train/synthetic_data.hpp"

namespace fs = std::filesystem;
using casg::test::CliRun;
using casg::test::run_casg;

TEST(ProgressCli, PrepareAndTrainReportInPlainLines) {
  const fs::path d =
      fs::temp_directory_path() / ("casg_progress_cli_" + std::to_string(::getpid()));
  fs::remove_all(d);
  casg::train_fixture::write_synthetic_dataset(d / "data");
  auto p = [&](const char* name) { return (d / name).string(); };
  CliRun r = run_casg("data prepare --data " + p("data") + " -o " + p("cache") +
                      " --val-seconds 0.8 -t 2");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("data prepare 2/2 takes, "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find(".bvh: "), std::string::npos)
      << r.output;  // a take's own line, "data: X.bvh: N frames"
  EXPECT_NE(r.output.find(" clips\n"), std::string::npos) << r.output;
  r = run_casg("train sem -o " + p("model") + " --cache " + p("cache") +
               " --device cpu --iterations 3 --batch 4 -t 2");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("train sem 1/3 it, "), std::string::npos)
      << r.output;  // the first update
  EXPECT_NE(r.output.find("train sem 3/3 it, "), std::string::npos) << r.output;  // the last
  EXPECT_NE(r.output.find("ETA "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find(" rec "), std::string::npos) << r.output;  // a loss term
  EXPECT_EQ(r.output.find('\r'), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find('\x1b'), std::string::npos) << r.output;
  fs::remove_all(d);
}
