#pragma once
// How casg's failures reach Python (docs/PYTHON.md "Errors"):
//   casg::Error (every one-line failure the library reports: a bad file, a bad value, a Vulkan
//   failure) -> casg.Error, a subclass of both ValueError and RuntimeError, with the same
//   message; a missing input path -> FileNotFoundError before any work; wrong argument types and
//   shapes -> TypeError / ValueError from the bindings themselves.
#include <pybind11/pybind11.h>

#include <string>

namespace casg::python {

void register_errors(pybind11::module_& m);

// Raises FileNotFoundError (errno ENOENT, filename = path: "[Errno 2] no such file: 'x.wav'")
// unless `path` exists.
void require_exists(const std::string& path);

}  // namespace casg::python
