"""Independent NumPy re-implementation of the librosa functions casg must match.

librosa is not installable here, so these follow librosa's published algorithms (0.10.x):
stft (periodic Hann, pad_center, centred framing with np.pad), filters.mel (Slaney/HTK scale,
Slaney area norm), power_to_db, onset.onset_strength and util.peak_pick. Everything runs in
float64 with np.fft.rfft, so it shares no code path with the C++ (DFT-as-GEMM, float32).
onset_backtrack, rms (from a magnitude spectrogram) and frames_to_time follow librosa 0.8.0, the
version BEAT_2022 pins; onset_strength's pad_mode / fmax reproduce 0.8.0 ('reflect', 11025 Hz).
"""
import numpy as np


def hz_to_mel(f, htk=False):
    f = np.asanyarray(f, dtype=np.float64)
    if htk:
        return 2595.0 * np.log10(1.0 + f / 700.0)
    f_sp = 200.0 / 3
    mels = f / f_sp
    min_log_hz, min_log_mel, logstep = 1000.0, 1000.0 / f_sp, np.log(6.4) / 27.0
    return np.where(f >= min_log_hz, min_log_mel + np.log(np.maximum(f, 1e-30) / min_log_hz) / logstep, mels)


def mel_to_hz(m, htk=False):
    m = np.asanyarray(m, dtype=np.float64)
    if htk:
        return 700.0 * (10.0 ** (m / 2595.0) - 1.0)
    f_sp = 200.0 / 3
    min_log_hz, min_log_mel, logstep = 1000.0, 1000.0 / f_sp, np.log(6.4) / 27.0
    return np.where(m >= min_log_mel, min_log_hz * np.exp(logstep * (m - min_log_mel)), f_sp * m)


def mel_filterbank(sr, n_fft, n_mels=128, fmin=0.0, fmax=None, htk=False, norm="slaney"):
    fmax = sr / 2 if fmax is None else fmax
    fftfreqs = np.fft.rfftfreq(n_fft, 1.0 / sr)
    mel_f = mel_to_hz(np.linspace(hz_to_mel(fmin, htk), hz_to_mel(fmax, htk), n_mels + 2), htk)
    fdiff = np.diff(mel_f)
    ramps = np.subtract.outer(mel_f, fftfreqs)
    w = np.zeros((n_mels, len(fftfreqs)))
    for i in range(n_mels):
        lower = -ramps[i] / fdiff[i]
        upper = ramps[i + 2] / fdiff[i + 1]
        w[i] = np.maximum(0, np.minimum(lower, upper))
    if norm == "slaney":
        w *= (2.0 / (mel_f[2:n_mels + 2] - mel_f[:n_mels]))[:, None]
    return w


def hann_window(win, n_fft):
    n = np.arange(win)
    w = 0.5 - 0.5 * np.cos(2 * np.pi * n / win)  # periodic (fftbins=True)
    lpad = (n_fft - win) // 2
    return np.pad(w, (lpad, n_fft - win - lpad))


def stft_power(y, n_fft=2048, hop=512, win=None, center=True, pad_mode="constant", power=2.0):
    y = np.asarray(y, dtype=np.float64)
    window = hann_window(win or n_fft, n_fft)
    if center:
        y = np.pad(y, (n_fft // 2, n_fft // 2), mode=pad_mode)
    frames = 1 + (len(y) - n_fft) // hop
    idx = np.arange(n_fft)[None, :] + hop * np.arange(frames)[:, None]
    spec = np.fft.rfft(y[idx] * window[None, :], axis=1)  # [frames, bins]
    return np.abs(spec) ** power


def melspectrogram(y, sr, n_fft=2048, hop=512, win=None, center=True, pad_mode="constant",
                   power=2.0, n_mels=128, fmin=0.0, fmax=None, htk=False, norm="slaney"):
    """[frames, n_mels] (librosa's [n_mels, frames] transposed)."""
    S = stft_power(y, n_fft, hop, win, center, pad_mode, power)
    return S @ mel_filterbank(sr, n_fft, n_mels, fmin, fmax, htk, norm).T


def power_to_db(S, ref=1.0, amin=1e-10, top_db=80.0):
    log_spec = 10.0 * np.log10(np.maximum(amin, S)) - 10.0 * np.log10(max(amin, ref))
    if top_db is not None:
        log_spec = np.maximum(log_spec, log_spec.max() - top_db)
    return log_spec


def onset_strength(y, sr, hop=512, n_fft=2048, lag=1, n_mels=128, pad_mode="constant", fmax=None):
    """0.10 defaults; librosa 0.8.0 is pad_mode="reflect", fmax=11025.0 (whatever sr is)."""
    fmax = 0.5 * sr if fmax is None else fmax
    S = power_to_db(melspectrogram(y, sr, n_fft=n_fft, hop=hop, pad_mode=pad_mode, n_mels=n_mels, fmax=fmax))
    env = np.maximum(0.0, S[lag:] - S[:-lag]).mean(axis=1)
    pad = lag + n_fft // (2 * hop)
    return np.concatenate([np.zeros(pad), env])[: S.shape[0]]


def peak_pick(x, pre_max, post_max, pre_avg, post_avg, delta, wait):
    """librosa.util.peak_pick as of 0.10 (the greedy per-frame loop)."""
    n_x, peaks, n = len(x), [], 0
    while n < n_x:
        mx = x[max(0, n - pre_max):min(n + post_max, n_x)].max()
        avg = x[max(0, n - pre_avg):min(n + post_avg, n_x)].mean()
        if x[n] == mx and x[n] >= avg + delta:
            peaks.append(n)
            n += wait + 1
        else:
            n += 1
    return np.array(peaks, dtype=int)


def onset_detect(env, sr, hop=512):
    env = np.asarray(env, dtype=np.float64)
    env = env - env.min()
    env = env / (env.max() + np.finfo(np.float32).tiny)
    if not env.any():
        return np.array([], dtype=int)
    # librosa's defaults use Python floor division on floats.
    return peak_pick(env, pre_max=int(0.03 * sr // hop), post_max=1, pre_avg=int(0.10 * sr // hop),
                     post_avg=int(0.10 * sr // hop) + 1, delta=0.07, wait=int(0.03 * sr // hop))


def onset_backtrack(events, energy):
    """librosa 0.8.0 onset.onset_backtrack: each event moves to the last local minimum of energy at
    or before it. Minima: interior i with e[i] <= e[i-1] and e[i] < e[i+1], plus frame 0."""
    e = np.asarray(energy)
    minima = np.unique(np.concatenate([[0], 1 + np.flatnonzero((e[1:-1] <= e[:-2]) & (e[1:-1] < e[2:]))]))
    return minima[np.searchsorted(minima, np.asarray(events), side="right") - 1].astype(int)


def rms_from_magnitude(S, frame_length=2048):
    """librosa.feature.rms(S=S) for S = |stft| laid out [frames, bins]: DC and (even n_fft) Nyquist
    bins count half, rms = sqrt(2 * sum |S|^2 / frame_length^2)."""
    x = np.abs(np.asarray(S, dtype=np.float64)) ** 2
    x[:, 0] *= 0.5
    if frame_length % 2 == 0:
        x[:, -1] *= 0.5
    return np.sqrt(2.0 * x.sum(axis=1) / frame_length ** 2)


def frames_to_time(frames, sr=22050, hop=512):
    """librosa.frames_to_time without n_fft: frame * hop / sr (defaults are librosa's)."""
    return np.asarray(frames) * hop / float(sr)
