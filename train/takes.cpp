#include "train/takes.hpp"

#include <algorithm>
#include <map>
#include <sstream>

#include "core/error.hpp"
#include "io/atomic_file.hpp"

namespace casg::train {
namespace {

namespace fs = std::filesystem;

std::vector<fs::path> files_with_extension(const fs::path& dir, const std::string& ext, bool recursive) {
  std::vector<fs::path> out;
  const auto add = [&](const fs::directory_entry& e) {
    if (e.is_regular_file() && e.path().extension() == ext) out.push_back(e.path());
  };
  if (recursive)
    for (const auto& e : fs::recursive_directory_iterator(dir)) add(e);
  else
    for (const auto& e : fs::directory_iterator(dir)) add(e);
  std::sort(out.begin(), out.end());
  return out;
}

// X.bvh beside X.wav, anywhere under root.
std::vector<Take> pair_takes(const fs::path& root, std::vector<std::string>& errors) {
  std::vector<Take> takes;
  for (const fs::path& b : files_with_extension(root, ".bvh", true)) {
    Take t;
    t.motion = b;
    t.wav = fs::path(b).replace_extension(".wav");
    if (!fs::exists(t.wav)) {
      errors.push_back(b.string() + ": no matching .wav (skipped)");
      continue;
    }
    for (const char* ext : {".TextGrid", ".json", ".txt"}) {
      const fs::path p = fs::path(b).replace_extension(ext);
      if (fs::exists(p)) {
        t.transcript = p;
        break;
      }
    }
    std::string rel = fs::relative(b, root).replace_extension("").string();
    for (char& ch : rel)
      if (ch == '/' || ch == '\\' || ch == ' ') ch = '_';
    t.name = rel;
    takes.push_back(t);
  }
  return takes;
}

// train_test_split.csv: a header naming the columns id and type, then one take a line.
std::map<std::string, std::string> read_split(const fs::path& csv) {
  std::istringstream in(io::read_file(csv));
  std::string line;
  const auto fields = [](std::string l) {
    if (!l.empty() && l.back() == '\r') l.pop_back();
    std::vector<std::string> f;
    std::istringstream ls(l);
    for (std::string x; std::getline(ls, x, ',');) f.push_back(x);
    return f;
  };
  check(bool(std::getline(in, line)), csv.string() + ": empty");
  const std::vector<std::string> header = fields(line);
  const auto col = [&](const char* name) {
    const auto it = std::find(header.begin(), header.end(), name);
    check(it != header.end(), csv.string() + ": no '" + name + "' column in its header");
    return size_t(it - header.begin());
  };
  const size_t id = col("id"), type = col("type");
  std::map<std::string, std::string> split;
  for (int n = 2; std::getline(in, line); ++n) {
    const std::vector<std::string> f = fields(line);
    if (f.empty()) continue;
    check(f.size() > std::max(id, type), [&] { return csv.string() + ":" + std::to_string(n) + ": too few columns"; });
    const std::string& t = f[type];
    check(t == "train" || t == "val" || t == "test" || t == "additional", [&] {
      return csv.string() + ":" + std::to_string(n) + ": type '" + t + "', expected train, val, test or additional";
    });
    split[f[id]] = t;
  }
  return split;
}

TakeList beat2_takes(const PrepareOptions& opt, std::vector<std::string>& errors) {
  const fs::path motion_dir = opt.data / "smplxflame_30";
  check(fs::is_directory(motion_dir), opt.data.string() + ": no smplxflame_30/ folder (the BEAT2 layout)");
  check(!opt.smplx_model.empty(),
        opt.data.string() + ": the BEAT2 layout needs --smplx-model SMPLX_NEUTRAL_2020.npz (the SMPL-X body "
                            "model from smpl-x.is.tue.mpg.de, which casg cannot ship)");
  TakeList list;
  list.layout = "beat2";
  const fs::path csv = opt.data / "train_test_split.csv";
  std::map<std::string, std::string> split;
  if (fs::exists(csv)) {
    split = read_split(csv);
    list.split_file = true;
  }
  for (const fs::path& npz : files_with_extension(motion_dir, ".npz", false)) {
    Take t;
    t.motion = npz;
    t.name = npz.stem().string();
    const std::string speaker = t.name.substr(0, t.name.find('_'));
    if (!opt.speakers.empty() &&
        std::find(opt.speakers.begin(), opt.speakers.end(), speaker) == opt.speakers.end())
      continue;
    if (list.split_file) {
      const auto it = split.find(t.name);
      if (it == split.end()) {
        errors.push_back(npz.string() + ": not in " + csv.string() + " (skipped)");
        continue;
      }
      if (it->second == "test" || it->second == "additional") {
        ++list.left_out;
        continue;
      }
      t.split = it->second;
    }
    t.wav = opt.data / "wave16k" / (t.name + ".wav");
    if (!fs::exists(t.wav)) {
      errors.push_back(npz.string() + ": no " + t.wav.string() + " (skipped)");
      continue;
    }
    const fs::path grid = opt.data / "textgrid" / (t.name + ".TextGrid");
    if (fs::exists(grid)) t.transcript = grid;
    list.takes.push_back(t);
  }
  return list;
}

}  // namespace

std::string detect_layout(const fs::path& root) {
  return fs::is_directory(root / "smplxflame_30") ? "beat2" : "pairs";
}

TakeList find_takes(const PrepareOptions& opt, std::vector<std::string>& errors) {
  check(fs::is_directory(opt.data), opt.data.string() + ": not a directory");
  const std::string layout = opt.layout.empty() ? detect_layout(opt.data) : opt.layout;
  check(layout == "pairs" || layout == "beat2", "--layout " + layout + ": expected pairs or beat2");
  if (layout == "beat2") return beat2_takes(opt, errors);
  check(opt.speakers.empty(), "--speakers: only the beat2 layout names its takes' speakers");
  return {"pairs", pair_takes(opt.data, errors), false, 0};
}

}  // namespace casg::train
