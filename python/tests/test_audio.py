"""casg.load_audio and casg.mel against the committed librosa goldens."""
import math

import numpy as np
import pytest

import casg
from conftest import TEST_DATA

SPEECH = TEST_DATA / "audio" / "speech_16k.wav"


def test_load_audio_and_resample():
    pcm, rate = casg.load_audio(SPEECH)
    assert rate == 16000 and pcm.dtype == np.float32 and pcm.ndim == 1
    assert type(pcm.base).__name__ == "PyCapsule"
    up, up_rate = casg.load_audio(SPEECH, 22050)
    assert up_rate == 22050 and len(up) == math.ceil(len(pcm) * 22050 / 16000)


def test_mel_matches_librosa_golden():
    pcm, rate = casg.load_audio(SPEECH)
    mel = casg.mel(pcm, rate, **casg.CASG_MEL)
    want = np.load(TEST_DATA / "audio" / "speech_mel_casg.npy")
    assert mel.shape == want.shape == (1 + len(pcm) // 200, 80) and mel.dtype == np.float32
    assert np.abs(mel - want).max() / np.abs(want).max() < 2e-6
    db = casg.mel(pcm, rate, **casg.CASG_MEL, db=True)
    assert np.abs(db - np.load(TEST_DATA / "audio" / "speech_mel_casg_db.npy")).max() < 0.02
    assert type(mel.base).__name__ == "PyCapsule"


def test_mel_defaults_are_librosas():
    pcm, rate = casg.load_audio(SPEECH)
    mel = casg.mel(pcm, rate)
    assert mel.shape == (1 + len(pcm) // 512, 128)
    # A strided or float64 array is converted once and gives the same spectrogram.
    np.testing.assert_array_equal(casg.mel(np.repeat(pcm, 2)[::2], rate), mel)
    np.testing.assert_array_equal(casg.mel(pcm.astype(np.float64), rate), mel)


def test_mel_errors():
    pcm = np.zeros(4000, np.float32)
    with pytest.raises(ValueError, match="pcm: expected a 1-D array"):
        casg.mel(pcm.reshape(2, -1), 16000)
    with pytest.raises(ValueError, match="pad_mode 'wrap'"):
        casg.mel(pcm, 16000, pad_mode="wrap")
    with pytest.raises(casg.Error, match="n_fft"):
        casg.mel(pcm, 16000, n_fft=1)
    with pytest.raises(FileNotFoundError):
        casg.load_audio(TEST_DATA / "audio" / "missing.wav")
