#pragma once
// The model a training run starts from: stage 1's new model, made for the cache it trains on,
// or a saved model trained further. casg train calls these before it builds a trainer.
#include <cstdint>
#include <filesystem>

#include "model/casg_model.hpp"
#include "train/cache.hpp"

namespace casg::train {

// A new model of config `c` (a preset's or a config file's) for `cache`: at the cache's frame
// rate, with the branch of the cache's WavLM features when `with_wavlm` (and the cache has them),
// seeded weights on the cache's skeleton, and the normalisation statistics of its training split.
model::CasgModel init_model_for_cache(const Cache& cache, model::ModelConfig c, bool with_wavlm,
                                      uint64_t seed);

// The model at `dir`, which must hold f32 weights: a quantised one (casg quantize) is refused,
// naming its format.
model::CasgModel load_model_to_train(const std::filesystem::path& dir);

}  // namespace casg::train
