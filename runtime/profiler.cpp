#include "runtime/profiler.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>

#include "core/env.hpp"

namespace casg::vk {
namespace {

// A trace keeps at most this many events (about 200 MB of JSON); later ones are counted only.
constexpr size_t kMaxTraceEvents = 2'000'000;

void write_trace(const std::string& path, const std::string& json) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    f << json;
    if (!f.flush()) {
      std::fprintf(stderr, "casg: cannot write the trace %s\n", tmp.c_str());
      return;
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec)
    std::fprintf(stderr, "casg: cannot write the trace %s: %s\n", path.c_str(),
                 ec.message().c_str());
  else
    std::fprintf(stderr, "casg: GPU trace written to %s\n", path.c_str());
}

struct Registry {
  // Copied at construction: a function-local static made later would be destroyed before this.
  const std::string trace = trace_path();
  std::mutex mutex;
  std::map<std::string, KernelStats> stats;
  std::vector<DispatchTiming> events;  // only with a trace path
  size_t dropped = 0;
  ~Registry() {  // the table is printed, and the trace written, once, when the process exits
    if (!profiling_enabled() || stats.empty()) return;
    if (!trace.empty()) write_trace(trace, trace_json());
    std::fputs(format_profile(profile_stats()).c_str(), stderr);
  }
};

Registry& registry() {
  static Registry r;
  return r;
}

bool names_a_trace(const std::string& v) {
  return v.size() > 5 && v.compare(v.size() - 5, 5, ".json") == 0;
}

}  // namespace

// CASG_PROFILE is a switch or a trace path (which turns profiling on too); other values fail, as
// a boolean variable's do (core/env.hpp), so that a typo never passes for "off".
bool profiling_enabled() {
  static const bool on = [] {
    const std::string v = env_value("CASG_PROFILE");
    check(v.empty() || v == "0" || v == "1" || names_a_trace(v),
          "CASG_PROFILE=" + v + ": expected 0, 1 or a path ending .json");
    return v == "1" || names_a_trace(v);
  }();
  return on;
}

const std::string& trace_path() {
  static const std::string path = [] {
    const std::string v = env_value("CASG_PROFILE");
    return names_a_trace(v) ? v : std::string();
  }();
  return path;
}

void profile_add(const std::vector<DispatchTiming>& timings) {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  if (!r.trace.empty()) {
    const size_t room = kMaxTraceEvents - std::min(kMaxTraceEvents, r.events.size());
    const size_t take = std::min(room, timings.size());
    r.events.insert(r.events.end(), timings.begin(), timings.begin() + take);
    r.dropped += timings.size() - take;
  }
  for (const auto& t : timings) {
    KernelStats& s = r.stats[t.kernel];
    s.kernel = t.kernel;
    s.calls += 1;
    s.microseconds += t.microseconds;
    s.work.flops += t.work.flops;
    s.work.bytes += t.work.bytes;
  }
}

std::string trace_json() {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  double origin = 0;
  for (size_t i = 0; i < r.events.size(); ++i)
    origin = i ? std::min(origin, r.events[i].start_us) : r.events[i].start_us;
  nlohmann::json events = nlohmann::json::array();
  std::map<uint64_t, bool> named;
  for (const DispatchTiming& t : r.events) {
    if (!named[t.sequence]) {  // one track per sequence
      named[t.sequence] = true;
      events.push_back({{"name", "thread_name"},
                        {"ph", "M"},
                        {"pid", 1},
                        {"tid", t.sequence},
                        {"args", {{"name", "sequence " + std::to_string(t.sequence)}}}});
    }
    const bool transfer = t.kernel == "fill" || t.kernel == "copy";
    events.push_back({{"name", t.kernel},
                      {"cat", transfer ? "transfer" : "dispatch"},
                      {"ph", "X"},
                      {"pid", 1},
                      {"tid", t.sequence},
                      {"ts", t.start_us - origin},
                      {"dur", t.microseconds},
                      {"args", {{"flops", t.work.flops}, {"bytes", t.work.bytes}}}});
  }
  nlohmann::json doc = {
      {"traceEvents", events},
      {"displayTimeUnit", "ms"},
      {"otherData",
       {{"source", "casg CASG_PROFILE (GPU timestamps)"}, {"events_not_kept", r.dropped}}}};
  return doc.dump() + "\n";
}

std::vector<KernelStats> profile_stats() {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  std::vector<KernelStats> out;
  for (const auto& [name, s] : r.stats) out.push_back(s);
  std::sort(out.begin(), out.end(), [](const KernelStats& a, const KernelStats& b) {
    return a.microseconds > b.microseconds;
  });
  return out;
}

std::string format_profile(const std::vector<KernelStats>& stats) {
  std::string out = "casg profile (GPU timestamps)\n";
  char line[256];
  std::snprintf(line, sizeof line, "%-28s %8s %12s %10s %9s %8s\n", "kernel", "calls", "total us",
                "mean us", "GFLOP/s", "GB/s");
  out += line;
  for (const auto& s : stats) {
    const double seconds = s.microseconds * 1e-6;
    std::snprintf(line, sizeof line, "%-28s %8zu %12.1f %10.2f %9.2f %8.2f\n", s.kernel.c_str(),
                  s.calls, s.microseconds, s.microseconds / std::max<size_t>(s.calls, 1),
                  seconds > 0 ? s.work.flops / seconds * 1e-9 : 0.0,
                  seconds > 0 ? s.work.bytes / seconds * 1e-9 : 0.0);
    out += line;
  }
  return out;
}

}  // namespace casg::vk
