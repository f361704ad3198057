#include "motion/normalization.hpp"

#include <cmath>
#include <nlohmann/json.hpp>

#include "core/error.hpp"
#include "io/atomic_file.hpp"

namespace casg::motion {

StatsAccumulator::StatsAccumulator(FeatureLayout layout, int skip)
    : layout_(layout), skip_(skip), sum_(layout.dims, 0.0), sum_sq_(layout.dims, 0.0) {}

void StatsAccumulator::add(const float* data, int frames) {
  const int D = layout_.dims;
  for (int f = skip_; f < frames - skip_; ++f) {
    const float* row = data + static_cast<size_t>(f) * D;
    for (int d = 0; d < D; ++d) {
      sum_[d] += row[d];
      sum_sq_[d] += static_cast<double>(row[d]) * row[d];
    }
    ++count_;
  }
}

NormStats StatsAccumulator::finish(StdMode mode, double epsilon) const {
  check(count_ > 0, "normalisation statistics: no frames (clips shorter than 2 * skip + 1?)");
  const int D = layout_.dims;
  const double n = static_cast<double>(count_);
  NormStats s;
  s.mode = mode;
  s.epsilon = epsilon;
  s.layout = layout_.name();
  s.mean.resize(D);
  s.std.resize(D);
  for (int d = 0; d < D; ++d) {
    const double mean = sum_[d] / n;
    s.mean[d] = static_cast<float>(mean);
    s.std[d] = static_cast<float>(std::sqrt(std::max(0.0, sum_sq_[d] / n - mean * mean)) + epsilon);
  }
  if (mode == StdMode::Grouped) {
    for (const FeatureGroup& g : layout_.groups()) {
      double sum = 0, sum_sq = 0;
      for (int d = g.offset; d < g.offset + g.size; ++d) sum += sum_[d], sum_sq += sum_sq_[d];
      const double m = n * g.size, mean = sum / m;
      const float std =
          static_cast<float>(std::sqrt(std::max(0.0, sum_sq / m - mean * mean)) + epsilon);
      for (int d = g.offset; d < g.offset + g.size; ++d) s.std[d] = std;
    }
  }
  return s;
}

void normalize(float* data, int frames, const NormStats& s) {
  const int D = s.dims();
  for (int f = 0; f < frames; ++f)
    for (int d = 0; d < D; ++d) {
      float& x = data[static_cast<size_t>(f) * D + d];
      x = (x - s.mean[d]) / s.std[d];
    }
}

void denormalize(float* data, int frames, const NormStats& s) {
  const int D = s.dims();
  for (int f = 0; f < frames; ++f)
    for (int d = 0; d < D; ++d) {
      float& x = data[static_cast<size_t>(f) * D + d];
      x = x * s.std[d] + s.mean[d];
    }
}

void save_stats(const std::filesystem::path& path, const NormStats& s) {
  nlohmann::json j;
  j["format"] = "casg-norm-stats";
  j["version"] = 1;
  j["mode"] = s.mode == StdMode::Grouped ? "grouped" : "per_dimension";
  j["epsilon"] = s.epsilon;
  j["layout"] = s.layout;
  j["dims"] = s.dims();
  j["mean"] = s.mean;
  j["std"] = s.std;
  io::write_file_atomic(path, j.dump() + "\n");
}

NormStats load_stats(const std::filesystem::path& path) {
  const std::string name = path.string();
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(io::read_file(path));
  } catch (const nlohmann::json::exception& e) {
    fail(name + ": not JSON: " + e.what());
  }
  check(j.is_object() && j.value("format", "") == "casg-norm-stats",
        name + ": not a casg normalisation file");
  check(j.value("version", 0) == 1, name + ": unsupported version");
  NormStats s;
  try {
    const std::string mode = j.at("mode");
    check(mode == "grouped" || mode == "per_dimension", name + ": unknown mode '" + mode + "'");
    s.mode = mode == "grouped" ? StdMode::Grouped : StdMode::PerDimension;
    s.epsilon = j.at("epsilon");
    s.layout = j.value("layout", "");
    s.mean = j.at("mean").get<std::vector<float>>();
    s.std = j.at("std").get<std::vector<float>>();
    const int dims = j.at("dims");
    check(s.dims() == dims && static_cast<int>(s.std.size()) == dims,
          name + ": mean/std length differs from dims " + std::to_string(dims));
  } catch (const nlohmann::json::exception& e) {
    fail(name + ": " + e.what());
  }
  for (float v : s.std) check(v > 0 && std::isfinite(v), name + ": std values must be positive");
  for (float v : s.mean) check(std::isfinite(v), name + ": mean values must be finite");
  return s;
}

}  // namespace casg::motion
