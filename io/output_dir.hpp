#pragma once
// The one policy for commands that write a directory (`data prepare --out`, `eval
// train-extractor --out`): the directory appears whole or not at all, and casg never removes
// what it did not write.
//
//   - the target may be missing, an empty directory, or a directory casg wrote before (it
//     holds `marker`, a JSON file whose "format" is `format`), which is replaced only when
//     `overwrite` is set; anything else there (a file, a user's directory, the dataset itself)
//     is refused;
//   - the target may not be, or contain, an input of the same run;
//   - the work goes into a fresh "<target>.tmp.<pid>" created up front, so an unwritable
//     place fails before the work starts, not after it;
//   - commit() moves the old directory aside, the new one into place, then removes the old one;
//     a run that fails or is interrupted before commit() removes only its own temp directory;
//   - a resumable run works in "<target>.partial" instead, which stays when the run ends before
//     commit() (failed, interrupted or killed) once keep_partial() has been called, so that a
//     later run with `resume` continues it; an existing one is refused without `resume`.
#include <filesystem>
#include <string>
#include <vector>

namespace casg::io {

struct OutputDirRule {
  std::string what;    // "cache", "extractor": for messages
  std::string marker;  // file inside a directory casg wrote ("index.json")
  std::string format;  // its "format" field ("casg-cache")
};

// Whether `dir` holds rule.marker with "format": rule.format.
bool holds_marker(const std::filesystem::path& dir, const OutputDirRule& rule);

// The policy above for `target`, alone (OutputDir applies it; writers that update a directory
// in place, like a model's, call it before their work).
void check_output_dir(const std::filesystem::path& target, const OutputDirRule& rule,
                      bool overwrite, const std::vector<std::filesystem::path>& inputs = {});

class OutputDir {
 public:
  // Fails (one line naming `target`) when the policy above refuses it. `inputs` are the run's
  // input paths (files or directories) the target must not be or contain.
  OutputDir(std::filesystem::path target, OutputDirRule rule, bool overwrite,
            const std::vector<std::filesystem::path>& inputs = {});
  // The resumable form: work in "<target>.partial"; `resume` continues one that is there (and
  // fails when there is none).
  struct Resumable {
    bool resume = false;
  };
  OutputDir(std::filesystem::path target, OutputDirRule rule, bool overwrite,
            const std::vector<std::filesystem::path>& inputs, Resumable resumable);
  ~OutputDir();  // removes the temp directory unless commit() ran
  OutputDir(const OutputDir&) = delete;
  OutputDir& operator=(const OutputDir&) = delete;

  const std::filesystem::path& temp() const { return temp_; }  // write everything here
  bool resumed() const { return resumed_; }  // the partial directory was there already
  // From now on an unfinished run leaves it (false: a run that cannot finish, whatever is
  // tried again, removes it after all).
  void keep_partial(bool keep = true) { keep_ = keep; }
  void commit();

 private:
  std::filesystem::path target_, temp_;
  OutputDirRule rule_;
  int slot_ = -1;  // io::register_temp's, while the temp directory is ours to remove
  bool committed_ = false, resumed_ = false, keep_ = false;
};

}  // namespace casg::io
