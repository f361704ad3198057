#pragma once
// BEAT's per-take annotations as per-frame values, read as BEAT's own loader reads them
// (PantoMatrix ce5ac55, dataloaders/beat.py): the semantic labels X.txt (tab-separated: name,
// start, end, duration, score, keywords) and the emotion X.csv (comma-separated: name, start,
// end, duration, score), neither with a header. Frame i (time i / fps) takes the score of the
// first row with start <= time <= end, else 0.
#include <cstdint>
#include <filesystem>
#include <vector>

namespace casg::train {

// [frames] scores; fails naming the file and line of a row that is not of that form.
std::vector<float> beat_frame_scores(const std::filesystem::path& file, char separator,
                                     int64_t frames, double fps);

}  // namespace casg::train
