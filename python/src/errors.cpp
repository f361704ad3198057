#include "python/src/errors.hpp"

#include <cerrno>
#include <filesystem>

#include "core/error.hpp"

namespace casg::python {

namespace py = pybind11;

namespace {
PyObject* error_type = nullptr;  // casg.Error, alive as long as the module
}  // namespace

void register_errors(py::module_& m) {
  // Both bases: casg cannot tell a bad input from a failing device by type, only by message, so
  // `except ValueError` and `except RuntimeError` both catch it.
  py::tuple bases = py::make_tuple(py::handle(PyExc_ValueError), py::handle(PyExc_RuntimeError));
  PyObject* cls = PyErr_NewExceptionWithDoc(
      "casg.Error", "A failure casg reports, with its one-line message.", bases.ptr(), nullptr);
  if (!cls) throw py::error_already_set();
  error_type = cls;
  m.add_object("Error", py::reinterpret_steal<py::object>(cls));
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const Error& e) {
      PyErr_SetString(error_type, e.what());
    }
  });
}

void require_exists(const std::string& path) {
  if (std::filesystem::exists(path)) return;
  py::object err =
      py::reinterpret_borrow<py::object>(PyExc_FileNotFoundError)(ENOENT, "no such file", path);
  PyErr_SetObject(PyExc_FileNotFoundError, err.ptr());
  throw py::error_already_set();
}

}  // namespace casg::python
