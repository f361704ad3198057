#include "kernels/context.hpp"

#include <cstring>

#include "core/env.hpp"
#include "core/error.hpp"
#include "runtime/memory.hpp"

namespace casg {
namespace {

constexpr uint32_t kQuietNan = 0x7fc00000u;

// CASG_POISON_EMPTY=1 (the tests set it): empty() tensors start as NaN on Vulkan, so a kernel
// that reads an element nobody wrote shows NaN instead of whatever the range held before.
bool poison_empty() {
  static const bool on = env_flag("CASG_POISON_EMPTY");
  return on;
}

// An empty tensor's storage, and an empty vector's data(), may be null, which memcpy may not
// be given even for no bytes.
void copy_bytes(void* dst, const void* src, size_t bytes) {
  if (bytes > 0) std::memcpy(dst, src, bytes);
}

}  // namespace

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
  Tensor t = allocate(std::move(shape));
  sequence().fill(t.buffer(), 0);
  return t;
}

Tensor Context::empty(Shape shape) {
  if (is_cpu()) return Tensor::host(std::move(shape));
  Tensor t = allocate(std::move(shape));
  if (poison_empty()) sequence().fill(t.buffer(), kQuietNan);
  return t;
}

Tensor Context::allocate(Shape shape) {
  const size_t bytes = static_cast<size_t>(shape_numel(shape)) * sizeof(float);
  return Tensor::device(std::move(shape), device().allocator().allocate(bytes));
}

Tensor Context::from(Shape shape, const float* values) {
  if (is_cpu()) {
    Tensor t = Tensor::host(std::move(shape));
    copy_bytes(t.data(), values, t.bytes());
    return t;
  }
  Tensor t = allocate(std::move(shape));
  // A fresh range: no recorded work can be touching it, so a mapped one is written at once.
  if (t.buffer().mapped())
    t.buffer().upload(values, t.bytes());
  else
    sequence().copy(staged(values, t.bytes()), t.buffer(), t.bytes());
  return t;
}

Tensor Context::from(Shape shape, const std::vector<float>& values) {
  check(
      static_cast<int64_t>(values.size()) == shape_numel(shape),
      "Context::from: " + std::to_string(values.size()) + " values for shape " + shape_str(shape));
  return from(std::move(shape), values.data());
}

std::vector<float> Context::read(const Tensor& t) { return std::move(read({&t})[0]); }

std::vector<std::vector<float>> Context::read(const std::vector<const Tensor*>& ts) {
  std::vector<std::vector<float>> out(ts.size());
  std::vector<vk::Buffer> staging(ts.size());
  for (size_t i = 0; i < ts.size(); ++i) {
    const Tensor& t = *ts[i];
    out[i].resize(static_cast<size_t>(t.numel()));
    if (t.backend() == Backend::cpu) {
      copy_bytes(out[i].data(), t.data(), t.bytes());
    } else if (!t.buffer().mapped()) {  // the copies ride in the same submission as the work
      staging[i] = device().staging_allocator().allocate(t.bytes());
      own_->copy(t.buffer(), staging[i], t.bytes());
    }
  }
  run();
  for (size_t i = 0; i < ts.size(); ++i) {
    const Tensor& t = *ts[i];
    if (t.backend() == Backend::cpu) continue;
    (staging[i].valid() ? staging[i] : t.buffer()).download(out[i].data(), t.bytes());
  }
  return out;
}

void Context::write(Tensor& t, const float* values) {
  if (t.backend() == Backend::cpu) {
    copy_bytes(t.data(), values, t.bytes());
    return;
  }
  if (t.buffer().mapped()) {
    run();
    t.buffer().upload(values, t.bytes());
  } else {  // the copy rides in the same submission as the pending work
    own_->copy(staged(values, t.bytes()), t.buffer(), t.bytes());
    run();
  }
}

void Context::write(const std::vector<std::pair<Tensor*, const float*>>& writes) {
  bool mapped_ones = false;
  for (const auto& [t, values] : writes) {
    if (t->backend() == Backend::cpu)
      copy_bytes(t->data(), values, t->bytes());
    else if (t->buffer().mapped())
      mapped_ones = true;
    else  // the copies ride in one submission with the pending work
      own_->copy(staged(values, t->bytes()), t->buffer(), t->bytes());
  }
  run();
  if (!mapped_ones) return;
  for (const auto& [t, values] : writes)
    if (t->backend() != Backend::cpu && t->buffer().mapped())
      t->buffer().upload(values, t->bytes());
}

vk::Buffer Context::staged(const float* values, size_t bytes) {
  vk::Buffer staging = device().staging_allocator().allocate(bytes);
  staging.upload(values, bytes);
  return staging;
}

vk::Sequence& Context::sequence() {
  check(backend_ == Backend::vulkan, "Context: the CPU backend records no sequence");
  return target_ ? *target_ : *own_;
}

void Context::run() {
  if (is_cpu() || !own_ || own_->command_count() == 0) return;
  own_->submit();
  dispatched_ += own_->dispatch_count();
  ++submitted_;
  own_->reset();
}

void Context::record_into(vk::Sequence* seq) {
  run();  // what was recorded before (fills, uploads) runs before the caller's sequence
  target_ = seq;
}

Tensor Context::ones(int64_t n) {
  if (ones_.empty() || ones_.numel() < n)
    ones_ = from({n}, std::vector<float>(static_cast<size_t>(n), 1.0f));
  return ones_;
}

const vk::Buffer& Context::dummy() {
  if (!dummy_.valid()) dummy_ = device().allocator().allocate(16);  // one texel
  return dummy_;
}

}  // namespace casg
