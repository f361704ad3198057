#pragma once
// What both trainers keep of a run beside their own state: the optimizer over their trained
// tensors, and those tensors' entries in a checkpoint (the tensors in PyTorch layouts by name,
// Adam's moments and step as "adam.<name>").
#include <cstdint>

#include "model/weights_init.hpp"
#include "train/checkpoint.hpp"
#include "train/data_parallel.hpp"
#include "train/optimizer.hpp"
#include "train/trainable.hpp"

namespace casg::train {

// Adam whose decay epoch defaults to one pass over the training windows at the global batch;
// first, every rank must see the same windows and parameters (a cache copied differently stops
// the run at once).
Adam make_adam(AdamConfig ac, const DataParallel& dp, int64_t train_windows, int64_t batch,
               Trainable& tr);
void save_trained(Context& ctx, const Trainable& tr, const Adam& adam, Checkpoint& c);
// base: the model's parameters, which the checkpoint's tensors overlay (training-only ones, such
// as the SEM's text projection, come from the checkpoint alone).
void load_trained(Context& ctx, Trainable& tr, Adam& adam, const model::HostParams& base,
                  const Checkpoint& c);

}  // namespace casg::train
