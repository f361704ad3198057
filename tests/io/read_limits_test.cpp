// io::read_file's limits through the binary: a device given as an input file fails at once
// (it used to be read until memory ran out), and nothing larger than CASG_MAX_INPUT_BYTES is read.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>

#include "tests/cli_run.hpp"

namespace {

const std::string kBvh = std::string(CASG_TEST_DATA) + "/../../data/zeggs/067_Speech_2_x_1_0.bvh";

void expect_one_line(const casg::test::CliRun& r, const std::string& says) {
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find(says), std::string::npos) << r.output;
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
}

}  // namespace

TEST(ReadLimits, DevicesAreNotInputFiles) {
  for (const std::string& args :
       {std::string("motion info /dev/zero"), std::string("eval --list /dev/zero"),
        "eval frechet /dev/zero " + kBvh, std::string("plot --log /dev/zero --out /tmp/x.png")})
    expect_one_line(casg::test::run_casg(args), "/dev/zero: not a regular file");
}

TEST(ReadLimits, LargerThanTheLimitIsRefused) {
  expect_one_line(casg::test::run_casg("motion info " + kBvh, "CASG_MAX_INPUT_BYTES=1000"),
                  kBvh + ": larger than 1000 bytes (CASG_MAX_INPUT_BYTES raises the limit)");
  expect_one_line(casg::test::run_casg("motion info " + kBvh, "CASG_MAX_INPUT_BYTES=lots"),
                  "CASG_MAX_INPUT_BYTES=lots: expected a whole number from 1 to 1125899906842624");
  EXPECT_EQ(casg::test::run_casg("motion info " + kBvh, "CASG_MAX_INPUT_BYTES=100000000").status,
            0);
}
