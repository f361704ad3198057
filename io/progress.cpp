#include "io/progress.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

namespace casg::io {

ProgressSink ProgressSink::standard_error() {
  return {isatty(STDERR_FILENO) != 0, [](std::string_view s) {
            std::fwrite(s.data(), 1, s.size(), stderr);
            std::fflush(stderr);
          }};
}

std::string clock_text(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "--:--";
  const long t = long(seconds + 0.5);
  char b[32];
  if (t >= 3600)
    std::snprintf(b, sizeof b, "%ld:%02ld:%02ld", t / 3600, t / 60 % 60, t % 60);
  else
    std::snprintf(b, sizeof b, "%02ld:%02ld", t / 60, t % 60);
  return b;
}

Progress::Progress(ProgressOptions options, ProgressSink sink, Clock now)
    : o_(std::move(options)), sink_(std::move(sink)), now_(std::move(now)) {
  if (!now_)
    now_ = [] {
      return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
          .count();
    };
  start_ = now_();
}

Progress::~Progress() {
  if (drawn_) sink_.write("\n");
}

std::string Progress::format(int64_t done, double elapsed, const std::string& detail,
                             bool bar) const {
  const double rate = elapsed > 0 ? double(done - o_.first) / elapsed : 0;
  // Fraction and time left by the count, or by the clock when the run ends by time sooner.
  double fraction = -1, left = NAN;
  if (o_.total > 0) {
    fraction = double(done) / double(o_.total);
    if (rate > 0) left = double(o_.total - done) / rate;
  }
  if (o_.time_limit_s > 0) {
    fraction = std::max(fraction, elapsed / o_.time_limit_s);
    const double by_clock = o_.time_limit_s - elapsed;
    left = std::isfinite(left) ? std::min(left, by_clock) : by_clock;
  }
  std::string s = o_.label;
  if (bar && fraction >= 0) {
    const int width = 24, fill = int(std::clamp(fraction, 0.0, 1.0) * width);
    s += " [" + std::string(size_t(fill), '#') + std::string(size_t(width - fill), '.') + "]";
  }
  char b[160];
  if (o_.total > 0)
    std::snprintf(b, sizeof b, " %lld/%lld %s", (long long)done, (long long)o_.total,
                  o_.unit.c_str());
  else
    std::snprintf(b, sizeof b, " %lld %s", (long long)done, o_.unit.c_str());
  s += b;
  std::snprintf(b, sizeof b, rate >= 10 ? ", %.0f %s/s" : ", %.2f %s/s", rate, o_.unit.c_str());
  s += b;
  if (fraction >= 0) s += ", ETA " + clock_text(left);
  if (!detail.empty()) s += ", " + detail;
  return s;
}

void Progress::update(int64_t done, const std::string& detail) {
  const double t = now_();
  const double interval = sink_.terminal ? o_.redraw_interval_s : o_.line_interval_s;
  if (written_ && t - last_write_ < interval) return;
  draw(done, detail, false);
}

void Progress::message(const std::string& line) {
  // On a terminal the bar is cleared first; the next update redraws it below.
  sink_.write((drawn_ ? "\r\x1b[K" : "") + line + "\n");
  drawn_ = false;
}

void Progress::finish(int64_t done, const std::string& detail) {
  if (finished_) return;
  finished_ = true;
  draw(done, detail, true);
}

void Progress::draw(int64_t done, const std::string& detail, bool last) {
  const double t = now_();
  const std::string text = format(done, t - start_, detail, sink_.terminal);
  if (sink_.terminal) {
    sink_.write("\r" + text + "\x1b[K" + (last ? "\n" : ""));
    drawn_ = !last;
  } else {
    sink_.write(text + "\n");
  }
  written_ = true;
  last_write_ = t;
}

}  // namespace casg::io
