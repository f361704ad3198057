#version 450
// The generator's per-frame feedback (kernels/ar_feedback.hpp), one invocation per element:
//   mode 0 step:     denormalise the prediction of frame t, integrate the root (position and
//                    rotation from the root velocities, in the previous frame's root space, as
//                    motion::integrate_root), write the raw frame (root pose in its root groups,
//                    the root quaternion in 4 trailing columns) to motion[t], the renormalised
//                    encoder-layout pose to poses[t], and the next step's input
//                    x = [pose | audio(t + 1) | z | 0 pad] to x_in and gru_in's column block H..
//   mode 1 assemble: the input of frame t from a pose: src [B, Dp] (flags & 1) or poses[t - 1]
//   mode 2 blend:    SEM window [t, t + W), windows every hop frames: motion's joint columns
//                    += alpha · crossfade(k) · (src − poses) · in_std, src the decoded window
//                    [W, B, Dp]; poses (what the generator is fed) untouched; only items whose
//                    length covers the whole window (len[b] >= t + W)
// audio holds frames ta0 .. ta0 + Ta - 1 (later frames read the last one).
// Layouts: motion [T, B, Dm] (Dm = Dpred + 8), poses [T, B, Dp], audio [B, A, Ta], z [B, S],
// x_in [B, Kp], gru_in [B, H + Kp], consts = in_mean | in_std | out_mean | out_std | len[B].
layout(local_size_x = 64) in;

layout(std430, binding = 0) readonly buffer Src_ { float src[]; };
layout(std430, binding = 1) readonly buffer Consts_ { float consts[]; };
layout(std430, binding = 2) readonly buffer Audio_ { float audio[]; };
layout(std430, binding = 3) readonly buffer Z_ { float zbuf[]; };
layout(std430, binding = 4) buffer Motion_ { float motion[]; };
layout(std430, binding = 5) buffer Poses_ { float poses[]; };
layout(std430, binding = 6) writeonly buffer XIn_ { float x_in[]; };
layout(std430, binding = 7) writeonly buffer GruIn_ { float gru_in[]; };

layout(push_constant) uniform Push {
  uint mode, n, B, Dp, Dpred, Dm, A, S, Kp, H, Ta, t, W, flags, ta0, hop;
  float dt, alpha;
}
p;

uint in_mean() { return 0u; }
uint in_std() { return p.Dp; }
uint out_mean() { return 2u * p.Dp; }
uint out_std() { return 2u * p.Dp + p.Dpred; }
uint len_at() { return 2u * p.Dp + 2u * p.Dpred; }

float denorm_pred(uint b, uint i) {
  return src[b * p.Dpred + i] * consts[out_std() + i] + consts[out_mean() + i];
}

vec4 qmul(vec4 a, vec4 b) {  // (w, x, y, z)
  return vec4(
      a.x * b.x - a.y * b.y - a.z * b.z - a.w * b.w, a.x * b.y + a.y * b.x + a.z * b.w - a.w * b.z,
      a.x * b.z - a.y * b.w + a.z * b.x + a.w * b.y, a.x * b.w + a.y * b.z - a.z * b.y + a.w * b.x);
}
vec3 qrot(vec4 q, vec3 v) {
  const vec3 u = q.yzw;
  const vec3 t2 = 2.0 * cross(u, v);
  return v + q.x * t2 + cross(u, t2);
}
vec4 qexp(vec3 w) {
  const float angle = length(w);
  if (angle < 1e-12) return normalize(vec4(1.0, w * 0.5));
  const float s = sin(angle * 0.5) / angle;
  return vec4(cos(angle * 0.5), w * s);
}

