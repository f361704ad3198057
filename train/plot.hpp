#pragma once
// Loss curves from a training log (JSONL, train/loop.cpp) to a PNG: one panel per stage, the
// total training loss (thin, light) and the validation loss (thick, with dots) against the
// iteration, log-scaled y when the values span more than 20x. Drawn with motion::Image and
// written by a small PNG encoder over zlib (no plotting dependency).
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "motion/image.hpp"

namespace casg::train {

struct Series {
  std::vector<double> x, y;
};
// stage -> split ("train" | "val") -> series of `key` (default the total "loss").
std::map<std::string, std::map<std::string, Series>> read_log(const std::filesystem::path& log,
                                                              const std::string& key = "loss");
motion::Image plot_log(const std::filesystem::path& log, int width = 720, int height = 300);
void write_png(const std::filesystem::path& path, const motion::Image& img);  // atomic

}  // namespace casg::train
