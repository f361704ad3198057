#pragma once
// Context: where ops run. On the CPU backend an op runs at once on its Eigen reference; on the
// Vulkan backend it is recorded into the context's current sequence, and run() submits it.
// Every op in kernels/ takes a Context first, so one model code path serves both backends.
#include <memory>
#include <utility>
#include <vector>

#include "kernels/tensor.hpp"
#include "runtime/device.hpp"
#include "runtime/sequence.hpp"

namespace casg {

class Context {
 public:
  static Context cpu();
  static Context vulkan();  // on vk::Device::get()

  Backend backend() const { return backend_; }
  bool is_cpu() const { return backend_ == Backend::cpu; }
  vk::Device& device() const;

  // On Vulkan the zeros are a fill recorded into sequence(): they are there for every command
  // recorded after it (in a sequence submitted again and again, at every submission).
  Tensor zeros(Shape shape);
  // Storage whose contents are undefined (on the CPU, zeros): for outputs a kernel overwrites
  // entirely. CASG_POISON_EMPTY=1 fills it with NaN, so a read of an unwritten element shows.
  Tensor empty(Shape shape);
  Tensor from(Shape shape, const float* values);  // copies numel(shape) floats
  Tensor from(Shape shape, const std::vector<float>& values);
  // Host copy of a tensor's values; on Vulkan runs pending work first (and, on staging memory,
  // the copy back in the same submission).
  std::vector<float> read(const Tensor& t);
  // Several tensors' values in one submission.
  std::vector<std::vector<float>> read(const std::vector<const Tensor*>& ts);
  // Overwrite a tensor's values from the host; on Vulkan runs pending work first (and, on
  // staging memory, the copy in the same submission). The values are there when it returns,
  // also for a caller's sequence submitted next.
  void write(Tensor& t, const float* values);
  // Several tensors' values in one submission.
  void write(const std::vector<std::pair<Tensor*, const float*>>& writes);

  // The sequence ops record into (Vulkan). By default the context's own; record_into(&seq)
  // runs what the context's own sequence holds, then redirects to a caller's sequence, e.g.
  // one recorded once and submitted every frame; record_into(nullptr) redirects back.
  vk::Sequence& sequence();
  void record_into(vk::Sequence* seq);
  // Submit what the context's own sequence recorded, wait, and start a fresh recording.
  void run();
  // Dispatches and submissions run() has sent so far (Vulkan; 0 on the CPU), for benchmarks.
  size_t dispatched() const { return dispatched_; }
  size_t submitted() const { return submitted_; }

  // A 16-byte buffer (one texel) bound where a kernel's optional input is absent.
  const vk::Buffer& dummy();
  // A tensor of at least n ones (cached), e.g. to sum rows with a GEMM.
  Tensor ones(int64_t n);

 private:
  explicit Context(Backend b) : backend_(b) {}
  Tensor allocate(Shape shape);  // Vulkan storage, nothing recorded
  // A staging buffer holding a copy of `bytes` of host data.
  vk::Buffer staged(const float* values, size_t bytes);
  Backend backend_;
  std::shared_ptr<vk::Sequence> own_;
  vk::Sequence* target_ = nullptr;
  vk::Buffer dummy_;
  Tensor ones_;
  size_t dispatched_ = 0, submitted_ = 0;
};

}  // namespace casg
