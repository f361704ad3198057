#include "io/temp_cleanup.hpp"

#include <fcntl.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstring>
#include <mutex>

namespace casg::io {

namespace {

// Fixed storage: the handler may only touch memory that is never reallocated, and only call
// async-signal-safe functions (unlink, openat, the getdents64 system call, sigaction, raise):
// opendir and std::filesystem allocate, so a directory is walked with raw calls.
constexpr int kSlots = 64;
constexpr size_t kPathBytes = 4096;
constexpr int kMaxDepth = 16;
char g_paths[kSlots][kPathBytes];
std::atomic<bool> g_live[kSlots];
std::atomic<bool> g_is_dir[kSlots];

struct LinuxDirent64 {
  ino64_t d_ino;
  off64_t d_off;
  unsigned short d_reclen;
  unsigned char d_type;
  char d_name[];
};

// Removes `name` below `parent`, a directory with everything in it; true when it is gone.
// Entries are re-read from the start after each pass, so the walk never depends on a position
// in a directory that changed, and a pass that removes nothing ends it (an entry that cannot be
// removed must not loop the handler forever). d_type is not trusted: unlinkat tells.
bool remove_tree(int parent, const char* name, int depth) {
  if (::unlinkat(parent, name, 0) == 0) return true;
  if (depth >= kMaxDepth) return false;
  const int fd = ::openat(parent, name, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
  if (fd < 0) return false;
  alignas(8) char buf[2048];
  for (bool progress = true; progress;) {
    progress = false;
    ::lseek(fd, 0, SEEK_SET);
    const long n = ::syscall(SYS_getdents64, fd, buf, sizeof buf);
    for (long off = 0; off < n;) {
      const auto* e = reinterpret_cast<const LinuxDirent64*>(buf + off);
      off += e->d_reclen;
      const char* d = e->d_name;
      if (d[0] == '.' && (d[1] == '\0' || (d[1] == '.' && d[2] == '\0'))) continue;
      if (remove_tree(fd, d, depth + 1)) progress = true;
    }
  }
  ::close(fd);
  return ::unlinkat(parent, name, AT_REMOVEDIR) == 0;
}

void on_signal(int sig) {
  for (int i = 0; i < kSlots; ++i) {
    if (!g_live[i].load()) continue;
    if (g_is_dir[i].load())
      remove_tree(AT_FDCWD, g_paths[i], 0);
    else
      ::unlink(g_paths[i]);
  }
  struct sigaction dfl {};
  dfl.sa_handler = SIG_DFL;
  ::sigaction(sig, &dfl, nullptr);
  ::raise(sig);
}

void install_once() {
  static std::once_flag once;
  std::call_once(once, [] {
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
      struct sigaction old {};
      if (::sigaction(sig, nullptr, &old) != 0 || old.sa_handler != SIG_DFL) continue;
      struct sigaction sa {};
      sa.sa_handler = on_signal;
      sigemptyset(&sa.sa_mask);
      ::sigaction(sig, &sa, nullptr);
    }
  });
}

std::mutex g_claim;  // between threads registering; the handler itself takes no lock

}  // namespace

int register_temp(const std::filesystem::path& path, bool directory) {
  const std::string p = std::filesystem::absolute(path).string();
  if (p.size() >= kPathBytes) return -1;
  install_once();
  std::lock_guard<std::mutex> lock(g_claim);
  for (int i = 0; i < kSlots; ++i) {
    if (g_live[i].load()) continue;
    std::memcpy(g_paths[i], p.c_str(), p.size() + 1);
    g_is_dir[i].store(directory);
    g_live[i].store(true);
    return i;
  }
  return -1;
}

void unregister_temp(int slot) {
  if (slot >= 0 && slot < kSlots) g_live[slot].store(false);
}

}  // namespace casg::io
