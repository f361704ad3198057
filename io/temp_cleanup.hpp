#pragma once
// Temp files and directories that a signal must not leave behind: an output being written
// (io::AtomicFile, the video writer, io::OutputDir) registers its temp path; SIGINT, SIGTERM or
// SIGHUP removes every registered path (a directory with everything in it), then ends the
// process as the signal would have. (SIGKILL cannot be caught: its temp stays, named
// <output>.tmp.<pid>.) A handler the program installed itself is left in place.
#include <filesystem>

namespace casg::io {

// A slot for `path`, or -1 when all are taken (the file is then removed only by its owner).
// `directory`: removed with its contents (up to 16 levels deep, as casg's outputs are).
int register_temp(const std::filesystem::path& path, bool directory = false);
void unregister_temp(int slot);  // -1: nothing

}  // namespace casg::io
