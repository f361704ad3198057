#pragma once
// Onset strength and onset detection as librosa (>= 0.10) computes them; BeatAlign's audio beats.
#include <vector>

#include "audio/mel.hpp"

namespace casg::audio {

struct OnsetParams {
  double sr = 22050;
  int hop = 512;
  int n_fft = 2048;
  int n_mels = 128;
  int lag = 1;
  bool center = true;
  PadMode pad_mode = PadMode::Constant;  // librosa >= 0.10; 0.8.0 padded with Reflect
  double fmax = -1;                      // < 0: sr / 2 (librosa >= 0.10); 0.8.0 fixed 11025 Hz
};

// librosa.onset.onset_strength(y, sr, hop_length): log-power mel (fmax sr/2, dB, top_db 80),
// positive difference at `lag`, mean over bands, left-padded by lag + n_fft // (2 hop) frames
// and cut to the mel frame count.
std::vector<float> onset_strength(const std::vector<float>& samples, const OnsetParams& p);
// The same from a dB spectrogram [frames, bands] (what onset_strength computes internally).
std::vector<float> onset_strength_db(const RowMatrix& db, int lag, int pad_frames, bool trim);

struct PeakPick {
  int pre_max, post_max, pre_avg, post_avg, wait;
  float delta;
};
// onset_detect's defaults: pre_max 0.03 sr // hop, post_max 1, pre_avg 0.10 sr // hop,
// post_avg 0.10 sr // hop + 1, wait 0.03 sr // hop, delta 0.07. Python's floor division, as in
// librosa's source (peak_pick's later ceil() has nothing left to round).
PeakPick onset_peak_params(double sr, int hop);

// librosa.util.peak_pick: x[n] is a peak when it equals max(x[n-pre_max : n+post_max]) and is
// >= mean(x[n-pre_avg : n+post_avg]) + delta (windows truncated at the ends); after a peak the
// next `wait` frames are skipped.
std::vector<int> peak_pick(const std::vector<float>& x, const PeakPick& p);

// librosa.onset.onset_detect(onset_envelope=env): normalise env to [0, 1], then peak_pick.
// Returns frame indices; an envelope that is all zero or not finite has no onsets.
std::vector<int> onset_detect(const std::vector<float>& envelope, double sr, int hop);

// librosa.onset.onset_backtrack(events, energy): each event moves to the nearest local minimum
// of `energy` at or before it; minima are frame 0 and the interior i with energy[i] <=
// energy[i-1] and energy[i] < energy[i+1].
std::vector<int> onset_backtrack(const std::vector<int>& events, const std::vector<float>& energy);

// onset_strength and librosa.feature.rms(S=|stft(y)|) of the same centred STFT (n_fft, hop,
// Hann, the params' padding): BEAT's BeatAlign backtracks its onsets to the RMS minimum. RMS per
// frame is sqrt(2 sum_k |S_k|^2 / n_fft^2) with the DC and (even n_fft) Nyquist bins halved.
struct StrengthAndRms {
  std::vector<float> envelope, rms;
};
StrengthAndRms onset_strength_and_rms(const std::vector<float>& samples, const OnsetParams& p);

}  // namespace casg::audio
