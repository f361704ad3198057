#pragma once
// Training checkpoints: one safetensors file holding every tensor of the training state (the
// model's parameters in PyTorch layouts, training-only parameters, Adam moments, VQ statistics)
// plus the scalar state (iteration, data position, RNG states, ...) as a JSON document stored
// in the tensor "train.state_json" (one byte per float, exact). One file, written through
// io::AtomicFile (temp file "<path>.tmp.<pid>" + rename): kill -9 at any moment leaves either
// the previous checkpoint or the new one, never a torn file; a stale temp file is ignored.
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "model/weights_init.hpp"

namespace casg::train {

struct Checkpoint {
  model::HostParams tensors;  // by name
  nlohmann::json state;
};

void save_checkpoint(const std::filesystem::path& path, const Checkpoint& c);
// Fails naming the file when it is missing, torn or not a casg checkpoint.
Checkpoint load_checkpoint(const std::filesystem::path& path);

// A position of the training state (iteration, epoch, cursor) as an exact int64; fails naming
// `who` (e.g. "train gen") and the key when it is not one. A missing key throws the JSON
// library's out_of_range (naming the key), which the loop reports as a damaged state.
int64_t state_position(const Checkpoint& c, const char* key, const std::string& who);

}  // namespace casg::train
