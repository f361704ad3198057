#pragma once
// NumPy arrays in and out of the bindings without copies where the C++ side allows it:
//   out: a std::vector or Eigen matrix is moved into a capsule that becomes the array's base, so
//        the array reads the C++ memory and frees it when the last reference goes;
//   in:  a C-contiguous array of the right dtype is read in place; any other array of real
//        numbers (another integer or float dtype, strided, a list) is converted once by NumPy.
//        Arrays that are not real numbers (complex, bool, object, strings) are refused rather
//        than cast (a cast would drop an imaginary part or turn True into 1 silently), and so
//        are arrays larger than the input limit (CASG_MAX_INPUT_BYTES), checked before any
//        conversion: a broadcast view of 10^12 elements costs no memory until it is copied.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "audio/mel.hpp"

namespace casg::python {

namespace py = pybind11;

template <class T>
py::array_t<T> owning_array(std::vector<T>&& v, std::vector<py::ssize_t> shape) {
  auto* owned = new std::vector<T>(std::move(v));
  py::capsule base(owned, [](void* p) { delete static_cast<std::vector<T>*>(p); });
  return py::array_t<T>(std::move(shape), owned->data(), base);
}

py::array_t<float> owning_array(audio::RowMatrix&& m);

// n values of item_bytes each fit the input limit (io::max_input_bytes); a ValueError naming
// `what` if not.
void check_input_size(size_t n, size_t item_bytes, const std::string& what);

// Every value finite; a ValueError naming the first that is not, as what[row][column] (rows of
// `cols` values).
template <class T>
void check_finite(const T* values, size_t n, size_t cols, const std::string& what) {
  for (size_t i = 0; i < n; ++i)
    if (!std::isfinite(values[i]))
      throw py::value_error(what + "[" + std::to_string(i / cols) + "][" +
                            std::to_string(i % cols) + "] is " + std::to_string(values[i]) +
                            " (values must be finite)");
}

// `obj` as a C-contiguous array of T with `ndim` dimensions (-1: any), the same object when it
// already is one. Errors name `what`: "pcm: expected a 1-D array, got 2-D".
template <class T>
py::array_t<T, py::array::c_style> contiguous(py::handle obj, const std::string& what, int ndim) {
  auto given = py::array::ensure(obj);
  if (!given) {
    PyErr_Clear();
    throw py::type_error(what + ": expected a numeric array, got " +
                         std::string(py::str(py::type::of(obj).attr("__name__"))));
  }
  const char kind = given.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u')
    throw py::type_error(what +
                         ": expected a numeric array (an integer or float dtype), got "
                         "dtype " +
                         std::string(py::str(given.dtype())) + "; convert it explicitly");
  check_input_size(size_t(given.size()), sizeof(T), what);
  auto a = py::array_t<T, py::array::c_style | py::array::forcecast>::ensure(given);
  if (!a) throw py::error_already_set();
  if (ndim >= 0 && a.ndim() != ndim)
    throw py::value_error(what + ": expected a " + std::to_string(ndim) + "-D array, got " +
                          std::to_string(a.ndim()) + "-D");
  return a;
}

}  // namespace casg::python
