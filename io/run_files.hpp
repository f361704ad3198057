#pragma once
// The policy for every output file (io::AtomicFile applies it, so every writer does): casg
// writes a regular file or a new path, never over a directory, a device or a pipe, and never
// over an input of this run. Every file a command reads is an input: the paths given on the
// command line and in --list files, and the files of the folders it loads (a model, a cache, an
// extractor, a WavLM or CLIP folder: their loaders declare them). A file of a casg folder (one
// holding a config.json or index.json whose "format" begins "casg-") is replaced only by a run
// that updates that folder in place (declare_output_folder: train's model, init's --out), so a
// sidecar (X.npy's X.json) or a report cannot land on a model's config. Commands check their
// outputs before the work starts rather than when they write them.
//
// Declarations and the casg-folder rule count inside a run: the CLI's main opens one per process.
// A library user (the C API, the Python module) opens none, so a long-lived process loading many
// models collects nothing and its writes are judged by the file-type rules alone.
#include <filesystem>
#include <string>
#include <vector>

namespace casg::io {

// Records `path` as an input of the run (thread-safe; "-" and empty paths are ignored; nothing
// without an open run). A directory stands for every file in it, at any depth.
void declare_input(const std::filesystem::path& path);

// Records `dir` as a folder this run updates in place: the files in it that it loads (its own
// config, weights, logs) are its outputs, not inputs, and it may replace them.
void declare_output_folder(const std::filesystem::path& dir);

// Fails (one line naming `path`) unless `path` may be written: a non-empty path, missing or a
// regular file (a symlink is judged by what it points to), not a declared input nor a file of
// one, not a file of another casg folder, in an existing writable directory.
void check_output_file(const std::filesystem::path& path);

// A command's paths, before its work: every input declared (files or folders), then every output
// checked ("-", stdout, skipped) and no two outputs the same file, so a bad --out fails now rather
// than after the work. `outputs` holds every file the run writes, companions (a sidecar) and a
// folder's own files included.
void check_run_files(const std::vector<std::filesystem::path>& inputs,
                     const std::vector<std::filesystem::path>& outputs);

// Fails (one line naming `path`) unless `path` ends in one of `extensions` (".bvh", compared
// without case): a command refuses a format it cannot write before its work, instead of writing
// another format under that name. "-" (stdout) and empty paths pass.
void check_output_extension(const std::filesystem::path& path,
                            const std::vector<std::string>& extensions, const std::string& writer);

// Starts a run with nothing declared (main, once; a test, before each case it checks).
void open_run();

}  // namespace casg::io
