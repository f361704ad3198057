// Issue 31, runtime part: a long stream's memory, and the CPU thread pool when its size is absurd
// or its threads cannot be created. The cases run the built binary as a user would.
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <string>
#include <tuple>

#include "kernels/parallel.hpp"
#include "tests/cli/hostile.hpp"

namespace casg::test {
namespace {

// AddressSanitizer keeps freed memory in quarantine (its RSS grows with every allocation until
// the quarantine is full) and reserves terabytes of address space (no run fits under ulimit -v):
// what these cases measure is the Release build's.
#if defined(__SANITIZE_ADDRESS__)
constexpr bool kSanitized = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif
#else
constexpr bool kSanitized = false;
#endif

struct Measured {
  int status = -1;    // the shell's exit status (-1: killed by a signal)
  long peak_kb = -1;  // the largest resident set of the shell and every process it waited for
};

// `command` under sh -c, as a child of this process alone, so that wait4 reports its peak
// resident set (and its pipeline's) and not that of other children this test process ran.
Measured measure(const std::string& command) {
  const pid_t pid = fork();
  if (pid == 0) {
    execl("/bin/sh", "sh", "-c", command.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  Measured m;
  int status = 0;
  rusage ru{};
  if (pid < 0 || wait4(pid, &status, 0, &ru) != pid) return m;
  m.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  m.peak_kb = ru.ru_maxrss;
  return m;
}

// A 16 kHz mono 16-bit WAV header whose sizes are 0xFFFFFFFF: a live stream of unknown length.
void write_stream_header(const std::string& path) {
  auto u32 = [](uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); };
  auto u16 = [](uint16_t v) { return std::string(reinterpret_cast<const char*>(&v), 2); };
  std::ofstream(path, std::ios::binary)
      << "RIFF" << u32(0xFFFFFFFF) << "WAVE"
      << "fmt " << u32(16) << u16(1) << u16(1) << u32(16000) << u32(32000) << u16(2) << u16(16)
      << "data" << u32(0xFFFFFFFF);
}

class HostileRuntime : public HostileCli {
 protected:
  // `seconds` of silence piped into generate --stream: its peak resident set in KB.
  static long stream_peak_kb(const std::string& device, int seconds) {
    const std::string header = path("stream_header.wav");
    write_stream_header(header);
    const Measured m =
        measure("(cat " + header + "; head -c " + std::to_string(seconds * 32000) +
                " /dev/zero) | timeout 300 " + CASG_BINARY + " generate -m " + model() +
                " --stream -f - -o " + path("stream.bvh") + " --device " + device + " 2>/dev/null");
    EXPECT_EQ(m.status, 0) << device << ", " << seconds << " s";
    return m.peak_kb;
  }
};

// Before, a stream held every frame it had made (about 30 KB a frame on this model): 2 minutes
// of speech took over 80 MB more than 30 s. Now what a stream keeps is what its next frames
// need (measured: under 1 MB more). The bound, 8 MB, leaves room for the allocator's noise; on
// lavapipe the lengths are shorter (its frames are slower, and validated here) and the old
// growth would still be over 25 MB.
TEST_F(HostileRuntime, StreamMemoryDoesNotGrowWithItsLength) {
  if (kSanitized) GTEST_SKIP() << "resident memory under AddressSanitizer is its quarantine's";
  constexpr long kBoundKb = 8 * 1024;
  for (const auto& [device, short_s, long_s] :
       {std::tuple<std::string, int, int>{"cpu", 30, 120}, {"vulkan", 10, 40}}) {
    const long short_kb = stream_peak_kb(device, short_s), long_kb = stream_peak_kb(device, long_s);
    std::printf("stream on %s: %d s peaked at %ld KB, %d s at %ld KB\n", device.c_str(), short_s,
                short_kb, long_s, long_kb);
    ASSERT_GT(short_kb, 0);
    EXPECT_LT(long_kb - short_kb, kBoundKb) << device;
  }
}

// A thread count no machine runs well is refused by its setting's name, before any work (the
// CPU backend, where the pool starts).
TEST_F(HostileRuntime, AbsurdThreadCountsAreRefused) {
  std::filesystem::remove(path("mel.npy"));
  const std::string mel = "features mel --device cpu -f " + kSpeechWav + " -o " + path("mel.npy");
  const std::string most = std::to_string(max_cpu_threads());
  CliRun r = run_casg(mel + " -t 100000");
  EXPECT_TRUE(refused(r, "--threads: must be in [1, " + most + "]"));
  r = run_casg(mel, "CASG_THREADS=100000");
  EXPECT_TRUE(refused(r, "CASG_THREADS=100000: expected a whole number from 1 to " + most));
  EXPECT_FALSE(std::filesystem::exists(path("mel.npy")));
}

// With 1 GB stacks under a 2 GB address-space limit, no more than one helper thread can start:
// the pool used to wait forever for the others (0 % CPU); now the command fails at once,
// naming the setting and the count. `timeout` turns a hang back into a failure here.
TEST_F(HostileRuntime, ThreadsThatCannotStartAreAnErrorNotAHang) {
  if (kSanitized) GTEST_SKIP() << "AddressSanitizer cannot run under ulimit -v";
  std::filesystem::remove(path("mel.npy"));
  const std::string n = std::to_string(max_cpu_threads());
  const std::string limits = "ulimit -s 1000000 2>/dev/null || exit 77; ulimit -v 2000000; ";
  const std::string mel = "features mel --device cpu -f " + kSpeechWav + " -o " + path("mel.npy");
  const std::string gen =
      "generate --device cpu -m " + model() + " -f " + kSpeechWav + " -o " + path("gen.bvh");
  for (const auto& [args, env, needle] :
       {std::tuple<std::string, std::string, std::string>{mel + " -t " + n, "", "--threads " + n},
        {gen + " --threads " + n, "", "--threads " + n},
        {mel, "CASG_THREADS=" + n + " ", "CASG_THREADS=" + n}}) {
    const CliRun r =
        run_command("sh -c '" + limits + env + "exec timeout 60 " + CASG_BINARY + " " + args + "'");
    if (r.status == 77) GTEST_SKIP() << "the stack limit cannot be raised here";
    ASSERT_NE(r.status, 124) << "hung: " << args;
    EXPECT_TRUE(refused(r, needle + ": cannot start " + n + " threads")) << args;
  }
  EXPECT_FALSE(std::filesystem::exists(path("mel.npy")));
  EXPECT_FALSE(std::filesystem::exists(path("gen.bvh")));
}

}  // namespace
}  // namespace casg::test
