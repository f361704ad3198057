#include <cmath>
#include <cstdio>

#include "core/error.hpp"
#include "io/atomic_file.hpp"
#include "io/transcript.hpp"

namespace casg::io {

namespace {

std::string time_text(double t) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", t);
  return b;
}

// Praat doubles a quote inside a string.
std::string praat_quoted(const std::string& s) {
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

}  // namespace

std::string format_textgrid(const std::vector<Word>& words, double duration,
                            const std::string& name) {
  check(std::isfinite(duration) && duration > 0,
        name + ": a TextGrid needs a positive duration, not " + time_text(duration));
  struct Interval {
    double a, b;
    std::string text;
  };
  std::vector<Interval> items;
  double last = 0;
  for (size_t i = 0; i < words.size(); ++i) {
    const Word& w = words[i];
    check(std::isfinite(w.start) && std::isfinite(w.end) && w.start >= last && w.end > w.start &&
              w.end <= duration,
          [&] {
            return name + ": word " + std::to_string(i) + " '" + w.text + "' at [" +
                   time_text(w.start) + ", " + time_text(w.end) +
                   "] s is untimed, out of order, empty or beyond the audio's " +
                   time_text(duration) + " s";
          });
    if (w.start > last) items.push_back({last, w.start, ""});
    items.push_back({w.start, w.end, w.text});
    last = w.end;
  }
  if (last < duration) items.push_back({last, duration, ""});
  std::string out = "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\nxmin = 0\nxmax = " +
                    time_text(duration) +
                    "\ntiers? <exists>\nsize = 1\nitem []:\n    item [1]:\n"
                    "        class = \"IntervalTier\"\n        name = \"words\"\n"
                    "        xmin = 0\n        xmax = " +
                    time_text(duration) +
                    "\n        intervals: size = " + std::to_string(items.size()) + "\n";
  for (size_t i = 0; i < items.size(); ++i)
    out += "        intervals [" + std::to_string(i + 1) +
           "]:\n            xmin = " + time_text(items[i].a) +
           "\n            xmax = " + time_text(items[i].b) +
           "\n            text = " + praat_quoted(items[i].text) + "\n";
  return out;
}

void write_textgrid(const std::filesystem::path& path, const std::vector<Word>& words,
                    double duration) {
  write_file_atomic(path, format_textgrid(words, duration, path.string()));
}

}  // namespace casg::io
