#include "io/json_report.hpp"

#include <cmath>

#include "core/error.hpp"
#include "core/finite.hpp"
#include "io/atomic_file.hpp"

namespace casg::io {

namespace {

void check_at(const nlohmann::json& j, const std::string& what, const std::string& at) {
  if (j.is_number_float()) {
    const double v = j.get<double>();
    check(std::isfinite(v), [&] {
      return what + ": " + (at.empty() ? "the report" : at) + " is " + non_finite_name(v);
    });
  } else if (j.is_object()) {
    for (const auto& [key, value] : j.items())
      check_at(value, what, at.empty() ? key : at + "." + key);
  } else if (j.is_array()) {
    for (size_t i = 0; i < j.size(); ++i) check_at(j[i], what, at + "[" + std::to_string(i) + "]");
  }
}

}  // namespace

void check_finite_json(const nlohmann::json& j, const std::string& what) { check_at(j, what, ""); }

void write_json_report(const std::filesystem::path& path, const nlohmann::json& j, int indent) {
  check_finite_json(j, path.string());
  write_file_atomic(path, j.dump(indent) + "\n");
}

}  // namespace casg::io
