#include "train/plot.hpp"

#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/error.hpp"
#include "io/atomic_file.hpp"

namespace casg::train {

namespace fs = std::filesystem;

namespace {

// A field of a log line that, when present, must have the type the trainer writes (a number, or
// null where a diverged value was not finite): a value of another type means the file is not a
// casg log (or was edited), so it is named, not skipped.
void check_field(const nlohmann::json& j, const char* field, bool number,
                 const std::string& where) {
  if (!j.contains(field)) return;
  const bool ok = number ? j[field].is_number() || j[field].is_null() : j[field].is_string();
  check(ok, where + ": \"" + field + "\" is " + j[field].type_name() + ", expected " +
                (number ? "a number" : "a string"));
}

}  // namespace

std::map<std::string, std::map<std::string, Series>> read_log(const fs::path& log,
                                                              const std::string& key) {
  std::istringstream in(io::read_file(log));
  std::map<std::string, std::map<std::string, Series>> out;
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty()) continue;
    const std::string where = log.string() + ":" + std::to_string(n);
    nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_discarded()) {
      // A run killed mid-write tears only its last line; a bad line before it is damage.
      check(in.peek() == std::char_traits<char>::eof(), where + ": not a JSON line");
      continue;
    }
    check(j.is_object(), where + ": not a JSON object");
    check_field(j, key.c_str(), true, where);
    check_field(j, "iter", true, where);
    check_field(j, "stage", false, where);
    check_field(j, "split", false, where);
    if (!j.contains(key) || j[key].is_null()) continue;
    Series& s = out[j.value("stage", "train")][j.value("split", "train")];
    s.x.push_back(j.contains("iter") && j["iter"].is_number() ? j["iter"].get<double>() : 0.0);
    s.y.push_back(j[key].get<double>());
  }
  check(!out.empty(), log.string() + ": no '" + key + "' values in the log");
  return out;
}

namespace {

std::string fmt(double v) {
  char b[32];
  if (v != 0 && (std::abs(v) < 1e-2 || std::abs(v) >= 1e4))
    std::snprintf(b, sizeof b, "%.1E", v);
  else
    std::snprintf(b, sizeof b, "%.3G", v);
  return b;
}

}  // namespace

