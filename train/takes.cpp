#include "train/takes.hpp"

#include <algorithm>
#include <map>
#include <sstream>

#include "core/error.hpp"
#include "io/atomic_file.hpp"
#include "io/utf8.hpp"

namespace casg::train {
namespace {

namespace fs = std::filesystem;

// The regular files named *ext in dir (and below it when `recursive`), sorted. An entry that
// cannot be examined (a symlink loop, a dangling or unreadable link) is a bad take like any
// other: listed in `errors` and skipped, not the end of the whole walk.
std::vector<fs::path> files_with_extension(const fs::path& dir, const std::string& ext,
                                           bool recursive, std::vector<std::string>& errors) {
  std::vector<fs::path> out;
  const auto add = [&](const fs::directory_entry& e) {
    if (e.path().extension() != ext) return;
    std::error_code ec;
    const bool regular = e.is_regular_file(ec);
    if (ec)
      errors.push_back(e.path().string() + ": " + ec.message() + " (skipped)");
    else if (regular)
      out.push_back(e.path());
  };
  if (recursive)
    for (const auto& e : fs::recursive_directory_iterator(dir)) add(e);
  else
    for (const auto& e : fs::directory_iterator(dir)) add(e);
  std::sort(out.begin(), out.end());
  return out;
}

// Whether a take's companion file is there; one that cannot be examined (a symlink loop) is not.
bool present(const fs::path& p) {
  std::error_code ec;
  return fs::exists(p, ec);
}

// X.bvh beside X.wav, anywhere under root.
std::vector<Take> pair_takes(const fs::path& root, std::vector<std::string>& errors) {
  std::vector<Take> takes;
  for (const fs::path& b : files_with_extension(root, ".bvh", true, errors)) {
    Take t;
    t.motion = b;
    t.wav = fs::path(b).replace_extension(".wav");
    if (!present(t.wav)) {
      errors.push_back(b.string() + ": no matching .wav (skipped)");
      continue;
    }
    for (const char* ext : {".TextGrid", ".json", ".txt"}) {
      const fs::path p = fs::path(b).replace_extension(ext);
      if (present(p)) {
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
    check(f.size() > std::max(id, type),
          [&] { return csv.string() + ":" + std::to_string(n) + ": too few columns"; });
    const std::string& t = f[type];
    check(t == "train" || t == "val" || t == "test" || t == "additional", [&] {
      return csv.string() + ":" + std::to_string(n) + ": type '" + t +
             "', expected train, val, test or additional";
    });
    split[f[id]] = t;
  }
  return split;
}

bool is_number(const std::string& s) {
  return !s.empty() && s.size() <= 9 && s.find_first_not_of("0123456789") == std::string::npos;
}

bool wanted_speaker(const PrepareOptions& opt, const std::string& id) {
  return opt.speakers.empty() ||
         std::find(opt.speakers.begin(), opt.speakers.end(), id) != opt.speakers.end();
}

// Both BEAT layouts' split file, beside the takes.
fs::path split_file_path(const PrepareOptions& opt) { return opt.data / "train_test_split.csv"; }

// The split file's types by take name, when the dataset has one (list.split then says so).
std::map<std::string, std::string> dataset_split(const PrepareOptions& opt, TakeList& list) {
  const fs::path csv = split_file_path(opt);
  if (!fs::exists(csv)) return {};
  list.split = "the dataset's train_test_split.csv";
  return read_split(csv);
}

// The split file's type of `t`, into t.split: false (with the reason counted or listed) when the
// take stays out of the cache.
bool apply_split_file(const std::map<std::string, std::string>& split, const PrepareOptions& opt,
                      Take& t, TakeList& list, std::vector<std::string>& errors) {
  const fs::path csv = split_file_path(opt);
  const auto it = split.find(t.name);
  if (it == split.end()) {
    errors.push_back(t.motion.string() + ": not in " + csv.string() + " (skipped)");
    return false;
  }
  if (it->second == "test" || it->second == "additional") {
    ++list.left_out;
    return false;
  }
  t.split = it->second;
  return true;
}

// BEAT v0.2.1: <root>/<id>/<id>_<speaker>_<type>_<a>_<b>.{bvh,wav,TextGrid,txt,csv,json}.
TakeList beat_takes(const PrepareOptions& opt, std::vector<std::string>& errors) {
  TakeList list;
  list.layout = "beat";
  const std::map<std::string, std::string> split = dataset_split(opt, list);
  std::vector<fs::path> speakers;
  std::error_code ec;  // an entry that cannot be examined is no speaker folder
  for (const auto& e : fs::directory_iterator(opt.data))
    if (e.is_directory(ec) && is_number(e.path().filename().string())) speakers.push_back(e.path());
  std::sort(speakers.begin(), speakers.end(), [](const fs::path& a, const fs::path& b) {
    return std::stol(a.filename().string()) < std::stol(b.filename().string());
  });
  for (const fs::path& dir : speakers) {
    const std::string id = dir.filename().string();
    if (!wanted_speaker(opt, id)) continue;
    int k = 0;  // the speaker's takes so far: the default split takes every 10th
    for (const fs::path& b : files_with_extension(dir, ".bvh", false, errors)) {
      Take t;
      t.motion = b;
      t.name = b.stem().string();
      t.speaker = id;
      // The take's file of that extension, or empty when it has none.
      const auto beside = [&](const char* ext) {
        const fs::path f = fs::path(b).replace_extension(ext);
        return present(f) ? f : fs::path();
      };
      t.wav = beside(".wav");
      if (t.wav.empty()) {
        errors.push_back(b.string() + ": no matching .wav (skipped)");
        continue;
      }
      // BEAT's X.txt holds semantic labels and X.json the face: only the TextGrid has words.
      t.transcript = beside(".TextGrid");
      t.semantic = beside(".txt");
      t.emotion = beside(".csv");
      if (!list.split.empty()) {
        if (!apply_split_file(split, opt, t, list, errors)) continue;
      } else {
        t.split = k++ % 10 == 9 ? "val" : "train";
      }
      list.takes.push_back(t);
    }
  }
  if (list.split.empty()) list.split = "every 10th take of each speaker";
  return list;
}

TakeList beat2_takes(const PrepareOptions& opt, std::vector<std::string>& errors) {
  const fs::path motion_dir = opt.data / "smplxflame_30";
  check(fs::is_directory(motion_dir),
        opt.data.string() + ": no smplxflame_30/ folder (the BEAT2 layout)");
  check(!opt.smplx_model.empty(),
        opt.data.string() +
            ": the BEAT2 layout needs --smplx-model SMPLX_NEUTRAL_2020.npz (the SMPL-X body "
            "model from smpl-x.is.tue.mpg.de, which casg cannot ship)");
  TakeList list;
  list.layout = "beat2";
  const std::map<std::string, std::string> split = dataset_split(opt, list);
  for (const fs::path& npz : files_with_extension(motion_dir, ".npz", false, errors)) {
    Take t;
    t.motion = npz;
    t.name = npz.stem().string();
    t.speaker = t.name.substr(0, t.name.find('_'));
    if (!wanted_speaker(opt, t.speaker)) continue;
    if (!list.split.empty() && !apply_split_file(split, opt, t, list, errors)) continue;
    t.wav = opt.data / "wave16k" / (t.name + ".wav");
    if (!present(t.wav)) {
      errors.push_back(npz.string() + ": no " + t.wav.string() + " (skipped)");
      continue;
    }
    const fs::path grid = opt.data / "textgrid" / (t.name + ".TextGrid");
    if (present(grid)) t.transcript = grid;
    list.takes.push_back(t);
  }
  return list;
}

}  // namespace

std::string detect_layout(const fs::path& root) {
  if (fs::is_directory(root / "smplxflame_30")) return "beat2";
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(root, ec)) {
    const std::string id = e.path().filename().string();
    if (!e.is_directory(ec) || !is_number(id)) continue;
    for (const auto& f : fs::directory_iterator(e.path(), ec))
      if (f.path().extension() == ".bvh" && f.path().filename().string().rfind(id + "_", 0) == 0)
        return "beat";
  }
  return "pairs";
}

namespace {

// A take's files become its clips' names and go into the cache's JSON index and journal, which
// hold UTF-8 only: a take with a file name that is not UTF-8 is skipped, like any bad take.
TakeList with_utf8_names(TakeList list, std::vector<std::string>& errors) {
  std::vector<Take> kept;
  for (Take& t : list.takes) {
    bool ok = true;
    for (const fs::path* p : {&t.motion, &t.wav, &t.transcript, &t.semantic, &t.emotion})
      if (ok && io::first_invalid_utf8(p->string()) != std::string_view::npos) {
        errors.push_back(p->string() + ": the file name is not UTF-8 (skipped)");
        ok = false;
      }
    if (ok) kept.push_back(std::move(t));
  }
  list.takes = std::move(kept);
  return list;
}

TakeList takes_of_layout(const PrepareOptions& opt, const std::string& layout,
                         std::vector<std::string>& errors) {
  if (layout == "beat2") return beat2_takes(opt, errors);
  if (layout == "beat") return beat_takes(opt, errors);
  check(opt.speakers.empty(),
        "--speakers: only the beat and beat2 layouts name their takes' speakers");
  return {"pairs", pair_takes(opt.data, errors), "", 0};
}

}  // namespace

TakeList find_takes(const PrepareOptions& opt, std::vector<std::string>& errors) {
  check(fs::is_directory(opt.data), opt.data.string() + ": not a directory");
  check(io::first_invalid_utf8(fs::absolute(opt.data).string()) == std::string_view::npos,
        "--data " + opt.data.string() + ": the folder's path is not UTF-8 (rename it)");
  const std::string layout = opt.layout.empty() ? detect_layout(opt.data) : opt.layout;
  check(layout == "pairs" || layout == "beat" || layout == "beat2",
        "--layout " + layout + ": expected pairs, beat or beat2");
  return with_utf8_names(takes_of_layout(opt, layout, errors), errors);
}

}  // namespace casg::train
