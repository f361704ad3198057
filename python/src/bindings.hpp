#pragma once
// One function per part of the casg Python module (python/src/bind_*.cpp), called by module.cpp.
#include <pybind11/pybind11.h>

namespace casg::python {

void bind_motion(pybind11::module_& m);
void bind_audio(pybind11::module_& m);
void bind_model(pybind11::module_& m);
void bind_eval(pybind11::module_& m);
void bind_words(pybind11::module_& m);

}  // namespace casg::python
