#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>

#include "core/error.hpp"
#include "io/atomic_file.hpp"
#include "io/progress.hpp"
#include "train/trainer.hpp"

namespace casg::train {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

json terms_json(const Terms& t) {
  json j = json::object();
  for (const auto& [k, v] : t) j[k] = std::isfinite(v) ? json(v) : json(nullptr);
  return j;
}

// Keeps the log's lines up to iteration `upto` (a resumed run re-logs what came after the
// checkpoint, so the log equals an uninterrupted run's).
void trim_log(const fs::path& log, int64_t upto) {
  if (!fs::exists(log)) return;
  std::ifstream in(log);
  std::string line, kept;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    try {
      if (json::parse(line).value("iter", int64_t(0)) > upto) continue;
    } catch (const json::exception&) {
      continue;  // a line torn by a kill
    }
    kept += line + "\n";
  }
  io::write_file_atomic(log, kept);
}

}  // namespace

// With several ranks (train/data_parallel.hpp) every rank runs this loop in step, and the root
// alone logs, shows progress and writes checkpoints; every rank reads the checkpoint it resumes
// from (a path all of them see).
LoopResult run_training(Trainer& t, const LoopOptions& o) {
  LoopResult r;
  dist::Ranks& ranks = t.data_parallel().ranks();
  const bool root = ranks.root();
  bool resumed = false;
  if (o.resume) {
    // Starting over silently would throw away the run the user meant to continue.
    check(!o.checkpoint.empty() && fs::exists(o.checkpoint),
          (o.checkpoint.empty() ? std::string("--resume") : o.checkpoint.string()) +
              ": no checkpoint to resume from (leave out --resume to start from the beginning)");
    try {
      t.load_state(load_checkpoint(o.checkpoint));
    } catch (const nlohmann::json::exception& e) {
      fail(o.checkpoint.string() + ": damaged training state: " + e.what());
    } catch (const Error& e) {
      const std::string m = e.what();
      fail(m.rfind(o.checkpoint.string(), 0) == 0 ? m : o.checkpoint.string() + ": " + m);
    }
    resumed = true;
    if (o.progress && root)
      std::fprintf(stderr, "train: resumed from %s at iteration %lld\n",
                   o.checkpoint.string().c_str(), (long long)t.iteration());
  }
  std::ofstream log;
  if (!o.log.empty() && root) {
    if (resumed) trim_log(o.log, t.iteration());
    log.open(o.log, resumed ? std::ios::app : std::ios::trunc);
    check(bool(log), o.log.string() + ": cannot write the log");
  }
  // A line that does not reach the log ends the run: a training whose log is lost cannot be
  // plotted, compared or resumed to the same log.
  auto write = [&](json j) {
    if (!log.is_open()) return;
    log << j.dump() << "\n";
    log.flush();
    check(log.good(), o.log.string() + ": cannot write the log (disk full?)");
  };
  auto validate = [&]() {
    Terms v = t.validate();
    if (v.empty()) return v;
    json j = terms_json(v);
    j["stage"] = t.stage();
    j["iter"] = t.iteration();
    j["split"] = "val";
    write(j);
    return v;
  };
  // A step that went non-finite ends the run with the last good checkpoint kept: a NaN loss,
  // or NaN weights or Adam moments about to be saved (a NaN gradient shows there first). The
  // message claims a checkpoint only once one exists (this run's, or the one it resumed).
  bool saved = resumed;
  auto kept = [&]() {
    return saved ? "; the last checkpoint, " + o.checkpoint.string() + ", is kept"
                 : std::string("; no checkpoint was written yet");
  };
  auto checkpoint = [&]() {
    if (o.checkpoint.empty() || !root) return;
    const Checkpoint c = t.save_state();
    for (const auto& [name, tensor] : c.tensors)
      for (float v : tensor.data)
        check(std::isfinite(v), std::string(t.stage()) + ": training diverged by iteration " +
                                    std::to_string(t.iteration()) + " ('" + name +
                                    "' is not finite)" + kept());
    save_checkpoint(o.checkpoint, c);
    saved = true;
  };
  if (!resumed) r.first_val = validate();
  const auto t0 = std::chrono::steady_clock::now();
  const int64_t start_iter = t.iteration();
  // Counted from this run's start: a resumed run's rate and ETA are its own.
  std::optional<io::Progress> progress;
  std::string last_detail;
  if (o.progress && root)
    progress.emplace(io::ProgressOptions{.label = std::string("train ") + t.stage(),
                                         .total = std::max<int64_t>(o.iterations, 0),
                                         .first = start_iter,
                                         .time_limit_s = std::max(o.minutes, 0.0) * 60.0});
  auto elapsed = [&]() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  // The ranks' clocks differ: the root's decides for all when a time limit ends the run.
  auto out_of_time = [&]() {
    double over = root && elapsed() >= o.minutes * 60.0 ? 1.0 : 0.0;
    ranks.sum(&over, 1, "the decision whether the time is up");
    return over > 0;
  };
  auto done = [&]() {
    if (o.iterations > 0 && t.iteration() >= o.iterations) return true;
    if (o.minutes > 0 && out_of_time()) return true;
    return o.iterations <= 0 && o.minutes <= 0;
  };
  while (!done()) {
    Terms tr = t.step();
    for (const auto& [k, v] : tr)
      check(std::isfinite(v), std::string(t.stage()) + ": training diverged at iteration " +
                                  std::to_string(t.iteration()) + " (loss term " + k +
                                  " is not finite)" + kept());
    const Terms ex = t.extra();
    r.train_terms.push_back(tr);
    const int64_t it = t.iteration();
    if (o.log_every > 0 && it % o.log_every == 0) {
      json j = terms_json(tr);
      for (const auto& [k, v] : ex) j[k] = v;
      j["stage"] = t.stage();
      j["iter"] = it;
      j["split"] = "train";
      write(j);
    }
    if (o.val_every > 0 && it % o.val_every == 0) r.last_val = validate();
    if (o.checkpoint_every > 0 && it % o.checkpoint_every == 0) checkpoint();
    if (progress) {
      std::string detail;
      char b[64];
      for (const Terms* terms : std::initializer_list<const Terms*>{&tr, &ex})
        for (const auto& [k, v] : *terms) {
          std::snprintf(b, sizeof b, "%s%s %.4g", detail.empty() ? "" : " ", k.c_str(), v);
          detail += b;
        }
      last_detail = detail;
      progress->update(it, detail);
    }
  }
  if (progress) progress->finish(t.iteration(), last_detail);
  if (o.val_every <= 0 || t.iteration() % o.val_every != 0 || t.iteration() == start_iter)
    r.last_val = validate();
  checkpoint();
  r.iterations = t.iteration();
  return r;
}

}  // namespace casg::train
