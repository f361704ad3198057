// casg.Motion, casg.read_bvh, casg.write_bvh: BVH motion as NumPy arrays.
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cmath>
#include <limits>

#include "eval/track.hpp"
#include "python/src/arrays.hpp"
#include "python/src/bindings.hpp"
#include "python/src/errors.hpp"
#include "python/src/motion_arg.hpp"

namespace casg::python {

namespace {

using motion::Motion;

// [frames, joints, 3] of the joints' channels of one kind (rotations: degrees about X, Y, Z,
// whatever the file's order; positions: X, Y, Z), `missing` for joints without such channels.
py::array_t<double> joint_channels(const Motion& m, bool rotations, double missing) {
  const int J = m.skeleton.size();
  std::vector<double> out(size_t(m.frames) * J * 3, missing);
  for (int j = 0; j < J; ++j) {
    const motion::Joint& jt = m.skeleton.joints[j];
    for (int k = 0; k < 3; ++k) {
      const int at = rotations ? jt.rotation_index[k] : jt.position_index[k];
      if (at < 0) continue;
      // rotation_index is in product order; the channel says which axis it turns about.
      const int axis =
          rotations ? int(jt.channels[at - jt.first_channel]) - int(motion::Channel::Xrotation) : k;
      for (int f = 0; f < m.frames; ++f) out[(size_t(f) * J + j) * 3 + axis] = m.row(f)[at];
    }
  }
  return owning_array(std::move(out), {m.frames, J, 3});
}

Motion with_values(const Motion& m, py::handle values) {
  auto v = contiguous<double>(values, "values", 2);
  if (v.shape(1) != m.skeleton.channel_count)
    throw py::value_error("values: " + std::to_string(v.shape(1)) +
                          " channels a frame, the skeleton has " +
                          std::to_string(m.skeleton.channel_count));
  check_finite(v.data(), size_t(v.size()), size_t(v.shape(1)), "values");
  Motion out;
  out.skeleton = m.skeleton;
  out.frame_time = m.frame_time;
  out.frames = int(v.shape(0));
  out.values.assign(v.data(), v.data() + v.size());
  return out;
}

}  // namespace

const Motion& motion_arg(py::handle obj, Motion& storage, const std::string& what) {
  if (py::isinstance<Motion>(obj)) return obj.cast<const Motion&>();
  if (py::isinstance<py::str>(obj) || py::hasattr(obj, "__fspath__")) {
    const std::string path = py::str(py::module_::import("os").attr("fspath")(obj));
    require_exists(path);
    py::gil_scoped_release unlocked;
    storage = motion::read_bvh(path);
    return storage;
  }
  throw py::type_error(what + ": expected a casg.Motion or a BVH path");
}

void bind_motion(py::module_& m) {
  py::class_<Motion>(m, "Motion",
                     "A BVH motion: skeleton, frame time and one row of channel values per frame.")
      .def_property_readonly("frames", [](const Motion& x) { return x.frames; })
      .def_property(
          "frame_time", [](const Motion& x) { return x.frame_time; },
          [](Motion& x, double t) {
            if (!(t > 0) || !std::isfinite(t))
              throw py::value_error("frame_time: must be a positive number of seconds");
            x.frame_time = t;
          })
      .def_property_readonly("fps", &Motion::fps)
      .def_property_readonly("duration", &Motion::duration)
      .def_property_readonly("joint_names",
                             [](const Motion& x) {
                               std::vector<std::string> n;
                               for (const auto& j : x.skeleton.joints) n.push_back(j.name);
                               return n;
                             })
      .def_property_readonly("parents",
                             [](const Motion& x) {
                               std::vector<int> p;
                               for (const auto& j : x.skeleton.joints) p.push_back(j.parent);
                               return p;
                             })
      .def_property_readonly("offsets",
                             [](const Motion& x) {
                               std::vector<double> o;
                               for (const auto& j : x.skeleton.joints)
                                 o.insert(o.end(), {j.offset.x, j.offset.y, j.offset.z});
                               return owning_array(std::move(o), {x.skeleton.size(), 3});
                             })
      .def_property_readonly("channels",
                             [](const Motion& x) {
                               std::vector<std::vector<std::string>> c;
                               for (const auto& j : x.skeleton.joints) {
                                 c.emplace_back();
                                 for (motion::Channel ch : j.channels)
                                   c.back().push_back(motion::channel_name(ch));
                               }
                               return c;
                             })
      .def_property_readonly(
          "rotation_orders",
          [](const Motion& x) {
            std::vector<std::string> o;
            for (const auto& j : x.skeleton.joints)
              o.push_back(j.has_rotation() ? motion::euler_order_name(j.rotation_order) : "");
            return o;
          })
      // A view of the motion's own memory (no copy): writing into it changes the motion.
      .def_property_readonly(
          "values",
          [](py::object self) {
            Motion& x = self.cast<Motion&>();
            return py::array_t<double>(
                {py::ssize_t(x.frames), py::ssize_t(x.skeleton.channel_count)}, x.values.data(),
                self);
          },
          "[frames, channels] float64 channel values in file order, a view of the motion (no copy)")
      .def_property_readonly(
          "rotations", [](const Motion& x) { return joint_channels(x, true, 0.0); },
          "[frames, joints, 3] degrees about X, Y, Z (apply in rotation_orders); 0 for joints "
          "without rotations")
      .def_property_readonly(
          "positions",
          [](const Motion& x) {
            return joint_channels(x, false, std::numeric_limits<double>::quiet_NaN());
          },
          "[frames, joints, 3] position channels; NaN for joints without them")
      .def(
          "world_positions",
          [](const Motion& x) {
            eval::Track t;
            {
              py::gil_scoped_release unlocked;
              t = eval::track_of(x);
            }
            std::vector<double> xyz;
            xyz.reserve(t.xyz.size() * 3);
            for (const auto& p : t.xyz) xyz.insert(xyz.end(), {p.x, p.y, p.z});
            return owning_array(std::move(xyz), {t.frames, t.joints, 3});
          },
          "[frames, joints, 3] world positions by forward kinematics (the file's units)")
      .def("with_values", &with_values, py::arg("values"),
           "A new motion on this skeleton and frame time with these [frames, channels] values "
           "(copied)")
      .def("copy", [](const Motion& x) { return Motion(x); })
      .def("to_string", &motion::format_bvh, py::arg("decimals") = -1,
           "The BVH text (decimals < 0: every value exactly, else fixed decimals)")
      .def("__repr__", [](const Motion& x) {
        return "<casg.Motion " + std::to_string(x.skeleton.size()) + " joints, " +
               std::to_string(x.frames) + " frames at " + std::to_string(x.fps()) + " fps>";
      });

  m.def(
      "read_bvh",
      [](const std::filesystem::path& path) {
        require_exists(path.string());
        py::gil_scoped_release unlocked;
        return motion::read_bvh(path);
      },
      py::arg("path"), "Read a BVH file (errors name the file and line)");
  m.def(
      "write_bvh",
      [](const std::filesystem::path& path, const Motion& motion, int decimals) {
        py::gil_scoped_release unlocked;
        motion::write_bvh(path, motion, decimals);
      },
      py::arg("path"), py::arg("motion"), py::arg("decimals") = -1,
      "Write a BVH atomically (decimals < 0: every value exactly; 6: what casg generate writes)");
}

}  // namespace casg::python
