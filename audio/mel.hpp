#pragma once
// Mel spectrogram exactly as librosa computes it (librosa.feature.melspectrogram with
// librosa.filters.mel; defaults are librosa's). The STFT is written as the steps a GPU runs:
//   1. frame_signal: pad (centre) and cut the signal into [frames, n_fft] rows;
//   2. one GEMM with a [2*bins, n_fft] basis holding window*cos and -window*sin rows;
//   3. power (re^2 + im^2)^(power/2)  ->  [frames, bins];
//   4. one GEMM with the [n_mels, bins] filterbank  ->  [frames, n_mels].
// The Vulkan path replaces mel_spectrogram_cpu step for step; everything it needs (basis,
// filterbank, frame count) comes from the functions below.
#include <Eigen/Core>
#include <cstddef>
#include <vector>

namespace casg::audio {

using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

enum class PadMode { Constant, Reflect, Edge };  // np.pad modes librosa accepts most often
enum class MelScale { Slaney, Htk };
enum class MelNorm { Slaney, None };

struct MelParams {
  double sr = 22050;
  int n_fft = 2048;  // any size >= 2, not only powers of two (CASG uses 800)
  int hop = 512;
  int win = 0;  // 0: win = n_fft; a shorter periodic Hann is zero-padded to n_fft, centred
  bool center = true;
  PadMode pad_mode = PadMode::Constant;  // librosa >= 0.10 default
  int n_mels = 128;
  double fmin = 0;
  double fmax = -1;  // < 0: sr / 2
  MelScale scale = MelScale::Slaney;
  MelNorm norm = MelNorm::Slaney;
  double power = 2;  // 1: magnitude, 2: power

  int bins() const { return n_fft / 2 + 1; }
  int win_length() const { return win > 0 ? win : n_fft; }
  double fmax_hz() const { return fmax < 0 ? sr / 2 : fmax; }
  void validate() const;  // throws casg::Error on inconsistent values
};

// CASG / ZeroEGGS front end: 16 kHz, n_fft 800, hop 200, 80 mels, 20-7600 Hz.
MelParams casg_mel_params();

double hz_to_mel(double hz, MelScale scale);
double mel_to_hz(double mel, MelScale scale);

// Periodic Hann of win_length, zero-padded to n_fft with the window centred (librosa pad_center).
std::vector<double> stft_window(const MelParams& p);

// librosa's frame count: centred 1 + floor(len / hop) for even n_fft; uncentred
// 1 + floor((len - n_fft) / hop) (an error when len < n_fft).
int stft_frame_count(size_t n_samples, const MelParams& p);

// Step 1: [frames, n_fft]; or only frames [first, first + count).
RowMatrix frame_signal(const float* samples, size_t n_samples, const MelParams& p);
RowMatrix frame_signal(const float* samples, size_t n_samples, const MelParams& p, int first,
                       int count);
// The [2*bins, n_fft] windowed DFT basis of step 2 (rows 0..bins-1 real, bins.. imaginary).
RowMatrix dft_basis(const MelParams& p);
// Steps 2-3: [frames, bins].
RowMatrix stft_power_cpu(const RowMatrix& frames, const RowMatrix& basis, double power);
// Steps 2-3 by FFT (Eigen's FFT module, kissfft inside) instead of the DFT GEMM: the same
// [frames, bins] power in O(n log n) a frame rather than O(n^2). For CPU-only analysis of long
// signals (onset detection over a whole take); the GEMM stays the path the Vulkan STFT mirrors.
// `window` is stft_window(p).
RowMatrix stft_power_fft(const RowMatrix& frames, const std::vector<double>& window, double power);
// librosa.filters.mel: [n_mels, bins].
RowMatrix mel_filterbank(const MelParams& p);

// The constant operands of steps 2 and 4, built once per parameter set (the GPU path uploads
// the same two matrices).
struct MelPlan {
  MelParams params;
  RowMatrix basis;       // dft_basis(params)
  RowMatrix filterbank;  // mel_filterbank(params)
  explicit MelPlan(const MelParams& p)
      : params(p), basis(dft_basis(p)), filterbank(mel_filterbank(p)) {}
};

// Steps 1-4: [frames, n_mels] (librosa's output transposed: time-major, as the network reads it).
// Runs in blocks of frames so the intermediates stay in cache instead of costing fresh pages.
RowMatrix mel_spectrogram_cpu(const std::vector<float>& samples, const MelPlan& plan);
// The same on a caller's buffer (the Python bindings pass a NumPy array's memory, uncopied).
RowMatrix mel_spectrogram_cpu(const float* samples, size_t n_samples, const MelPlan& plan);
RowMatrix mel_spectrogram_cpu(const std::vector<float>& samples, const MelParams& p);

// librosa.power_to_db: 10 log10(max(amin, S)) - 10 log10(max(amin, ref)), then floored at
// max - top_db over the whole array (top_db < 0: no floor). In place.
void power_to_db(RowMatrix& s, double ref = 1.0, double amin = 1e-10, double top_db = 80.0);

}  // namespace casg::audio
