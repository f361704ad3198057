#pragma once
// What the C API's opaque handles hold, and the locks that make them safe to share between
// threads (casg.h "Thread safety"):
//   model::Session  the loaded model, its weights packed on one backend, its WavLM and the
//                   Context generation runs on; shared by a context and the streams begun on
//                   it, so either may be freed first
//   casg_context    a Session
//   casg_stream     its own Context and StreamGenerator on the same Session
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
#include "model/pipeline.hpp"
#include "model/session.hpp"

namespace casg::capi {

std::recursive_mutex& vulkan_lock();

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

// A Session (model::Session's constructor) whose release takes vulkan_lock() on Vulkan; the
// caller holds it for a Vulkan context.
std::shared_ptr<model::Session> make_session(model::CasgModel m, const Context& c);

}  // namespace casg::capi

struct casg_context {
  std::shared_ptr<casg::model::Session> session;
  std::mutex mutex;
};

struct casg_stream {
  casg_stream(std::shared_ptr<casg::model::Session> s, const casg::Context& c)
      : session(std::move(s)), ctx(c) {}
  std::shared_ptr<casg::model::Session> session;
  casg::Context ctx;  // the stream's own: its sequence is not the context's
  std::unique_ptr<casg::model::StreamGenerator> gen;
  std::vector<float> queued;  // frames final and not yet pulled, row-major
  size_t samples = 0;
  bool finished = false;
  std::string failed;  // the message of a push or finish that failed part-way: the stream is done
  mutable std::mutex mutex;
};
