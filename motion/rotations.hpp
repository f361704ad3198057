#pragma once
// Rotation forms used by the motion pipeline, all in double precision:
//   Euler angles (degrees, BVH style) in any of the six Tait-Bryan orders,
//   unit quaternions (glm::dquat, constructed w, x, y, z), 3x3 matrices (glm::dmat3, columns),
//   the 2-axis ("6D") form = first two matrix columns, and the scaled angle-axis log/exp maps.
// Euler order convention: the order names the axes as BVH lists the channels, and the rotation
// is the product in that order: order ZYX with angles (a, b, c) is R = Rz(a) * Ry(b) * Rx(c).
#include <array>
#include <string>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

namespace casg::motion {

enum class EulerOrder { XYZ, XZY, YXZ, YZX, ZXY, ZYX };

std::array<int, 3> euler_axes(EulerOrder order);           // 0 = X, 1 = Y, 2 = Z, in product order
EulerOrder euler_order_from_axes(int a0, int a1, int a2);  // the three axes must be distinct
std::string euler_order_name(EulerOrder order);            // "ZYX"

// Angles in degrees, given in the order's own axis order (angles[0] belongs to axes[0]).
glm::dmat3 euler_to_matrix(const glm::dvec3& degrees, EulerOrder order);
glm::dquat euler_to_quat(const glm::dvec3& degrees, EulerOrder order);
glm::dvec3 matrix_to_euler(const glm::dmat3& m, EulerOrder order);  // middle angle in [-90, 90]
glm::dvec3 quat_to_euler(const glm::dquat& q, EulerOrder order);

glm::dmat3 quat_to_matrix(const glm::dquat& q);
glm::dquat matrix_to_quat(const glm::dmat3& m);  // m must be a rotation; result has w >= 0

// 2-axis form: [R*x (3), R*y (3)]. From 2-axis: z = x cross y, y = z cross x, each normalised,
// so any 6 numbers not lying on one line give a proper rotation.
void matrix_to_two_axis(const glm::dmat3& m, double out[6]);
glm::dmat3 two_axis_to_matrix(const double in[6]);
void quat_to_two_axis(const glm::dquat& q, double out[6]);
glm::dquat two_axis_to_quat(const double in[6]);

// Scaled angle-axis: axis * angle (radians). log takes the short way round (q and -q agree).
glm::dvec3 quat_log(const glm::dquat& q);
glm::dquat quat_exp(const glm::dvec3& scaled_axis);

// Rotation about +Y by the heading of a ground-plane direction (x, z): +Z maps onto it.
glm::dquat yaw_from_direction(const glm::dvec3& direction);

}  // namespace casg::motion
