// The BEAT v0.2.1 layout: speaker folders of 120 fps BVH + WAV (+ TextGrid, semantic .txt,
// emotion .csv, face .json), detected; the per-speaker split or the dataset's split file;
// --speakers; the semantic score and emotion per frame in the cache as BEAT's loader reads them;
// a take whose annotation is malformed skipped with the file and line.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "io/atomic_file.hpp"
#include "tests/train/synthetic_data.hpp"
#include "train/cache.hpp"
#include "train/prepare.hpp"
#include "train/takes.hpp"

namespace casg {
namespace {

namespace fs = std::filesystem;

// A take of `frames` frames at 120 fps (the synthetic motion, its frame time replaced) with
// audio as long.
void write_take(const fs::path& stem, int frames, double phase) {
  const fs::path bvh = stem.string() + ".bvh";
  train_fixture::write_synthetic_bvh(bvh, frames, phase);
  std::string text = io::read_file(bvh);
  const std::string from = "Frame Time: 0.0333333333", to = "Frame Time: 0.0083333333";
  text.replace(text.find(from), from.size(), to);
  io::write_file_atomic(bvh, text);
  train_fixture::write_synthetic_wav(stem.string() + ".wav", frames / 120.0, 180 + 10 * phase);
}

struct BeatFolder {
  fs::path root;
  explicit BeatFolder(const std::string& name)
      : root(fs::temp_directory_path() / (name + std::to_string(::getpid()))) {
    fs::remove_all(root);
    for (int k = 1; k <= 11; ++k) {  // speaker 2: 11 takes, so the default split has one whole
      fs::create_directories(root / "2");
      write_take(root / "2" / ("2_scott_0_" + std::to_string(k) + "_" + std::to_string(k)), 480,
                 0.1 * k);
    }
    fs::create_directories(root / "4");
    write_take(root / "4/4_lawrence_0_1_1", 600, 2.0);
    write_take(root / "4/4_lawrence_0_2_2", 600, 3.0);
    // Take 2_1_1: a semantic label from 0.5 s to 1 s, score 0.9; an emotion (3) over 0-2 s; a
    // face .json that must not be read as a transcript.
    io::write_file_atomic(root / "2/2_scott_0_1_1.txt", "deictic\t0.5\t1.0\t0.5\t0.9\tthis\n");
    io::write_file_atomic(root / "2/2_scott_0_1_1.csv", "neutral,0,2,2,3\n");
    io::write_file_atomic(root / "2/2_scott_0_1_1.json",
                          "{\"frames\": [{\"weights\": [0.1, 0.2]}]}");
  }
  ~BeatFolder() { fs::remove_all(root); }
  train::PrepareOptions options(const std::string& out) const {
    train::PrepareOptions o;
    o.data = root;
    o.out = root.string() + "_" + out;
    o.verbose = false;
    return o;
  }
};

const train::CacheClip& clip_of(const train::Cache& c, const std::string& take, bool mirrored) {
  for (const train::CacheClip& k : c.clips)
    if (k.source.find(take) != std::string::npos && k.mirrored == mirrored && k.time_scale == 1.0)
      return k;
  throw std::runtime_error("no clip of " + take);
}

TEST(BeatLayout, SpeakersSplitAndLabels) {
  const BeatFolder f("casg_beat_layout_");
  EXPECT_EQ(train::detect_layout(f.root), "beat");
  const train::PrepareOptions o = f.options("cache");
  const train::PrepareReport r = train::prepare_cache(o, train_fixture::tiny_config());
  EXPECT_EQ(r.takes, 13);
  EXPECT_EQ(r.split, "every 10th take of each speaker (0 test/additional take(s) left out)");
  const train::Cache c = train::load_cache(o.out);
  ASSERT_EQ(c.labels, train::kLabelColumns);
  for (const train::CacheClip& k : c.clips) {
    if (k.mirrored || k.time_scale != 1.0) continue;
    // Speaker 2's 10th take in path order (0_10_10, 0_11_11, 0_1_1, 0_2_2, ..., 0_8_8) validates.
    const bool val = k.source.find("2_scott_0_8_8") != std::string::npos;
    EXPECT_EQ(k.val_from, val ? 0 : k.frames) << k.source;
    EXPECT_EQ(k.speaker, k.source.find("/4/") != std::string::npos ? "4" : "2") << k.source;
  }
  for (bool mirrored : {false, true}) {
    const train::CacheClip& k = clip_of(c, "2_scott_0_1_1.bvh", mirrored);
    ASSERT_EQ(k.frames, 120);  // 480 frames at 120 fps are 4 s: 120 at 30 fps
    const auto at = [&](int frame, int column) {
      return k.labels[size_t(frame * train::kLabelColumns + column)];
    };
    EXPECT_EQ(at(14, 0), 0.0f);  // 0.467 s
    EXPECT_EQ(at(15, 0), 0.9f);  // 0.5 s
    EXPECT_EQ(at(30, 0), 0.9f);  // 1.0 s
    EXPECT_EQ(at(31, 0), 0.0f);
    EXPECT_EQ(at(0, 1), 3.0f);
    EXPECT_EQ(at(60, 1), 3.0f);  // 2.0 s
    EXPECT_EQ(at(61, 1), 0.0f);
  }
  const train::CacheClip& other = clip_of(c, "2_scott_0_2_2.bvh", false);
  for (float v : other.labels) EXPECT_EQ(v, 0.0f);

  train::PrepareOptions four = f.options("four");
  four.speakers = {"4"};
  EXPECT_EQ(train::prepare_cache(four, train_fixture::tiny_config()).takes, 2);
  fs::remove_all(o.out);
  fs::remove_all(four.out);
}

TEST(BeatLayout, SplitFileAndMalformedLabels) {
  const BeatFolder f("casg_beat_split_");
  std::string csv = "id,type\n";
  for (int k = 1; k <= 11; ++k)
    csv += "2_scott_0_" + std::to_string(k) + "_" + std::to_string(k) +
           (k == 3   ? ",val\n"
            : k == 4 ? ",test\n"
                     : ",train\n");
  csv += "4_lawrence_0_1_1,train\n4_lawrence_0_2_2,additional\n";
  io::write_file_atomic(f.root / "train_test_split.csv", csv);
  io::write_file_atomic(f.root / "2/2_scott_0_5_5.txt", "beat\tabc\t1\t1\t1\tx\n");
  const train::PrepareOptions o = f.options("cache");
  const train::PrepareReport r = train::prepare_cache(o, train_fixture::tiny_config());
  EXPECT_EQ(r.takes, 10);  // 13, less a test, an additional and the malformed one
  EXPECT_NE(r.split.find("train_test_split.csv (2 test/additional take(s) left out)"),
            std::string::npos)
      << r.split;
  bool listed = false;
  for (const std::string& e : r.errors)
    listed =
        listed || e.find("2_scott_0_5_5.txt:1: start 'abc' is not a number") != std::string::npos;
  EXPECT_TRUE(listed);
  const train::Cache c = train::load_cache(o.out);
  for (const train::CacheClip& k : c.clips)
    if (!k.mirrored && k.time_scale == 1.0)
      EXPECT_EQ(k.val_from, k.source.find("2_scott_0_3_3") != std::string::npos ? 0 : k.frames)
          << k.source;
  fs::remove_all(o.out);
}

}  // namespace
}  // namespace casg
