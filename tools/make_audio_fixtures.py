#!/usr/bin/env python3
"""Writes tests/data/audio/: two short audio files and librosa-equivalent reference features.

Run with Debian's python3 (numpy, scipy) and espeak-ng + sox on PATH:
    /usr/bin/python3 tools/make_audio_fixtures.py
References come from tools/librosa_reference.py (NumPy, float64, np.fft), not from casg.
"""
import json
import pathlib
import subprocess
import tempfile

import numpy as np
import scipy.io.wavfile

import librosa_reference as ref

OUT = pathlib.Path(__file__).resolve().parent.parent / "tests" / "data" / "audio"
SPEECH = "The first thing I like to do in the morning is go for a walk, then coffee."


def read_wav(path):
    sr, x = scipy.io.wavfile.read(path)
    x = x.astype(np.float32) / 32768.0  # libsndfile / soundfile scaling of 16-bit PCM
    if x.ndim == 2:
        x = x.mean(axis=1, dtype=np.float32)  # librosa.to_mono
    return sr, x


def make_speech(path):
    with tempfile.TemporaryDirectory() as tmp:
        raw = pathlib.Path(tmp) / "raw.wav"
        subprocess.run(["espeak-ng", "-s", "170", "-w", str(raw), SPEECH], check=True)
        subprocess.run(["sox", str(raw), "-r", "16000", "-c", "1", "-b", "16", str(path),
                        "trim", "0", "3.0", "pad", "0", "0.1"], check=True)


def make_stereo_clicks(path, sr=22050):
    # 1 s stereo: a quiet chord plus decaying clicks at 0.2, 0.45, 0.7 s (clear onsets).
    t = np.arange(sr) / sr
    left = 0.05 * (np.sin(2 * np.pi * 220 * t) + np.sin(2 * np.pi * 330 * t))
    right = 0.05 * np.sin(2 * np.pi * 440 * t)
    for onset in (0.2, 0.45, 0.7):
        k = t >= onset
        burst = 0.6 * np.exp(-(t[k] - onset) * 40) * np.sin(2 * np.pi * 1500 * (t[k] - onset))
        left[k] += burst
        right[k] += 0.5 * burst
    pcm = np.clip(np.stack([left, right], axis=1) * 32767, -32768, 32767).astype(np.int16)
    scipy.io.wavfile.write(path, sr, pcm)


def save(name, array):
    np.save(OUT / name, np.asarray(array, dtype=np.float32))


def onsets_json(y, sr, hop):
    env = ref.onset_strength(y, sr, hop=hop)
    frames = ref.onset_detect(env, sr, hop)
    return {"sr": sr, "hop": hop, "envelope": [float(v) for v in env],
            "frames": [int(f) for f in frames], "times": [float(f * hop / sr) for f in frames]}


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    make_speech(OUT / "speech_16k.wav")
    make_stereo_clicks(OUT / "clicks_22k_stereo.wav")

    sr, y = read_wav(OUT / "speech_16k.wav")
    casg = ref.melspectrogram(y, sr, n_fft=800, hop=200, n_mels=80, fmin=20, fmax=7600)
    save("speech_mel_casg.npy", casg)
    save("speech_mel_casg_db.npy", ref.power_to_db(casg))
    # Non-default corners: HTK scale, no norm, magnitude, short window, reflect padding.
    save("speech_mel_htk.npy", ref.melspectrogram(y, sr, n_fft=512, hop=160, win=400,
                                                  pad_mode="reflect", power=1.0, n_mels=40,
                                                  fmin=50, fmax=6000, htk=True, norm=None))
    # Odd n_fft, uncentred frames.
    save("speech_mel_odd.npy", ref.melspectrogram(y, sr, n_fft=801, hop=333, center=False,
                                                  n_mels=32))
    (OUT / "speech_onsets.json").write_text(json.dumps(onsets_json(y, sr, 512)) + "\n")

    sr, y = read_wav(OUT / "clicks_22k_stereo.wav")
    save("clicks_mel_default.npy", ref.melspectrogram(y, sr))  # every librosa default
    (OUT / "clicks_onsets.json").write_text(json.dumps(onsets_json(y, sr, 512)) + "\n")


if __name__ == "__main__":
    main()
