#pragma once
// Tensor: a shape plus float32 storage on one backend, host memory for the CPU reference or a
// Vulkan buffer. Copies are cheap handles to the same storage (like torch tensors); always
// contiguous, row-major.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>
#include <string>
#include <vector>

#include "runtime/memory.hpp"

namespace casg {

enum class Backend { cpu, vulkan };

using Shape = std::vector<int64_t>;
int64_t shape_numel(const Shape& shape);
std::string shape_str(const Shape& shape);  // "[2, 3, 4]"

// Host storage starts on a 64-byte line. Eigen's vectorised reductions peel elements up to
// the first aligned packet, so their summation order (and the last bit of a sum) follows the
// address: a fixed alignment keeps the CPU backend bitwise reproducible across allocations.
template <class T>
struct LineAllocator {
  using value_type = T;
  static constexpr std::align_val_t align{64};
  LineAllocator() = default;
  template <class U>
  LineAllocator(const LineAllocator<U>&) {}
  T* allocate(size_t n) { return static_cast<T*>(::operator new(n * sizeof(T), align)); }
  void deallocate(T* p, size_t) { ::operator delete(p, align); }
  template <class U>
  bool operator==(const LineAllocator<U>&) const {
    return true;
  }
};
using HostStorage = std::vector<float, LineAllocator<float>>;

class Tensor {
 public:
  Tensor() = default;
  static Tensor host(Shape shape);                  // zero-filled host tensor
  static Tensor device(Shape shape, vk::Buffer b);  // shares a Vulkan buffer

  const Shape& shape() const { return shape_; }
  int rank() const { return static_cast<int>(shape_.size()); }
  int64_t dim(int i) const { return shape_.at(i < 0 ? shape_.size() + i : i); }
  int64_t numel() const { return shape_numel(shape_); }
  size_t bytes() const { return static_cast<size_t>(numel()) * sizeof(float); }
  bool empty() const { return !host_ && !device_.valid(); }
  Backend backend() const { return device_.valid() ? Backend::vulkan : Backend::cpu; }

  float* data();  // host storage (CPU backend only)
  const float* data() const;
  const vk::Buffer& buffer() const;  // device storage (Vulkan backend only)

  // Same storage, new shape of the same element count.
  Tensor reshaped(Shape shape) const;

 private:
  Shape shape_;
  std::shared_ptr<HostStorage> host_;
  vk::Buffer device_;  // a shared handle itself
};

// Throws casg::Error "<op>: <what> has shape [..], expected [..]" unless shapes match.
void expect_shape(const char* op, const char* what, const Tensor& t, const Shape& want);

}  // namespace casg
