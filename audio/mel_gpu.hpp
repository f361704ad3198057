#pragma once
// The mel spectrogram of audio/mel.hpp on a Context (Vulkan, or the CPU reference), step for
// step: framing (shaders/stft.comp: centre padding zero / reflect / edge resolved in-kernel),
// GEMM with the windowed DFT basis, power, GEMM with the mel filterbank, optionally
// power_to_db. Frames go through in blocks of MelGpuPlan::block_frames, so device memory for
// the intermediates is bounded whatever the audio length; only the output grows.
//
// power_to_db's top_db floor (max - top_db over the whole array) needs a global max: the
// device computes 10 log10(max(amin, S)) - 10 log10(max(amin, ref)), and mel_spectrogram_db()
// applies the floor on the host after the download (one pass over the result the caller reads
// anyway), rather than a reduction kernel whose single workgroup would loop over every value.
#include <vector>

#include "audio/mel.hpp"
#include "kernels/context.hpp"

namespace casg::audio {

struct MelGpuPlan {
  MelParams params;
  int64_t cols = 0;   // DFT output columns: re 0..bins-1, im bins..2*bins-1, zero-padded to 4n
  Tensor basis;       // [n_fft, cols]: dft_basis transposed (B of the GEMM, K-major)
  Tensor filterbank;  // [bins, n_mels]: mel_filterbank transposed
  int64_t block_frames = 1024;
  MelGpuPlan(Context& ctx, const MelParams& p);
};

// out: [stft_frame_count(n, p), n_mels] on ctx's backend.
void mel_spectrogram(Context& ctx, const float* samples, size_t n, const MelGpuPlan& plan,
                     Tensor& out);
Tensor mel_spectrogram(Context& ctx, const std::vector<float>& samples, const MelGpuPlan& plan);

// y = 10 log10(max(amin, s)) - 10 log10(max(amin, ref)), elementwise (no top_db floor).
void power_to_db(Context& ctx, const Tensor& s, Tensor& y, double ref = 1.0, double amin = 1e-10);

// Host result of the whole chain; with db, power_to_db including the top_db floor
// (top_db < 0: none), matching audio::power_to_db.
RowMatrix mel_spectrogram_host(Context& ctx, const std::vector<float>& samples, const MelParams& p,
                               bool db = false, double top_db = 80.0);

namespace detail {
// The CPU reference of the stft.comp power step: [frames, cols] -> [frames, bins].
void stft_power_rows_cpu(const float* spec, int64_t frames, int64_t bins, int64_t cols,
                         double power, float* out);
}  // namespace detail

}  // namespace casg::audio
