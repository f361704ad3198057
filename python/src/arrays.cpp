#include "python/src/arrays.hpp"

namespace casg::python {

py::array_t<float> owning_array(audio::RowMatrix&& m) {
  auto* owned = new audio::RowMatrix(std::move(m));
  py::capsule base(owned, [](void* p) { delete static_cast<audio::RowMatrix*>(p); });
  return py::array_t<float>({py::ssize_t(owned->rows()), py::ssize_t(owned->cols())}, owned->data(),
                            base);
}

}  // namespace casg::python
