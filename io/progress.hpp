#pragma once
// The one progress reporter of the long commands (data prepare, train, generate, eval). On a
// terminal: a single bar redrawn in place with count/total, rate, ETA and the caller's detail.
// In a log (stderr not a TTY): the same facts as plain lines, the first update, then one per
// interval, then the last, so a redirected stderr is neither a wall of carriage returns nor a
// line per step.
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>

namespace casg::io {

// Where the reporter writes, and whether that is a terminal (tests give a fake one).
struct ProgressSink {
  bool terminal = false;
  std::function<void(std::string_view)> write;
  static ProgressSink standard_error();  // stderr, terminal = isatty(stderr)
};

struct ProgressOptions {
  std::string label;        // "generate", "train gen", ...
  int64_t total = 0;        // 0: unknown (audio from a pipe): no bar, no ETA
  int64_t first = 0;        // the count this run starts at (a resumed run): rate from what it does
  std::string unit = "it";  // what is counted: "it", "frames", "takes", "clips"
  double time_limit_s = 0;  // > 0: the run also ends by the clock (train --minutes)
  double line_interval_s = 10;     // a log's lines, at most one per this many seconds
  double redraw_interval_s = 0.1;  // a terminal's redraws
};

class Progress {
 public:
  using Clock = std::function<double()>;  // seconds, monotonic; default: steady_clock
  explicit Progress(ProgressOptions options, ProgressSink sink = ProgressSink::standard_error(),
                    Clock now = {});
  ~Progress();  // a bar left drawn gets its newline
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  // `done` units so far; `detail` is the caller's own figures ("loss 0.12", "RTF 0.31").
  void update(int64_t done, const std::string& detail = "");
  // A line of its own (a resumed run, a skipped file), kept apart from the bar.
  void message(const std::string& line);
  // The final state, always written, with a newline; later calls write nothing.
  void finish(int64_t done, const std::string& detail = "");

  // One state as text: "label [####....] 12/100 frames, 3.4 frames/s, ETA 00:26, detail";
  // the bar only when `bar`, fraction and ETA only with a total or a time limit.
  std::string format(int64_t done, double elapsed_s, const std::string& detail, bool bar) const;

 private:
  void draw(int64_t done, const std::string& detail, bool last);

  ProgressOptions o_;
  ProgressSink sink_;
  Clock now_;
  double start_ = 0, last_write_ = 0;
  bool written_ = false, drawn_ = false, finished_ = false;
};

// "mm:ss", or "h:mm:ss" from an hour; "--:--" when unknown.
std::string clock_text(double seconds);

}  // namespace casg::io
