#include "eval/report.hpp"

#include <cstdio>
#include <tuple>

namespace casg::eval {

using nlohmann::json;

namespace {

std::string num(const json& j, const char* fmt = "%.3f") {
  if (!j.is_number()) return "n/a";
  char b[32];
  std::snprintf(b, sizeof b, fmt, j.get<double>());
  return b;
}

std::string pad(const std::string& s, size_t w) {
  return s.size() >= w ? s + " " : s + std::string(w - s.size(), ' ');
}

const json& at(const json& j, std::initializer_list<const char*> path) {
  static const json none;
  const json* p = &j;
  for (const char* k : path) {
    if (!p->is_object() || !p->contains(k)) return none;
    p = &(*p)[k];
  }
  return *p;
}

const char* kFlavours[][2] = {{"emage", "EMAGE 2024"},
                              {"emage_corrected", "EMAGE, mask at the beat"},
                              {"beat2022", "BEAT 2022"}};

}  // namespace

std::string clip_table(const json& r) {
  std::string s;
  char b[512];
  std::snprintf(b, sizeof b, "%s + %s%s%s: %.2f-%.2f s, %d frames at %g fps\n",
                r.value("audio", "").c_str(), r.value("motion", "").c_str(),
                r.contains("reference") ? ", reference " : "",
                r.contains("reference") ? r["reference"].get<std::string>().c_str() : "",
                r["segment"][0].get<double>(), r["segment"][1].get<double>(), r.value("frames", 0),
                r.value("fps", 0.0));
  s += b;
  s += "\nBeatAlign                             score  delayed (mean±std)  margin  reversed  "
       "still\n";
  // A score, its delayed controls' mean and spread, its margin over them, the other controls.
  const auto controls_row = [&](const char* name, const char* role, const json& x) {
    if (x.is_null()) return;
    s += pad(std::string(name) + ", " + role, 38) + pad(num(x["score"]), 7) +
         pad(num(x["delayed_mean"]) + " ± " + num(x["delayed_std"]), 20) +
         pad(num(x["margin"], "%+.3f"), 8) + pad(num(x["reversed"]), 10) + num(x["motionless"]) +
         "\n";
  };
  for (const auto& f : kFlavours) {
    const json& fl = at(r, {"beat_align", f[0]});
    if (fl.contains("skipped")) {
      s += pad(f[1], 38) + "n/a: " + fl["skipped"].get<std::string>() + "\n";
      continue;
    }
    for (const char* role : {"generated", "reference"}) controls_row(f[1], role, at(fl, {role}));
  }
  const json& timing = at(r, {"timing"});
  if (timing.contains("skipped"))
    s += pad("Timing (speed envelope)", 38) + "n/a: " + timing["skipped"].get<std::string>() + "\n";
  for (const char* role : {"generated", "reference"})
    controls_row("Timing (speed envelope)", role, at(timing, {role}));
  const json& beat = at(r, {"beat_align", "beat2022", "generated", "joint"});
  if (beat.is_string())
    s += "  (BEAT 2022 reads the right_wrist slot, channels 36-38 of the BVH row: here " +
         beat.get<std::string>() +
         "; its onset times are scaled by 16000/22050 as its code does)\n";
  s += "\nMotion               speed cm/s  jerk cm/s^3  root drift m  frozen  longest s  L1div\n";
  for (const char* role : {"generated", "reference"}) {
    const json& x = at(r, {"stats", role});
    if (x.is_null()) continue;
    s += pad(role, 21) + pad(num(x["speed_cm_s"], "%.2f"), 12) +
         pad(num(x["jerk_cm_s3"], "%.0f"), 13) + pad(num(x["root_drift_m"]), 14) +
         pad(num(x["frozen_fraction"]), 8) + pad(num(x["frozen_longest_s"], "%.2f"), 11) +
         num(x["l1div"]) + "\n";
  }
  if (r.contains("fid_k") || r.contains("fgd")) s += "\n";
  for (const auto& [key, name, div] :
       {std::tuple{"fid_k", "FID_k", "Div_k"}, std::tuple{"fgd", "FGD  ", "Div  "}}) {
    if (!r.contains(key)) continue;
    const json& f = r[key];
    s += std::string(name) + " " + num(f["value"]) + "  " + div + " generated " +
         num(f["div_generated"]) + ", reference " + num(f["div_reference"]) + "  (" +
         std::to_string(f["windows"][0].get<int>()) + " and " +
         std::to_string(f["windows"][1].get<int>()) + " windows)\n";
  }
  return s;
}

std::string list_table(const std::vector<json>& reports, const json& mean) {
  std::string s =
      "clip                                   EMAGE  margin  BEAT22  margin  timing  FID_k    "
      "speed  jerk\n";
  const auto row = [&](const std::string& name, const json& r) {
    s += pad(name, 39) + pad(num(at(r, {"beat_align", "emage", "generated", "score"})), 7) +
         pad(num(at(r, {"beat_align", "emage", "generated", "margin"}), "%+.3f"), 8) +
         pad(num(at(r, {"beat_align", "beat2022", "generated", "score"})), 8) +
         pad(num(at(r, {"beat_align", "beat2022", "generated", "margin"}), "%+.3f"), 8) +
         pad(num(at(r, {"timing", "generated", "margin"}), "%+.3f"), 8) +
         pad(num(at(r, {"fid_k", "value"})), 9) +
         pad(num(at(r, {"stats", "generated", "speed_cm_s"}), "%.2f"), 7) +
         num(at(r, {"stats", "generated", "jerk_cm_s3"}), "%.0f") + "\n";
  };
  for (const json& r : reports) row(r.value("motion", ""), r);
  row("mean of " + std::to_string(reports.size()) + " clips", mean);
  return s;
}

}  // namespace casg::eval
