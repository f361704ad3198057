#pragma once
// Raw RGB frames piped into Debian's ffmpeg, which encodes .mp4 (H.264, with the audio muxed
// in when given), .gif (palette per clip) or a single .png. ffmpeg writes a temporary file
// that is renamed over the target only when it exits cleanly: output appears whole or not
// at all.
#include <sys/types.h>
#include <filesystem>
#include <string>

#include "motion/image.hpp"

namespace casg::motion {

class VideoWriter {
 public:
  // Format from out's extension (.mp4 .gif .png). audio: a file to mux in (mp4 only), or "".
  VideoWriter(std::filesystem::path out, int width, int height, double fps,
              const std::string& audio = "");
  ~VideoWriter();  // kills ffmpeg and removes the temp file unless finish() succeeded
  VideoWriter(const VideoWriter&) = delete;
  VideoWriter& operator=(const VideoWriter&) = delete;

  void write(const Image& frame);
  void finish();

 private:
  std::filesystem::path out_, temp_;
  int width_, height_;
  int fd_ = -1;
  pid_t pid_ = -1;
  bool done_ = false;
  int slot_ = -1;  // io/temp_cleanup.hpp: the temp file goes if a signal ends the process
};

}  // namespace casg::motion