// The root of frame t of item b: frame 0 sits at the start (origin, identity); later frames
// integrate this frame's root velocities from frame t - 1's root.
void root_of(uint b, out vec3 pos, out vec4 q) {
  if (p.t == 0u) {
    pos = vec3(0.0);
    q = vec4(1.0, 0.0, 0.0, 0.0);
    return;
  }
  const uint prev = ((p.t - 1u) * p.B + b) * p.Dm;
  const vec3 pp = vec3(motion[prev], motion[prev + 1u], motion[prev + 2u]);
  const vec4 pq = vec4(motion[prev + p.Dpred], motion[prev + p.Dpred + 1u],
                       motion[prev + p.Dpred + 2u], motion[prev + p.Dpred + 3u]);
  const vec3 v = vec3(denorm_pred(b, 9u), denorm_pred(b, 10u), denorm_pred(b, 11u));
  const vec3 w = vec3(denorm_pred(b, 12u), denorm_pred(b, 13u), denorm_pred(b, 14u));
  pos = pp + qrot(pq, v * p.dt);
  q = normalize(qmul(pq, qexp(w * p.dt)));
}

float input_value(uint b, uint i, float pose, uint frame) {
  if (i < p.Dp) return pose;
  if (i < p.Dp + p.A) return audio[(b * p.A + (i - p.Dp)) * p.Ta + min(frame - p.ta0, p.Ta - 1u)];
  if (i < p.Dp + p.A + p.S) return zbuf[b * p.S + (i - p.Dp - p.A)];
  return 0.0;
}

// kernels/ar_feedback.cpp's sem_crossfade: the weight of frame k of a window.
float crossfade(uint k) {
  const uint o = p.W - p.hop;
  if (k >= o && k < p.hop) return 1.0;
  const uint j = k < o ? k : k - p.hop;
  const float s = sin(3.14159265358979 * (float(j) + 0.5) / float(2u * o));
  return k < o ? s * s : 1.0 - s * s;
}

void write_input(uint b, uint i, float v) {
  x_in[b * p.Kp + i] = v;
  gru_in[b * (p.H + p.Kp) + p.H + i] = v;
}

void main() {
  const uint idx = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * 64u;
  if (idx >= p.n) return;
  if (p.mode == 0u) {
    const uint N = max(p.Dm, p.Kp);
    const uint b = idx / N, i = idx % N;
    const uint row = (p.t * p.B + b) * p.Dm;
    float pose = 0.0;
    if (i < p.Dp) {
      pose = (denorm_pred(b, 9u + i) - consts[in_mean() + i]) / consts[in_std() + i];
      poses[(p.t * p.B + b) * p.Dp + i] = pose;
    }
    if (i < p.Dm) {
      if (i < 9u || (i >= p.Dpred && i < p.Dpred + 4u)) {
        vec3 pos;
        vec4 q;
        root_of(b, pos, q);
        float v;
        if (i < 3u) {
          v = pos[i];
        } else if (i < 9u) {
          const vec3 axis = qrot(q, i < 6u ? vec3(1.0, 0.0, 0.0) : vec3(0.0, 1.0, 0.0));
          v = axis[(i - 3u) % 3u];
        } else {
          v = q[i - p.Dpred];
        }
        motion[row + i] = v;
      } else if (i < p.Dpred) {
        motion[row + i] = denorm_pred(b, i);
      } else {
        motion[row + i] = 0.0;
      }
    }
    if (i < p.Kp) write_input(b, i, input_value(b, i, pose, p.t + 1u));
  } else if (p.mode == 1u) {
    const uint b = idx / p.Kp, i = idx % p.Kp;
    float pose = 0.0;
    if (i < p.Dp)
      pose = (p.flags & 1u) != 0u ? src[b * p.Dp + i] : poses[((p.t - 1u) * p.B + b) * p.Dp + i];
    write_input(b, i, input_value(b, i, pose, p.t));
  } else {
    const uint i = idx % p.Dp, wb = idx / p.Dp, b = wb % p.B, w = wb / p.B;
    if (i < 6u || consts[len_at() + b] < float(p.t + p.W)) return;  // 0..5: the root velocities
    const uint f = p.t + w;
    const float pose = poses[(f * p.B + b) * p.Dp + i];
    const float k = p.alpha * crossfade(w);
    motion[(f * p.B + b) * p.Dm + 9u + i] +=
        k * (src[(w * p.B + b) * p.Dp + i] - pose) * consts[in_std() + i];
  }
}
