#pragma once
// casg train's options that set train::TrainOptions, declared once: one table of flag, field and
// help. The same table declares the CLI11 options of `train sem` and `train gen` and, for
// stage 2, lays the options a user gave over the chosen recipe's values.
#include <string>

#include <CLI/CLI.hpp>

#include "train/trainer.hpp"

namespace casg::cli {

enum class TrainStage { sem, gen };

// Every option of the table that `stage` takes, bound to its field of `t` (whose values are the
// defaults --help shows).
void add_train_options(CLI::App& cmd, train::TrainOptions& t, TrainStage stage);

// Stage 2: `t` becomes the recipe's values, with each table option given on `cmd`'s command line
// (parsed into `t`) on top.
void overlay_recipe(const CLI::App& cmd, const std::string& recipe, train::TrainOptions& t);

}  // namespace casg::cli
