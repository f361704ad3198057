#pragma once
// How gestures are generated, for the commands that generate them (`casg generate`, `casg say`):
// the options they share, each defined once (name, help, range), and the one way a model and a
// style clip are opened from them.
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "model/casg_model.hpp"
#include "model/pipeline.hpp"
#include "motion/bvh.hpp"

namespace casg::cli {

struct GenerationArgs {
  std::string model_dir, device = "vulkan", weights, style_path, wavlm_dir;
  bool no_sem = false;
  model::GenerateOptions opt;  // seed, temperature, top_k, sem_weight; sem from no_sem
  model::GenerateOptions options() const;
};

// -m/--model, --style, --seed, --temperature, --top-k, --no-sem, --sem-weight, --device,
// --weights, --wavlm.
void add_generation_options(CLI::App& cmd, GenerationArgs& g);

// --chunk-ms: a stream's chunk of audio.
void add_chunk_option(CLI::App& cmd, int& chunk_ms);

// The files and folders these options read (each an input of the run: io/run_files.hpp), after
// checking that --wavlm names a folder.
std::vector<std::filesystem::path> generation_inputs(const GenerationArgs& g);

// The model: --wavlm checked against its branch, its weights converted as --weights asks, and
// the warning an untrained model deserves.
model::CasgModel load_generation_model(const GenerationArgs& g);

// The --style clip, checked against the model's skeleton; null without --style.
std::unique_ptr<motion::Motion> load_style(const GenerationArgs& g, const model::CasgModel& cm);

}  // namespace casg::cli
