#include "kernels/tensor.hpp"

#include <numeric>

#include "core/error.hpp"

namespace casg {

int64_t shape_numel(const Shape& shape) {
  return std::accumulate(shape.begin(), shape.end(), int64_t{1}, std::multiplies<>());
}

std::string shape_str(const Shape& shape) {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

Tensor Tensor::host(Shape shape) {
  Tensor t;
  for (int64_t d : shape)
    check(d >= 0, [&] { return "tensor shape " + shape_str(shape) + " has a negative dim"; });
  t.shape_ = std::move(shape);
  t.host_ = std::make_shared<HostStorage>(static_cast<size_t>(t.numel()), 0.0f);
  return t;
}

Tensor Tensor::device(Shape shape, vk::Buffer b) {
  Tensor t;
  t.shape_ = std::move(shape);
  check(b.size() >= t.bytes(),
        [&] { return "tensor " + shape_str(t.shape_) + " does not fit its buffer"; });
  t.device_ = std::move(b);
  return t;
}

// data() and buffer() sit in the CPU kernels' inner loops: build the message only on failure.
float* Tensor::data() {
  if (!host_) fail("tensor " + shape_str(shape_) + " is not on the host");
  return host_->data();
}
const float* Tensor::data() const {
  if (!host_) fail("tensor " + shape_str(shape_) + " is not on the host");
  return host_->data();
}
const vk::Buffer& Tensor::buffer() const {
  if (!device_.valid()) fail("tensor " + shape_str(shape_) + " is not on a Vulkan device");
  return device_;
}

Tensor Tensor::reshaped(Shape shape) const {
  check(shape_numel(shape) == numel(),
        [&] { return "cannot reshape " + shape_str(shape_) + " to " + shape_str(shape); });
  Tensor t = *this;
  t.shape_ = std::move(shape);
  return t;
}

void expect_shape(const char* op, const char* what, const Tensor& t, const Shape& want) {
  if (t.shape() != want)
    fail(std::string(op) + ": " + what + " has shape " + shape_str(t.shape()) + ", expected " +
         shape_str(want));
}

}  // namespace casg
