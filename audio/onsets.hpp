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

}  // namespace casg::audio