motion::Image plot_log(const fs::path& log, int width, int height) {
  const auto data = read_log(log);
  const int panels = int(data.size());
  motion::Image img(width * panels, height, {255, 255, 255});
  int p = 0;
  for (const auto& [stage, splits] : data) {
    motion::Image pane(width, height, {255, 255, 255});
    const int L = 70, R = 16, T = 26, B = 34;
    double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
    for (const auto& [split, s] : splits)
      for (size_t i = 0; i < s.x.size(); ++i) {
        if (!std::isfinite(s.y[i])) continue;
        x0 = std::min(x0, s.x[i]), x1 = std::max(x1, s.x[i]);
        y0 = std::min(y0, s.y[i]), y1 = std::max(y1, s.y[i]);
      }
    if (x1 <= x0) x1 = x0 + 1;
    const bool logy = y0 > 0 && y1 / y0 > 20;
    auto fy = [&](double v) { return logy ? std::log10(v) : v; };
    double ly0 = fy(y0), ly1 = fy(y1);
    if (ly1 <= ly0) ly1 = ly0 + 1e-6 + std::abs(ly0) * 0.1;
    const double pad = (ly1 - ly0) * 0.05;
    ly0 -= pad, ly1 += pad;
    auto X = [&](double v) { return float(L + (v - x0) / (x1 - x0) * (width - L - R)); };
    auto Y = [&](double v) {
      return float(height - B - (fy(v) - ly0) / (ly1 - ly0) * (height - T - B));
    };
    const motion::Rgb axis{60, 60, 60}, grid{225, 225, 225};
    for (int k = 0; k <= 4; ++k) {
      const double lv = ly0 + (ly1 - ly0) * k / 4.0, v = logy ? std::pow(10.0, lv) : lv;
      const float y = Y(v);
      pane.segment(float(L), y, float(width - R), y, 0.5f, grid);
      // Labels measured: y right-aligned to the axis, x centred on the tick, both kept inside.
      const std::string yl = fmt(v), xl = fmt(std::round(x0 + (x1 - x0) * k / 4.0));
      pane.text(std::max(0, L - 4 - motion::Image::text_width(yl)), int(y) - 7, yl, axis, 2);
      const int xw = motion::Image::text_width(xl);
      pane.text(std::clamp(int(X(x0 + (x1 - x0) * k / 4.0)) - xw / 2, 0, width - xw),
                height - B + 8, xl, axis, 2);
    }
    pane.segment(float(L), float(T), float(L), float(height - B), 0.8f, axis);
    pane.segment(float(L), float(height - B), float(width - R), float(height - B), 0.8f, axis);
    std::string title = stage == "sem"   ? "STAGE 1 SEM"
                        : stage == "gen" ? "STAGE 2 GENERATOR"
                                         : stage;
    for (char& c : title) c = char(std::toupper(static_cast<unsigned char>(c)));
    pane.text(L, 6, title + (logy ? " - LOG LOSS" : " - LOSS"), axis, 2);
    // Legend right-aligned inside the pane: per entry an 18-px line, 4 px, the name, 12 px.
    auto name_of = [](const std::string& split) {
      return std::string(split == "val" ? "VALIDATION" : "TRAIN");
    };
    int legend = width - R + 12;
    for (const auto& kv : splits) legend -= 22 + motion::Image::text_width(name_of(kv.first)) + 12;
    for (const auto& [split, s] : splits) {
      const bool val = split == "val";
      const motion::Rgb c = val ? motion::Rgb{220, 90, 20} : motion::Rgb{70, 120, 200};
      for (size_t i = 1; i < s.x.size(); ++i)
        if (std::isfinite(s.y[i]) && std::isfinite(s.y[i - 1]))
          pane.segment(X(s.x[i - 1]), Y(s.y[i - 1]), X(s.x[i]), Y(s.y[i]), val ? 1.4f : 0.6f, c,
                       val ? 1.0f : 0.7f);
      if (val)
        for (size_t i = 0; i < s.x.size(); ++i)
          if (std::isfinite(s.y[i])) pane.disk(X(s.x[i]), Y(s.y[i]), 2.5f, c);
      pane.segment(float(legend), 14.0f, float(legend + 18), 14.0f, 1.5f, c);
      legend += 22 + pane.text(legend + 22, 8, name_of(split), axis, 2) + 12;
    }
    img.paste(pane, p * width, 0);
    ++p;
  }
  return img;
}

void write_png(const fs::path& path, const motion::Image& img) {
  const int w = img.width(), h = img.height();
  // PNG requires both sides of at least one pixel: a 0 x 300 file is written by no one's rule.
  check(w > 0 && h > 0, path.string() + ": a " + std::to_string(w) + " x " + std::to_string(h) +
                            " image is not a PNG (each side needs at least one pixel)");
  std::string raw;
  raw.reserve(size_t(h) * (size_t(w) * 3 + 1));
  const auto& px = img.pixels();
  for (int y = 0; y < h; ++y) {
    raw.push_back('\0');
    raw.append(reinterpret_cast<const char*>(px.data()) + size_t(y) * w * 3, size_t(w) * 3);
  }
  uLongf zn = compressBound(uLong(raw.size()));
  std::string z(zn, '\0');
  check(compress2(reinterpret_cast<Bytef*>(z.data()), &zn,
                  reinterpret_cast<const Bytef*>(raw.data()), uLong(raw.size()), 9) == Z_OK,
        path.string() + ": PNG compression failed");
  z.resize(zn);
  std::string out = "\x89PNG\r\n\x1a\n";
  auto be32 = [](std::string& s, uint32_t v) {
    for (int i = 3; i >= 0; --i) s.push_back(char((v >> (8 * i)) & 0xff));
  };
  auto chunk = [&](const char* type, const std::string& data) {
    be32(out, uint32_t(data.size()));
    std::string td = std::string(type, 4) + data;
    out += td;
    be32(out, uint32_t(crc32(0, reinterpret_cast<const Bytef*>(td.data()), uInt(td.size()))));
  };
  std::string ihdr;
  be32(ihdr, uint32_t(w));
  be32(ihdr, uint32_t(h));
  ihdr += std::string("\x08\x02\x00\x00\x00", 5);  // 8-bit RGB, deflate, no filter, no interlace
  chunk("IHDR", ihdr);
  chunk("IDAT", z);
  chunk("IEND", "");
  io::write_file_atomic(path, out);
}

}  // namespace casg::train
