#include "motion/video_writer.hpp"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>
#include <cerrno>
#include <csignal>

#include <vector>

#include "core/error.hpp"
#include "io/atomic_file.hpp"
#include "io/run_files.hpp"
#include "io/temp_cleanup.hpp"

extern char** environ;

namespace casg::motion {

VideoWriter::VideoWriter(std::filesystem::path out, int width, int height, double fps,
                         const std::string& audio)
    : out_(std::move(out)), width_(width), height_(height) {
  const std::string ext = out_.extension().string();
  const std::string name = out_.string();
  check(ext == ".mp4" || ext == ".gif" || ext == ".png",
        name + ": output must end in .mp4, .gif or .png");
  check(audio.empty() || ext == ".mp4", name + ": audio can only be muxed into an .mp4");
  check(audio.empty() || std::filesystem::exists(audio), audio + ": cannot open");
  check(ext != ".mp4" || (width % 2 == 0 && height % 2 == 0),
        name + ": .mp4 needs an even width and height");
  io::check_output_file(out_);  // what io::AtomicFile checks for every other output
  temp_ = name + ".tmp." + std::to_string(::getpid());
  const std::string size = std::to_string(width) + "x" + std::to_string(height);
  std::vector<std::string> args = {"ffmpeg",
                                   "-nostdin",
                                   "-v",
                                   "error",
                                   "-y",
                                   "-f",
                                   "rawvideo",
                                   "-pix_fmt",
                                   "rgb24",
                                   "-s",
                                   size,
                                   "-r",
                                   std::to_string(fps),
                                   "-i",
                                   "pipe:0"};
  if (!audio.empty()) args.insert(args.end(), {"-i", audio});
  if (ext == ".mp4") {
    args.insert(args.end(),
                {"-c:v", "libx264", "-preset", "veryfast", "-crf", "20", "-pix_fmt", "yuv420p"});
    if (!audio.empty()) args.insert(args.end(), {"-c:a", "aac", "-b:a", "128k", "-shortest"});
    args.insert(args.end(), {"-movflags", "+faststart", "-f", "mp4"});
  } else if (ext == ".gif") {
    args.insert(args.end(), {"-vf", "split[a][b];[a]palettegen=stats_mode=diff[p];[b][p]paletteuse",
                             "-f", "gif"});
  } else {
    args.insert(args.end(), {"-frames:v", "1", "-c:v", "png", "-f", "image2"});
  }
  args.push_back(temp_.string());

  int fds[2];
  check(::pipe(fds) == 0, name + ": cannot create a pipe to ffmpeg");
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, fds[0], 0);
  posix_spawn_file_actions_addclose(&actions, fds[1]);
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const int rc = posix_spawnp(&pid_, "ffmpeg", &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(fds[0]);
  if (rc != 0) {
    ::close(fds[1]);
    pid_ = -1;
    fail(name + ": cannot run ffmpeg (is it installed? apt-get install ffmpeg)");
  }
  fd_ = fds[1];
  slot_ = io::register_temp(temp_);
  std::signal(SIGPIPE, SIG_IGN);  // an ffmpeg that dies shows up as a failed write, not a kill
}

void VideoWriter::write(const Image& frame) {
  check(frame.width() == width_ && frame.height() == height_,
        out_.string() + ": frame size changed");
  const auto& px = frame.pixels();
  size_t done = 0;
  while (done < px.size()) {
    const ssize_t n = ::write(fd_, px.data() + done, px.size() - done);
    if (n < 0 && errno == EINTR) continue;
    check(n > 0, out_.string() + ": ffmpeg stopped reading frames (see its message above)");
    done += static_cast<size_t>(n);
  }
}

void VideoWriter::finish() {
  ::close(fd_);
  fd_ = -1;
  int status = 0;
  ::waitpid(pid_, &status, 0);
  pid_ = -1;
  check(WIFEXITED(status) && WEXITSTATUS(status) == 0, out_.string() + ": ffmpeg failed");
  std::error_code ec;
  io::sync_file(temp_);
  std::filesystem::rename(temp_, out_, ec);
  check(!ec, out_.string() + ": cannot rename temp file: " + ec.message());
  io::sync_directory(std::filesystem::absolute(out_).parent_path());
  io::unregister_temp(slot_);
  slot_ = -1;
  done_ = true;
}

VideoWriter::~VideoWriter() {
  if (fd_ >= 0) ::close(fd_);
  if (pid_ > 0) {
    ::kill(pid_, SIGTERM);
    int status;
    ::waitpid(pid_, &status, 0);
  }
  if (!done_) {
    std::error_code ec;
    std::filesystem::remove(temp_, ec);
  }
  io::unregister_temp(slot_);
}

}  // namespace casg::motion
