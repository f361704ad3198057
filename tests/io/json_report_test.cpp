#include "io/json_report.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "io/atomic_file.hpp"
#include "tests/error_of.hpp"

namespace casg::io {
namespace {

using test::error_of;

// nlohmann writes NaN as null: a report is refused instead, naming the number's place.
TEST(JsonReport, NonFiniteNumbersAreNamedAndNotWritten) {
  const nlohmann::json ok = {{"clips", {{{"beat_align", 0.25}, {"frames", 90}}}}, {"mean", 1.5}};
  EXPECT_EQ(error_of([&] { check_finite_json(ok, "r.json"); }), "(no error)");
  nlohmann::json bad = ok;
  bad["clips"][0]["beat_align"] = std::nan("");
  EXPECT_EQ(error_of([&] { check_finite_json(bad, "r.json"); }),
            "r.json: clips[0].beat_align is nan");
  EXPECT_EQ(error_of([] { check_finite_json(nlohmann::json(-INFINITY), "r.json"); }),
            "r.json: the report is -inf");
  const std::filesystem::path p =
      std::filesystem::temp_directory_path() / ("report_" + std::to_string(::getpid()) + ".json");
  EXPECT_NE(error_of([&] { write_json_report(p, bad); }), "(no error)");
  EXPECT_FALSE(std::filesystem::exists(p));
  write_json_report(p, ok);
  EXPECT_EQ(nlohmann::json::parse(read_file(p)), ok);
  std::filesystem::remove(p);
}

}  // namespace
}  // namespace casg::io
