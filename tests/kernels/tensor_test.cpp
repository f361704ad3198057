// Tensor (kernels/tensor.hpp): shapes, shared handles, reshapes, host alignment and the errors
// that name the shape. Context's storage and transfers are tests/runtime/memory_test.cpp's.
#include "kernels/tensor.hpp"

#include <cstdint>
#include <string>

#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

TEST(Tensor, ShapesCountAndPrint) {
  EXPECT_EQ(shape_numel({}), 1);  // a scalar
  EXPECT_EQ(shape_numel({2, 0, 5}), 0);
  EXPECT_EQ(shape_numel({3, 7, 11}), 231);
  EXPECT_EQ(shape_str({}), "[]");
  EXPECT_EQ(shape_str({2, 3, 4}), "[2, 3, 4]");
  const Tensor t = Tensor::host({2, 3, 5});
  EXPECT_EQ(t.rank(), 3);
  EXPECT_EQ(t.dim(0), 2);
  EXPECT_EQ(t.dim(-1), 5);
  EXPECT_EQ(t.dim(-3), 2);
  EXPECT_EQ(t.bytes(), 120u);
  EXPECT_THROW(t.dim(3), std::out_of_range);
}

TEST(Tensor, HostTensorsAreZeroedAndLineAligned) {
  for (int64_t n : {1, 3, 17, 1000}) {
    Tensor t = Tensor::host({n});
    EXPECT_EQ(reinterpret_cast<uintptr_t>(t.data()) % 64, 0u) << n;
    for (int64_t i = 0; i < n; ++i) ASSERT_EQ(t.data()[i], 0.0f);
  }
  EXPECT_EQ(test::error_message([] {
              Tensor::host({2, -1});
            }),
            "tensor shape [2, -1] has a negative dim");
}

TEST(Tensor, CopiesAndReshapesShareStorage) {
  Tensor a = Tensor::host({2, 6});
  Tensor b = a, c = a.reshaped({3, 4});
  a.data()[5] = 7.0f;
  EXPECT_EQ(b.data()[5], 7.0f);
  EXPECT_EQ(c.data()[5], 7.0f);
  EXPECT_EQ(c.shape(), (Shape{3, 4}));
  EXPECT_EQ(test::error_message([&] { a.reshaped({5, 2}); }), "cannot reshape [2, 6] to [5, 2]");
}

TEST(Tensor, WrongBackendAccessNamesTheShape) {
  Context gpu = Context::vulkan();
  const Tensor host = Tensor::host({4}), device = gpu.zeros({2, 2}), none;
  EXPECT_EQ(host.backend(), Backend::cpu);
  EXPECT_EQ(device.backend(), Backend::vulkan);
  EXPECT_TRUE(none.empty());
  EXPECT_FALSE(host.empty());
  EXPECT_EQ(test::error_message([&] { host.buffer(); }), "tensor [4] is not on a Vulkan device");
  EXPECT_EQ(test::error_message([&] { device.data(); }), "tensor [2, 2] is not on the host");
  EXPECT_EQ(test::error_message([&] {
              Tensor::device({3, 3}, device.buffer());
            }),
            "tensor [3, 3] does not fit its buffer");
}

TEST(Tensor, ExpectShapeNamesTheOpAndTheOperand) {
  const Tensor t = Tensor::host({2, 3});
  EXPECT_NO_THROW(expect_shape("op", "x", t, {2, 3}));
  EXPECT_EQ(test::error_message([&] { expect_shape("linear", "bias", t, {3}); }),
            "linear: bias has shape [2, 3], expected [3]");
}

}  // namespace
}  // namespace casg
