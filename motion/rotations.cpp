#include "motion/rotations.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include "core/error.hpp"

namespace casg::motion {

namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;

// Elementary rotation about axis 0/1/2 by radians.
glm::dmat3 axis_matrix(int axis, double radians) {
  const double c = std::cos(radians), s = std::sin(radians);
  glm::dmat3 m(1.0);
  const int i = (axis + 1) % 3, j = (axis + 2) % 3;  // the plane the axis rotates
  m[i][i] = c;                                       // glm is column-major: m[col][row]
  m[j][j] = c;
  m[i][j] = s;
  m[j][i] = -s;
  return m;
}

// Every order with its axes: the one list that both directions read.
constexpr std::pair<EulerOrder, std::array<int, 3>> kOrderAxes[] = {
    {EulerOrder::XYZ, {0, 1, 2}}, {EulerOrder::XZY, {0, 2, 1}}, {EulerOrder::YXZ, {1, 0, 2}},
    {EulerOrder::YZX, {1, 2, 0}}, {EulerOrder::ZXY, {2, 0, 1}}, {EulerOrder::ZYX, {2, 1, 0}}};
}  // namespace

std::array<int, 3> euler_axes(EulerOrder order) {
  for (const auto& [o, axes] : kOrderAxes)
    if (o == order) return axes;
  return {0, 1, 2};
}

EulerOrder euler_order_from_axes(int a0, int a1, int a2) {
  for (const auto& [o, ax] : kOrderAxes)
    if (ax[0] == a0 && ax[1] == a1 && ax[2] == a2) return o;
  fail("Euler order needs three distinct axes");
}

std::string euler_order_name(EulerOrder order) {
  std::string s;
  for (int a : euler_axes(order)) s += static_cast<char>('X' + a);
  return s;
}

glm::dmat3 euler_to_matrix(const glm::dvec3& degrees, EulerOrder order) {
  const auto ax = euler_axes(order);
  return axis_matrix(ax[0], degrees[0] * kDeg) * axis_matrix(ax[1], degrees[1] * kDeg) *
         axis_matrix(ax[2], degrees[2] * kDeg);
}

glm::dquat euler_to_quat(const glm::dvec3& degrees, EulerOrder order) {
  const auto ax = euler_axes(order);
  glm::dquat q(1, 0, 0, 0);
  for (int n = 0; n < 3; ++n) {
    glm::dvec3 axis(0.0);
    axis[ax[n]] = 1.0;
    q = q * glm::angleAxis(degrees[n] * kDeg, axis);
  }
  return q;
}

// For R = Ri(a) Rj(b) Rk(c) with s = +1 when (i, j, k) is cyclic (XYZ, YZX, ZXY), -1 otherwise:
//   sin b = s R(i,k),  a = atan2(-s R(j,k), R(k,k)),  c = atan2(-s R(i,j), R(i,i)).
// At gimbal lock (cos b = 0) only a + s*c is defined; c is set to 0.
glm::dvec3 matrix_to_euler(const glm::dmat3& m, EulerOrder order) {
  const auto ax = euler_axes(order);
  const int i = ax[0], j = ax[1], k = ax[2];
  const double s = ((j - i + 3) % 3 == 1) ? 1.0 : -1.0;
  auto R = [&](int row, int col) { return m[col][row]; };
  const double sb = std::clamp(s * R(i, k), -1.0, 1.0);
  double a, b = std::asin(sb), c;
  if (std::abs(sb) < 1.0 - 1e-12) {
    a = std::atan2(-s * R(j, k), R(k, k));
    c = std::atan2(-s * R(i, j), R(i, i));
  } else {
    a = std::atan2(s * R(k, j), R(j, j));
    c = 0.0;
  }
  return glm::dvec3(a, b, c) / kDeg;
}

glm::dvec3 quat_to_euler(const glm::dquat& q, EulerOrder order) {
  return matrix_to_euler(quat_to_matrix(q), order);
}

glm::dmat3 quat_to_matrix(const glm::dquat& q) { return glm::mat3_cast(glm::normalize(q)); }

glm::dquat matrix_to_quat(const glm::dmat3& m) {
  glm::dquat q = glm::normalize(glm::quat_cast(m));
  return q.w < 0 ? -q : q;
}

void matrix_to_two_axis(const glm::dmat3& m, double out[6]) {
  for (int r = 0; r < 3; ++r) {
    out[r] = m[0][r];
    out[3 + r] = m[1][r];
  }
}

glm::dmat3 two_axis_to_matrix(const double in[6]) {
  const glm::dvec3 x0(in[0], in[1], in[2]), y0(in[3], in[4], in[5]);
  const glm::dvec3 z = glm::normalize(glm::cross(x0, y0));
  const glm::dvec3 y = glm::normalize(glm::cross(z, x0));
  const glm::dvec3 x = glm::normalize(x0);
  return glm::dmat3(x, y, z);
}

void quat_to_two_axis(const glm::dquat& q, double out[6]) {
  matrix_to_two_axis(quat_to_matrix(q), out);
}

glm::dquat two_axis_to_quat(const double in[6]) { return matrix_to_quat(two_axis_to_matrix(in)); }

glm::dvec3 quat_log(const glm::dquat& q_in) {
  glm::dquat q = glm::normalize(q_in);
  if (q.w < 0) q = -q;
  const glm::dvec3 v(q.x, q.y, q.z);
  const double sin_half = glm::length(v);
  if (sin_half < 1e-12) return 2.0 * v;  // angle ~ 2 sin(angle/2) near zero
  const double angle = 2.0 * std::atan2(sin_half, q.w);
  return v * (angle / sin_half);
}

glm::dquat quat_exp(const glm::dvec3& scaled_axis) {
  const double angle = glm::length(scaled_axis);
  if (angle < 1e-12)
    return glm::normalize(glm::dquat(1.0, scaled_axis.x / 2, scaled_axis.y / 2, scaled_axis.z / 2));
  const double s = std::sin(angle / 2) / angle;
  return glm::dquat(std::cos(angle / 2), scaled_axis.x * s, scaled_axis.y * s, scaled_axis.z * s);
}

glm::dquat yaw_from_direction(const glm::dvec3& d) {
  const double len = std::hypot(d.x, d.z);
  if (len < 1e-12) return glm::dquat(1, 0, 0, 0);  // straight up/down: no heading, keep identity
  return glm::angleAxis(std::atan2(d.x, d.z), glm::dvec3(0, 1, 0));
}

}  // namespace casg::motion
