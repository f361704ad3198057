#pragma once
// NumPy arrays in and out of the bindings without copies where the C++ side allows it:
//   out: a std::vector or Eigen matrix is moved into a capsule that becomes the array's base, so
//        the array reads the C++ memory and frees it when the last reference goes;
//   in:  a C-contiguous array of the right dtype is read in place; any other array (another
//        dtype, strided, a list) is converted once by NumPy.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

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

// `obj` as a C-contiguous array of T with `ndim` dimensions (-1: any), the same object when it
// already is one. Errors name `what`: "pcm: expected a 1-D array, got 2-D".
template <class T>
py::array_t<T, py::array::c_style> contiguous(py::handle obj, const std::string& what, int ndim) {
  auto a = py::array_t<T, py::array::c_style | py::array::forcecast>::ensure(obj);
  if (!a) {
    PyErr_Clear();
    throw py::type_error(what + ": expected a numeric array, got " +
                         std::string(py::str(py::type::of(obj).attr("__name__"))));
  }
  if (ndim >= 0 && a.ndim() != ndim)
    throw py::value_error(what + ": expected a " + std::to_string(ndim) + "-D array, got " +
                          std::to_string(a.ndim()) + "-D");
  return a;
}

}  // namespace casg::python
