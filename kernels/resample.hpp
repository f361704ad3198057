#pragma once
// Linear resampling of features along time, for feature-rate conversion (mel at 80 fps or WavLM
// at 50 fps -> 30 fps motion frames). x is [T_in, C] or [B, T_in, C]; y has the same rank with
// T_out frames (the caller's choice, e.g. the number of motion frames).
//
// Convention (np.interp over time stamps, as ZeroEGGS does): input frame j sits at time
// j / rate_in, output frame i at i / rate_out; y[i] = np.interp(i / rate_out, j / rate_in, x[j]),
// i.e. sampled at input position u = i * rate_in / rate_out, linearly between frames floor(u)
// and floor(u) + 1, and clamped to the last input frame when u > T_in - 1 (np.interp holds the
// end values). Frame 0 of both is at t = 0. When rate_in / rate_out is a fraction num/den with
// den <= 65536 (any integer frame rates) u is split exactly into floor and fraction; otherwise
// u = float(i) * float(rate_in / rate_out). Both backends do the same arithmetic.
#include "kernels/context.hpp"

namespace casg {

// Output frames whose time stamp lies within the input's span:
// floor((T_in - 1) * rate_out / rate_in) + 1 (plus a 1e-9 tolerance for exact ratios).
// rate_in / rate_out as float, and as an exact fraction num/den where one exists (den = 0 if not).
struct ResampleRatio {
  float ratio;
  uint32_t num, den;
};
ResampleRatio resample_ratio(double rate_in, double rate_out, int64_t T_out);

// Where output frame i samples: y[i] = (1 - w) x[j0] + w x[j1], the rule above in one place
// (shaders/resample.comp's position() is the same arithmetic; host code that resamples a few
// rows at a time, model/audio_encoder.cpp, calls this). i < the T_out that `r` was made for.
struct ResamplePosition {
  int64_t j0 = 0, j1 = 0;
  float w = 0.0f;
};
ResamplePosition resample_position(int64_t i, const ResampleRatio& r, int64_t T_in);

int64_t resampled_length(int64_t T_in, double rate_in, double rate_out);

void resample_forward(Context& ctx, const Tensor& x, double rate_in, double rate_out, Tensor& y);
// dx (overwritten) = the transpose of the forward's interpolation applied to dy.
void resample_backward(Context& ctx, const Tensor& dy, double rate_in, double rate_out, Tensor& dx);

void resample_forward_cpu(const float* x, int64_t B, int64_t T_in, int64_t T_out, int64_t C,
                          const ResampleRatio& ratio, float* y);
void resample_backward_cpu(const float* dy, int64_t B, int64_t T_in, int64_t T_out, int64_t C,
                           const ResampleRatio& ratio, float* dx);

}  // namespace casg
