#version 450
// The elementwise steps of the STFT mel spectrogram (audio/mel_gpu.hpp), one invocation per
// output element, chosen by p.op:
//   0 frames: dst[f, k] = xpad[(first + f) * hop + k], xpad = x padded by `pad` on both sides
//             (zero, reflect without repeating the edge, or edge: np.pad's modes);
//   1 power:  dst[f, k] = (re^2 + im^2)^(power/2), re = src[f, k], im = src[f, bins + k] in
//             rows of `cols` floats (the DFT GEMM's output);
//   2 db:     dst[i] = 10 log10(max(amin, src[i])) - offset.
layout(local_size_x = 256) in;

layout(std430, binding = 0) readonly buffer Src_ { float src[]; };
layout(std430, binding = 1) writeonly buffer Dst_ { float dst[]; };

layout(push_constant) uniform Push {
  uint op, count;
  uint n_samples, n_fft, hop, first;
  int pad;
  uint pad_mode;  // 0 constant, 1 reflect, 2 edge
  uint bins, cols;
  float power;
  float amin, offset;
}
p;

float padded(int i) {
  const int n = int(p.n_samples);
  if (i >= 0 && i < n) return src[i];
  if (p.pad_mode == 0u) return 0.0;
  if (p.pad_mode == 2u) return src[i < 0 ? 0 : n - 1];
  if (n == 1) return src[0];
  const int period = 2 * (n - 1);
  int j = ((i % period) + period) % period;
  return src[j < n ? j : period - j];
}

void main() {
  const uint i = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * 256u;
  if (i >= p.count) return;
  if (p.op == 0u) {
    const uint f = i / p.n_fft, k = i % p.n_fft;
    dst[i] = padded(int((p.first + f) * p.hop + k) - p.pad);
  } else if (p.op == 1u) {
    const uint f = i / p.bins, k = i % p.bins;
    const float re = src[f * p.cols + k], im = src[f * p.cols + p.bins + k];
    const float m2 = re * re + im * im;
    dst[i] = p.power == 2.0 ? m2 : p.power == 1.0 ? sqrt(m2) : pow(m2, p.power * 0.5);
  } else {
    dst[i] = 10.0 * log(max(p.amin, src[i])) * 0.43429448190325176 - p.offset;
  }
}
