#version 450
// Root integration on the ground plane, yaw only (train/root_integration_backward.hpp), one lane
// per batch item walking the T frames of pred [T, B, C] (raw velocities at columns v_col..+2 and
// angular velocity w_col..+2, of which only y, the yaw rate, is used):
//   frame 0: pos = 0, θ = 0; frame t ≥ 1: pos_t = pos_{t−1} + R_y(θ_{t−1}) v_t dt,
//   θ_t = θ_{t−1} + ω_y,t dt; rot6_t = 2-axis form of R_y(θ_t) = (cos, 0, −sin, 0, 1, 0).
//   mode 0: forward -> pos [T, B, 3], rot6 [T, B, 6]
//   mode 1: backward (BPTT from frame T−1 to 1) from the saved rot6 and dpos / drot6 ->
//           dpred += at the v columns and column w_col + 1
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer Pred_ { float pred[]; };
layout(std430, binding = 1) buffer Pos_ { float pos[]; };
layout(std430, binding = 2) buffer Rot_ { float rot6[]; };
layout(std430, binding = 3) readonly buffer DPos_ { float dpos[]; };
layout(std430, binding = 4) readonly buffer DRot_ { float drot[]; };
layout(std430, binding = 5) buffer DPred_ { float dpred[]; };

layout(push_constant) uniform Push {
  uint T, B, C, v_col, w_col, mode, flags;
  float dt;
}
p;

#define HAS_DPOS 1u
#define HAS_DROT 2u

void main() {
  const uint b = gl_GlobalInvocationID.x;
  if (b >= p.B) return;
  if (p.mode == 0u) {
    vec3 x = vec3(0.0);
    float th = 0.0;
    for (uint t = 0u; t < p.T; ++t) {
      const uint r = (t * p.B + b) * p.C;
      if (t > 0u) {
        const vec3 v =
            vec3(pred[r + p.v_col], pred[r + p.v_col + 1u], pred[r + p.v_col + 2u]) * p.dt;
        const float c = cos(th), s = sin(th);
        x += vec3(c * v.x + s * v.z, v.y, -s * v.x + c * v.z);
        th += pred[r + p.w_col + 1u] * p.dt;
      }
      const uint o = t * p.B + b;
      pos[3u * o] = x.x;
      pos[3u * o + 1u] = x.y;
      pos[3u * o + 2u] = x.z;
      const float c = cos(th), s = sin(th);
      rot6[6u * o] = c;
      rot6[6u * o + 1u] = 0.0;
      rot6[6u * o + 2u] = -s;
      rot6[6u * o + 3u] = 0.0;
      rot6[6u * o + 4u] = 1.0;
      rot6[6u * o + 5u] = 0.0;
    }
    return;
  }
  vec3 gp = vec3(0.0);
  float gth = 0.0;
  for (uint t = p.T - 1u; t >= 1u; --t) {
    const uint o = t * p.B + b, op = o - p.B, r = o * p.C;
    const float c = rot6[6u * o], s = -rot6[6u * o + 2u];
    if ((p.flags & HAS_DPOS) != 0u) gp += vec3(dpos[3u * o], dpos[3u * o + 1u], dpos[3u * o + 2u]);
    if ((p.flags & HAS_DROT) != 0u) gth += -s * drot[6u * o] - c * drot[6u * o + 2u];
    const float cp = rot6[6u * op], sp = -rot6[6u * op + 2u];  // θ_{t−1}
    const vec3 v = vec3(pred[r + p.v_col], pred[r + p.v_col + 1u], pred[r + p.v_col + 2u]);
    dpred[r + p.v_col] += p.dt * (cp * gp.x - sp * gp.z);
    dpred[r + p.v_col + 1u] += p.dt * gp.y;
    dpred[r + p.v_col + 2u] += p.dt * (sp * gp.x + cp * gp.z);
    dpred[r + p.w_col + 1u] += p.dt * gth;
    gth += p.dt * (gp.x * (-sp * v.x + cp * v.z) + gp.z * (-cp * v.x - sp * v.z));
  }
}
