#include "apps/casg/option_range.hpp"

#include <cmath>
#include <cstdio>
#include <string>

namespace casg::cli {
namespace {

// 1000 rather than 1e+03, and 0.9 rather than 0.90000000000000002.
std::string number(double v) {
  if (v == std::floor(v) && std::fabs(v) < 1e16) return std::to_string((long long)v);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

CLI::Validator range(double lo, double hi, bool lo_open) {
  const std::string text = (lo_open ? "(" : "[") + number(lo) + ", " + number(hi) + "]";
  return CLI::Validator(
      [=](std::string& s) -> std::string {
        double v = 0;
        const bool ok = CLI::detail::lexical_cast(s, v) && std::isfinite(v) &&
                        (lo_open ? v > lo : v >= lo) && v <= hi;
        return ok ? std::string() : "must be in " + text + ", got '" + s + "'";
      },
      text);
}

}  // namespace

CLI::Validator in_range(double lo, double hi) { return range(lo, hi, false); }

CLI::Validator above(double lo, double hi) { return range(lo, hi, true); }

CLI::Validator name_list() {
  return CLI::Validator(
      [](std::string& s) -> std::string {
        std::string item;
        for (size_t i = 0; i <= s.size(); ++i) {
          if (i < s.size() && s[i] != ',') {
            if (s[i] != ' ') item += s[i];
            continue;
          }
          if (item.empty()) return "expected comma-separated names, none empty, got '" + s + "'";
          item.clear();
        }
        return std::string();
      },
      "NAMES");
}

}  // namespace casg::cli
