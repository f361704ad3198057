"""Fixtures of the casg bindings' tests: the casg binary (CASG_BINARY, set by ctest), the bundled
ZEGGS take, a seeded random casg-small model made by `casg init`, and 4 s of the take's speech.
Run from the build: ctest -R Python, or
  PYTHONPATH=build/python CASG_BINARY=build/casg /usr/bin/python3 -m pytest python/tests"""
import os
import pathlib
import subprocess
import wave

import numpy as np
import pytest

import casg

SOURCE_DIR = pathlib.Path(os.environ.get("CASG_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
ZEGGS = SOURCE_DIR / "data" / "zeggs" / "067_Speech_2_x_1_0"
ZEGGS_BVH, ZEGGS_WAV = ZEGGS.with_suffix(".bvh"), ZEGGS.with_suffix(".wav")
TEST_DATA = SOURCE_DIR / "tests" / "data"


def run_casg(*args):
    """Runs the casg binary; returns its CompletedProcess (output as text, never raises)."""
    binary = os.environ.get("CASG_BINARY")
    assert binary, "CASG_BINARY must name the built casg binary (ctest sets it)"
    return subprocess.run([binary, *map(str, args)], capture_output=True, text=True)


def write_wav16(path, pcm, rate):
    """16-bit PCM WAV: what the CLI reads back equals casg.load_audio(path) exactly."""
    pcm16 = np.round(np.clip(pcm, -1, 1) * 32767).astype("<i2")
    with wave.open(str(path), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(rate)
        w.writeframes(pcm16.tobytes())


@pytest.fixture(scope="session")
def model_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("model") / "small"
    r = run_casg("init", "--preset", "casg-small", "--skeleton", ZEGGS_BVH, "--seed", 1, "--out", out)
    assert r.returncode == 0, r.stdout + r.stderr
    return out


@pytest.fixture(scope="session")
def speech(tmp_path_factory):
    """(path of a 4 s 16 kHz WAV from the take, its samples as casg reads them)."""
    pcm, rate = casg.load_audio(ZEGGS_WAV, 16000)
    path = tmp_path_factory.mktemp("audio") / "speech4s.wav"
    write_wav16(path, pcm[20 * rate:24 * rate], rate)
    samples, got_rate = casg.load_audio(path)
    assert got_rate == 16000
    return path, samples


def load_untrained(model_dir, device):
    with pytest.warns(UserWarning, match="untrained"):
        return casg.Model(model_dir, device=device)


@pytest.fixture(scope="session")
def vulkan_model(model_dir):
    return load_untrained(model_dir, "vulkan")


@pytest.fixture(scope="session")
def cpu_model(model_dir):
    return load_untrained(model_dir, "cpu")
