#include "apps/casg/bvh_stream_out.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "core/error.hpp"
#include "motion/kinematics.hpp"

namespace casg::cli {
namespace {

// Room for any count, patched over the spaces at the end (a BVH reader skips the blanks).
constexpr int kCountWidth = 12;

// A regular file opened without O_APPEND: the count can be patched over its placeholder.
bool stdout_seekable() {
  struct stat st {};
  if (fstat(STDOUT_FILENO, &st) != 0 || !S_ISREG(st.st_mode)) return false;
  const int flags = fcntl(STDOUT_FILENO, F_GETFL);
  return flags != -1 && !(flags & O_APPEND);
}

std::string rows_of(const motion::Motion& m) {
  const std::string s = motion::format_bvh(m, 6);
  return s.substr(s.find('\n', s.find("Frame Time:")) + 1);
}

}  // namespace

BvhStreamOut::BvhStreamOut(const std::string& out, const motion::Motion& header,
                           int64_t expected_frames)
    : name_(out == "-" ? "stdout" : out), to_stdout_(out == "-"), expected_(expected_frames) {
  patch_ = !to_stdout_ || stdout_seekable();
  check(patch_ || expected_ >= 0,
        "--out -: stdout is a pipe and the audio's length is unknown (a stream without a declared "
        "size), so the "
        "BVH header's frame count cannot be written before the frames; redirect stdout to a file, "
        "or give audio "
        "whose header declares its length");
  if (!to_stdout_) file_ = std::make_unique<io::AtomicFile>(out);
  motion::Motion empty = header;
  empty.frames = 0;
  empty.values.clear();
  const std::string h = motion::format_bvh(empty, 6);
  const std::string key = "Frames: 0\n";
  const size_t at = h.find(key);
  put(h.substr(0, at) + "Frames: ");
  if (patch_) {
    count_at_ = to_stdout_ ? std::ftell(stdout) : long(file_->stream().tellp());
    put(std::string(kCountWidth, ' '));
  } else {
    put(std::to_string(expected_));
  }
  put("\n" + h.substr(at + key.size()));
}

void BvhStreamOut::put(const std::string& s) {
  if (to_stdout_) {
    check(std::fwrite(s.data(), 1, s.size(), stdout) == s.size() && std::fflush(stdout) == 0,
          "stdout: cannot write the BVH (closed pipe or full disk)");
  } else {
    file_->stream() << s;
    file_->stream().flush();
  }
}

void BvhStreamOut::write(const motion::Motion& chunk) {
  if (chunk.frames == 0) return;
  motion::Motion m = chunk;
  angles_.join(m);
  put(rows_of(m));
  frames_ += m.frames;
}

void BvhStreamOut::finish() {
  if (!patch_) {
    check(frames_ == expected_,
          name_ + ": " + std::to_string(frames_) + " frames made where the header announced " +
              std::to_string(expected_) + " (the audio ended before its declared length)");
    return;
  }
  const std::string count = std::to_string(frames_);
  if (to_stdout_) {
    check(std::fseek(stdout, count_at_, SEEK_SET) == 0 &&
              std::fwrite(count.data(), 1, count.size(), stdout) == count.size() &&
              std::fseek(stdout, 0, SEEK_END) == 0 && std::fflush(stdout) == 0,
          "stdout: cannot write the frame count into the BVH header");
    return;
  }
  auto& os = file_->stream();
  os.seekp(count_at_);
  os << count;
  os.seekp(0, std::ios::end);
  file_->commit();
}

}  // namespace casg::cli
