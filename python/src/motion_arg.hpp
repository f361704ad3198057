#pragma once
// A motion argument: a casg.Motion, or a BVH path read here (FileNotFoundError when missing).
#include <pybind11/pybind11.h>

#include <string>

#include "motion/bvh.hpp"

namespace casg::python {

// The motion `obj` names; `storage` holds one read from a path. Errors name `what`.
const motion::Motion& motion_arg(pybind11::handle obj, motion::Motion& storage,
                                 const std::string& what);

}  // namespace casg::python
