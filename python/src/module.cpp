// The casg Python module (_casg, imported by the casg package): models, motion, audio front
// ends and metrics over NumPy arrays (docs/PYTHON.md).
#include <pybind11/pybind11.h>

#include "python/src/bindings.hpp"
#include "python/src/errors.hpp"

PYBIND11_MODULE(_casg, m) {
  m.doc() = "casg: co-speech gesture generation (speech audio in, BVH motion out)";
  m.attr("__version__") = CASG_PROJECT_VERSION;
  casg::python::register_errors(m);
  casg::python::bind_motion(m);
  casg::python::bind_audio(m);
  casg::python::bind_model(m);
  casg::python::bind_eval(m);
  casg::python::bind_words(m);
}
