#include "train/beat_labels.hpp"

#include <cmath>
#include <sstream>
#include <string>

#include "core/error.hpp"
#include "io/atomic_file.hpp"

namespace casg::train {

std::vector<float> beat_frame_scores(const std::filesystem::path& file, char separator,
                                     int64_t frames, double fps) {
  struct Row {
    double start, end;
    float score;
  };
  std::vector<Row> rows;
  std::istringstream in(io::read_file(file));
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    std::vector<std::string> f;
    std::istringstream ls(line);
    for (std::string x; std::getline(ls, x, separator);) f.push_back(x);
    const std::string where = file.string() + ":" + std::to_string(n);
    check(f.size() >= 5, [&] { return where + ": expected name, start, end, duration, score"; });
    const auto number = [&](const std::string& s, const char* what) {
      size_t used = 0;
      double v = 0;
      try {
        v = std::stod(s, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      check(used > 0 && s.find_first_not_of(" \t", used) == std::string::npos && std::isfinite(v),
            [&] { return where + ": " + what + " '" + s + "' is not a number"; });
      return v;
    };
    rows.push_back({number(f[1], "start"), number(f[2], "end"), float(number(f[4], "score"))});
  }
  std::vector<float> out(size_t(frames), 0.0f);
  for (int64_t i = 0; i < frames; ++i) {
    const double t = double(i) / fps;
    for (const Row& r : rows)
      if (r.start <= t && t <= r.end) {
        out[size_t(i)] = r.score;
        break;
      }
  }
  return out;
}

}  // namespace casg::train
