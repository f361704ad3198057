#version 450
// WavLM gated relative position bias (kernels/rel_pos_gate.hpp): one invocation per element
// out[h, i, j]; workgroups are (256 columns j) x (row i) x (head h), so the gate is uniform per
// workgroup and rel is read at consecutive offsets.
layout(local_size_x = 256) in;

layout(std430, binding = 0) readonly buffer Rel_ { float rel[]; };
layout(std430, binding = 1) readonly buffer Logits_ { float logits[]; };
layout(std430, binding = 2) readonly buffer Const_ { float gru_const[]; };
layout(std430, binding = 3) writeonly buffer Out_ { float outv[]; };

layout(push_constant) uniform Push {
  uint H, T, Tk;  // rows of Tk >= T columns; columns past T get `masked`
  float masked;
}
p;

float sigmoid_f(float x) { return 1.0 / (1.0 + exp(-x)); }

void main() {
  const uint j = gl_GlobalInvocationID.x, i = gl_WorkGroupID.y, h = gl_WorkGroupID.z;
  if (j >= p.Tk) return;
  if (j >= p.T) {
    outv[(h * p.T + i) * p.Tk + j] = p.masked;
    return;
  }
  const float a = sigmoid_f(logits[(i * p.H + h) * 2u]);
  const float b = sigmoid_f(logits[(i * p.H + h) * 2u + 1u]);
  const float gate = a * (b * gru_const[h] - 1.0) + 2.0;
  outv[(h * p.T + i) * p.Tk + j] = gate * rel[(j + p.T - 1u - i) * p.H + h];
}
