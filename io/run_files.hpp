#pragma once
// The policy for every output file (io::AtomicFile applies it, so every writer does): casg
// writes a regular file or a new path, never over a directory, a device or a pipe, and never
// over a user's input of this run. Commands declare their inputs (the paths given on the
// command line and in --list files) and check their outputs before the work starts rather
// than when they write them. The files of a model or cache that a run updates in place are
// not inputs in this sense.
#include <filesystem>
#include <vector>

namespace casg::io {

// Records `path` as an input of this process (thread-safe; "-" and empty paths are ignored).
void declare_input(const std::filesystem::path& path);

// Fails (one line naming `path`) unless `path` may be written: missing or a regular file (a
// symlink is judged by what it points to), not a declared input, in an existing directory.
void check_output_file(const std::filesystem::path& path);

// A command's user-given paths, before its work: every input declared, then every output
// checked (empty paths and "-" skipped), so a bad --out fails now rather than after the work.
void check_run_files(const std::vector<std::filesystem::path>& inputs,
                     const std::vector<std::filesystem::path>& outputs);

}  // namespace casg::io
