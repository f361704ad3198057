#pragma once
// What the C API's opaque handles hold, and the locks that make them safe to share between
// threads (casg.h "Thread safety"):
//   ModelState    the loaded model, its weights packed on one backend and its WavLM; shared by a
//   context
//                 and the streams begun on it, so either may be freed first
//   casg_context  a ModelState and the Context generation runs on
//   casg_stream   its own Context and StreamGenerator on the same ModelState
// The Vulkan device is one per process and its queue, allocators and pipeline cache are not
// synchronised, so every Vulkan call, and every release of Vulkan memory, holds vulkan_lock().
// Lock order: a handle's own mutex first, then vulkan_lock() (recursive: a release inside a
// locked call takes it again).
#include <memory>
#include <mutex>
#include <optional>
#include <vector>

#include "casg/casg.h"
#include "kernels/context.hpp"
#include "model/casg_model.hpp"
#include "model/pipeline.hpp"
#include "model/wavlm_branch.hpp"

namespace casg::capi {

std::recursive_mutex& vulkan_lock();

struct ModelState {
  ModelState(model::CasgModel m, const Context& c)
      : model(std::move(m)), ctx(c), packed(pack_model(ctx, model)) {}
  model::CasgModel model;
  Context ctx;  // the context's own: generation runs on it
  model::PackedModel packed;
  model::WavlmBranch wavlm;  // the model's WavLM on ctx, when it has the branch
};

// Holds the handle's mutex and, on Vulkan, the library-wide one.
class CallLock {
 public:
  CallLock(std::mutex& own, Backend b) : own_(own) {
    if (b == Backend::vulkan) vk_.emplace(vulkan_lock());
  }

 private:
  std::lock_guard<std::mutex> own_;
  std::optional<std::lock_guard<std::recursive_mutex>> vk_;
};

// A ModelState whose release takes vulkan_lock() on Vulkan.
std::shared_ptr<ModelState> make_model_state(model::CasgModel m, const Context& c);

}  // namespace casg::capi

struct casg_context {
  std::shared_ptr<casg::capi::ModelState> state;
  std::mutex mutex;
};

struct casg_stream {
  casg_stream(std::shared_ptr<casg::capi::ModelState> s, const casg::Context& c)
      : state(std::move(s)), ctx(c) {}
  std::shared_ptr<casg::capi::ModelState> state;
  casg::Context ctx;  // the stream's own: its sequence is not the context's
  std::unique_ptr<casg::model::StreamGenerator> gen;
  std::vector<float> queued;  // frames final and not yet pulled, row-major
  size_t samples = 0;
  bool finished = false;
  std::string failed;  // the message of a push or finish that failed part-way: the stream is done
  mutable std::mutex mutex;
};
