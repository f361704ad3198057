#include "kernels/context.hpp"

#include <cstring>

#include "core/error.hpp"
#include "runtime/memory.hpp"

namespace casg {

Context Context::cpu() { return Context(Backend::cpu); }

Context Context::vulkan() {
  Context c(Backend::vulkan);
  c.own_ = std::make_shared<vk::Sequence>(vk::Device::get());
  return c;
}

vk::Device& Context::device() const {
  check(backend_ == Backend::vulkan, "Context: the CPU backend has no Vulkan device");
  return vk::Device::get();
}

Tensor Context::zeros(Shape shape) {
  if (is_cpu()) return Tensor::host(std::move(shape));
  const int64_t n = shape_numel(shape);
  vk::Buffer b = device().allocator().allocate(static_cast<size_t>(n) * sizeof(float));
  b.fill_zero();
  return Tensor::device(std::move(shape), std::move(b));
}

Tensor Context::from(Shape shape, const float* values) {
  if (is_cpu()) {
    Tensor t = Tensor::host(std::move(shape));
    std::memcpy(t.data(), values, t.bytes());
    return t;
  }
  const size_t bytes = static_cast<size_t>(shape_numel(shape)) * sizeof(float);
  vk::Buffer b = device().allocator().allocate(bytes);
  b.upload(values, bytes);
  return Tensor::device(std::move(shape), std::move(b));
}

Tensor Context::from(Shape shape, const std::vector<float>& values) {
  check(static_cast<int64_t>(values.size()) == shape_numel(shape),
        "Context::from: " + std::to_string(values.size()) + " values for shape " + shape_str(shape));
  return from(std::move(shape), values.data());
}

std::vector<float> Context::read(const Tensor& t) {
  std::vector<float> out(static_cast<size_t>(t.numel()));
  if (t.backend() == Backend::cpu) {
    std::memcpy(out.data(), t.data(), t.bytes());
    return out;
  }
  run();
  t.buffer().download(out.data(), t.bytes());
  return out;
}

void Context::write(Tensor& t, const float* values) {
  if (t.backend() == Backend::cpu) {
    std::memcpy(t.data(), values, t.bytes());
    return;
  }
  run();
  const_cast<vk::Buffer&>(t.buffer()).upload(values, t.bytes());
}

vk::Sequence& Context::sequence() {
  check(backend_ == Backend::vulkan, "Context: the CPU backend records no sequence");
  return target_ ? *target_ : *own_;
}

void Context::run() {
  if (is_cpu() || !own_ || own_->dispatch_count() == 0) return;
  own_->submit();
  dispatched_ += own_->dispatch_count();
  ++submitted_;
  own_->reset();
  pending_.clear();
}

Tensor Context::ones(int64_t n) {
  if (ones_.empty() || ones_.numel() < n) {
    if (!ones_.empty() && !is_cpu()) keep_alive(ones_);
    ones_ = from({n}, std::vector<float>(static_cast<size_t>(n), 1.0f));
  }
  return ones_;
}

void Context::keep_alive(const Tensor& t) {
  if (!is_cpu()) pending_.push_back(t);
}

const vk::Buffer& Context::dummy() {
  if (!dummy_)
    dummy_ = std::make_shared<vk::Buffer>(device().allocator().allocate(4));
  return *dummy_;
}

}  // namespace casg
