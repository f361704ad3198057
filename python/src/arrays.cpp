#include "python/src/arrays.hpp"

#include "io/atomic_file.hpp"

namespace casg::python {

py::array_t<float> owning_array(audio::RowMatrix&& m) {
  auto* owned = new audio::RowMatrix(std::move(m));
  py::capsule base(owned, [](void* p) { delete static_cast<audio::RowMatrix*>(p); });
  return py::array_t<float>({py::ssize_t(owned->rows()), py::ssize_t(owned->cols())}, owned->data(),
                            base);
}

void check_input_size(size_t n, size_t item_bytes, const std::string& what) {
  // Compared as a count, so that a size whose bytes overflow is refused too.
  const uint64_t limit = io::max_input_bytes();
  if (n > limit / item_bytes)
    throw py::value_error(what + ": " + std::to_string(n) +
                          " values is more than the input limit of " + std::to_string(limit) +
                          " bytes (CASG_MAX_INPUT_BYTES raises it)");
}

}  // namespace casg::python
