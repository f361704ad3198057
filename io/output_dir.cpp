#include "io/output_dir.hpp"

#include <unistd.h>

#include <nlohmann/json.hpp>

#include "core/error.hpp"
#include "io/atomic_file.hpp"
#include "io/temp_cleanup.hpp"

namespace casg::io {

namespace fs = std::filesystem;

namespace {

// `inner` is `outer` or lies below it (both made absolute, symlinks resolved where they exist).
bool is_within(const fs::path& inner, const fs::path& outer) {
  std::error_code ec;
  const fs::path i = fs::weakly_canonical(fs::absolute(inner), ec),
                 o = fs::weakly_canonical(fs::absolute(outer), ec);
  auto it = i.begin();
  for (auto ot = o.begin(); ot != o.end(); ++ot, ++it) {
    if (ot->empty()) continue;  // a trailing separator
    if (it == i.end() || *it != *ot) return false;
  }
  return true;
}

}  // namespace

bool holds_marker(const fs::path& dir, const OutputDirRule& rule) {
  std::error_code ec;
  if (!fs::is_regular_file(dir / rule.marker, ec)) return false;
  try {
    const nlohmann::json j = nlohmann::json::parse(read_file(dir / rule.marker));
    return j.is_object() && j.value("format", std::string()) == rule.format;
  } catch (const std::exception&) {
    return false;
  }
}

void check_output_dir(const fs::path& target, const OutputDirRule& rule, bool overwrite,
                      const std::vector<fs::path>& inputs) {
  const std::string t = target.string();
  check(!t.empty(), "--out: no " + rule.what + " directory given");
  for (const fs::path& in : inputs) {
    if (in.empty() || !is_within(in, target)) continue;
    fail(is_within(target, in)
             ? t + ": is an input of this run: choose another --out"
             : t + ": holds " + in.string() + ", an input of this run: choose another --out");
  }
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(target, ec);
  if (!fs::exists(st)) return;
  check(fs::is_directory(st), t + ": exists and is not a directory: refusing to replace it");
  if (fs::is_empty(target, ec)) return;
  check(holds_marker(target, rule), t + ": exists and is not a casg " + rule.what + " (no " +
                                        rule.marker + " of format " + rule.format +
                                        "): refusing to replace it");
  check(overwrite, t + ": holds a casg " + rule.what + " already: pass --overwrite to replace it");
}

OutputDir::OutputDir(fs::path target, OutputDirRule rule, bool overwrite,
                     const std::vector<fs::path>& inputs)
    : target_(std::move(target)), rule_(std::move(rule)) {
  check_output_dir(target_, rule_, overwrite, inputs);
  const std::string t = target_.string();
  std::error_code ec;
  temp_ = fs::path(t + ".tmp." + std::to_string(::getpid()));
  check(!fs::exists(fs::symlink_status(temp_, ec)),
        temp_.string() + ": already exists (remove it)");
  fs::create_directory(temp_, ec);
  check(!ec, temp_.string() + ": cannot create the " + rule_.what + " directory: " + ec.message());
  slot_ = register_temp(temp_, /*directory=*/true);
}

OutputDir::OutputDir(fs::path target, OutputDirRule rule, bool overwrite,
                     const std::vector<fs::path>& inputs, Resumable resumable)
    : target_(std::move(target)), rule_(std::move(rule)) {
  check_output_dir(target_, rule_, overwrite, inputs);
  temp_ = fs::path(target_.string() + ".partial");
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(temp_, ec);
  if (fs::exists(st)) {
    check(resumable.resume,
          temp_.string() + ": an unfinished run left it: --resume continues it, or remove it");
    check(fs::is_directory(st), temp_.string() + ": not a directory");
    resumed_ = keep_ = true;
    return;
  }
  check(!resumable.resume, "--resume: there is no " + temp_.string() + " to continue");
  fs::create_directory(temp_, ec);
  check(!ec, temp_.string() + ": cannot create the " + rule_.what + " directory: " + ec.message());
  // Not registered for removal on a signal: once kept, an interrupted run leaves it to resume;
  // before that, at worst an empty directory stays (and is refused, naming it, next time).
}

OutputDir::~OutputDir() {
  unregister_temp(slot_);
  if (committed_ || keep_) return;
  std::error_code ec;
  fs::remove_all(temp_, ec);  // ours: created by the constructor
}

void OutputDir::commit() {
  // From here a signal leaves the finished directory (or the old one, moved aside) in place.
  unregister_temp(slot_);
  slot_ = -1;
  std::error_code ec;
  fs::path old;
  if (fs::exists(fs::symlink_status(target_, ec))) {
    // Checked again: something may have appeared there while the work ran.
    check(fs::is_directory(fs::symlink_status(target_, ec)) &&
              (fs::is_empty(target_, ec) || holds_marker(target_, rule_)),
          target_.string() + ": is no longer a casg " + rule_.what + ": refusing to replace it");
    old = fs::path(target_.string() + ".old." + std::to_string(::getpid()));
    fs::rename(target_, old, ec);
    check(!ec,
          target_.string() + ": cannot move the old " + rule_.what + " aside: " + ec.message());
  }
  sync_directory(temp_);  // its entries; the files in it were synced by their writers
  fs::rename(temp_, target_, ec);
  if (ec && !old.empty()) {
    std::error_code back;
    fs::rename(old, target_, back);  // put the old one back
  }
  check(!ec, target_.string() + ": cannot move the finished " + rule_.what +
                 " into place: " + ec.message());
  committed_ = true;
  sync_directory(fs::absolute(target_).parent_path());
  if (!old.empty()) fs::remove_all(old, ec);
}

}  // namespace casg::io
