#pragma once
// Context: where ops run. On the CPU backend an op runs at once on its Eigen reference; on the
// Vulkan backend it is recorded into the context's current sequence, and run() submits it.
// Every op in kernels/ takes a Context first, so one model code path serves both backends.
#include <memory>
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

  Tensor zeros(Shape shape);
  Tensor from(Shape shape, const float* values);  // copies numel(shape) floats
  Tensor from(Shape shape, const std::vector<float>& values);
  // Host copy of a tensor's values; on Vulkan runs pending work first.
  std::vector<float> read(const Tensor& t);
  // Overwrite a tensor's values from the host; on Vulkan runs pending work first.
  void write(Tensor& t, const float* values);

  // The sequence ops record into (Vulkan). By default the context's own; record(&seq)
  // redirects to a caller's sequence, e.g. one recorded once and submitted every frame.
  vk::Sequence& sequence();
  void record_into(vk::Sequence* seq) { target_ = seq; }
  // Submit what the context's own sequence recorded, wait, and start a fresh recording.
  void run();
  // Dispatches and submissions run() has sent so far (Vulkan; 0 on the CPU), for benchmarks.
  size_t dispatched() const { return dispatched_; }
  size_t submitted() const { return submitted_; }

  // A 4-byte buffer bound where a kernel's optional input is absent.
  const vk::Buffer& dummy();
  // A tensor of at least n ones (cached), e.g. to sum rows with a GEMM.
  Tensor ones(int64_t n);
  // Keep a temporary alive until the recorded work has run: a buffer freed while a dispatch
  // that uses it is still pending would be handed to the next allocation.
  void keep_alive(const Tensor& t);

 private:
  explicit Context(Backend b) : backend_(b) {}
  Backend backend_;
  std::shared_ptr<vk::Sequence> own_;
  vk::Sequence* target_ = nullptr;
  std::shared_ptr<vk::Buffer> dummy_;
  Tensor ones_;
  std::vector<Tensor> pending_;
  size_t dispatched_ = 0, submitted_ = 0;
};

}  // namespace casg
