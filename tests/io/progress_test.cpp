// The progress reporter's text, and its two behaviours: a bar redrawn in place on a terminal,
// plain lines at an interval in a log. A fake sink and clock stand in for stderr and time.
#include "io/progress.hpp"

#include <gtest/gtest.h>
#include <pty.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

using namespace casg::io;

namespace {

struct Fake {
  std::string text;
  double t = 100;
  ProgressSink sink(bool terminal) {
    return {terminal, [this](std::string_view s) { text += s; }};
  }
  Progress::Clock clock() {
    return [this] { return t; };
  }
};

ProgressOptions frames(int64_t total) {
  ProgressOptions o;
  o.label = "generate";
  o.total = total;
  o.unit = "frames";
  return o;
}

TEST(Progress, FormatsCountRateAndEta) {
  Fake f;
  Progress p(frames(100), f.sink(false), f.clock());
  EXPECT_EQ(p.format(25, 5.0, "RTF 0.2", true),
            "generate [######..................] 25/100 frames, 5.00 frames/s, ETA 00:15, RTF 0.2");
  EXPECT_EQ(p.format(25, 5.0, "", false), "generate 25/100 frames, 5.00 frames/s, ETA 00:15");
  // No total (a pipe): no bar, no ETA.
  Progress open(frames(0), f.sink(true), f.clock());
  EXPECT_EQ(open.format(300, 2.0, "", true), "generate 300 frames, 150 frames/s");
  EXPECT_EQ(clock_text(3725), "1:02:05");
  EXPECT_EQ(clock_text(NAN), "--:--");
}

TEST(Progress, ResumedRunsAndTimeLimitsCountTheirOwnWork) {
  Fake f;
  ProgressOptions o;
  o.label = "train gen";
  o.total = 1000;
  o.first = 900;  // resumed at 900: 50 done in 10 s is 5 it/s, 10 s left
  Progress p(o, f.sink(false), f.clock());
  EXPECT_EQ(p.format(950, 10.0, "", false), "train gen 950/1000 it, 5.00 it/s, ETA 00:10");
  o.first = 0;
  o.total = 0;
  o.time_limit_s = 60;  // train --minutes 1: the clock says when it ends
  Progress q(o, f.sink(true), f.clock());
  EXPECT_EQ(q.format(30, 15.0, "", true),
            "train gen [######..................] 30 it, 2.00 it/s, ETA 00:45");
}

TEST(Progress, TerminalRedrawsOneLine) {
  Fake f;
  {
    Progress p(frames(10), f.sink(true), f.clock());
    for (int i = 1; i <= 10; ++i) {
      f.t += 0.5;
      p.update(i);
    }
    p.finish(10, "done");
  }
  EXPECT_EQ(f.text.find('\n'), f.text.size() - 1) << f.text;  // one line, ended once
  EXPECT_EQ(std::count(f.text.begin(), f.text.end(), '\r'), 11) << f.text;
  EXPECT_NE(f.text.find("\r"
                        "generate [########################] 10/10 frames, 2.00 frames/s, ETA "
                        "00:00, done\x1b[K\n"),
            std::string::npos)
      << f.text;
}

TEST(Progress, TerminalMessagesClearTheBarFirst) {
  Fake f;
  Progress p(frames(10), f.sink(true), f.clock());
  p.update(1);
  p.message("data: a.bvh: 10 frames");
  EXPECT_NE(f.text.find("\r\x1b[Kdata: a.bvh: 10 frames\n"), std::string::npos) << f.text;
}

TEST(Progress, LogGetsPlainLinesAtTheInterval) {
  Fake f;
  ProgressOptions o = frames(100);
  o.line_interval_s = 10;
  {
    Progress p(o, f.sink(false), f.clock());
    for (int i = 1; i <= 100; ++i) {  // 1 s per frame: the first, then every 10 s, then the last
      f.t += 1;
      p.update(i);
    }
    p.finish(100);
  }
  EXPECT_EQ(f.text.find('\r'), std::string::npos) << f.text;
  EXPECT_EQ(f.text.find("\x1b"), std::string::npos) << f.text;
  EXPECT_EQ(std::count(f.text.begin(), f.text.end(), '\n'), 11) << f.text;
  EXPECT_EQ(f.text.rfind("generate 1/100 frames, 1.00 frames/s, ETA 01:39\n", 0), 0u) << f.text;
  EXPECT_NE(f.text.find("generate 100/100 frames, 1.00 frames/s, ETA 00:00\n"), std::string::npos)
      << f.text;
}

// stderr swapped for a pseudo-terminal, then for a pipe: the sink sees which, and writes there.
TEST(Progress, StderrSinkChoosesByWhetherItIsATerminal) {
  const int saved = dup(STDERR_FILENO);
  ASSERT_GE(saved, 0);
  auto with_stderr_on = [&](int fd, int read_end) {
    std::fflush(stderr);
    dup2(fd, STDERR_FILENO);
    const ProgressSink sink = ProgressSink::standard_error();
    sink.write("xyz");
    std::fflush(stderr);
    dup2(saved, STDERR_FILENO);
    char got[16] = {};
    EXPECT_EQ(read(read_end, got, 3), 3);
    EXPECT_STREQ(got, "xyz");
    return sink.terminal;
  };
  int master = -1, slave = -1;
  ASSERT_EQ(openpty(&master, &slave, nullptr, nullptr, nullptr), 0);
  EXPECT_TRUE(with_stderr_on(slave, master));
  close(slave);
  close(master);
  int p[2];
  ASSERT_EQ(pipe(p), 0);
  EXPECT_FALSE(with_stderr_on(p[1], p[0]));
  close(p[0]);
  close(p[1]);
  close(saved);
}

}  // namespace
