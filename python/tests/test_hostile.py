"""Issue 31 at the Python entry points: arrays a careless caller passes. Arrays of real numbers of
any dtype and strides are converted once (the result equals the float32 C-contiguous one); arrays
that are not real numbers, larger than the input limit, empty, or holding NaN or inf are refused
with an error naming the argument."""
import os
import subprocess
import sys

import numpy as np
import pytest

import casg


@pytest.fixture(scope="module")
def frames(cpu_model, speech):
    return cpu_model.generate(speech[1][:16000], 16000)


@pytest.mark.parametrize("dtype", [np.complex64, np.bool_, object])
def test_arrays_that_are_not_real_numbers_are_refused(cpu_model, speech, frames, dtype):
    pcm = speech[1][:16000].astype(dtype)
    with pytest.raises(TypeError, match=r"pcm: expected a numeric array \(an integer or float dtype\), got dtype"):
        cpu_model.generate(pcm, 16000)
    with pytest.raises(TypeError, match="frames: expected a numeric array"):
        cpu_model.to_bvh(frames.astype(dtype))


def test_strided_and_other_dtypes_are_converted_once(cpu_model, frames):
    want = cpu_model.to_bvh(frames)
    fortran = np.asfortranarray(frames.astype(np.float64))
    assert not fortran.flags.c_contiguous
    np.testing.assert_array_equal(cpu_model.to_bvh(fortran).values, want.values)
    wide = np.repeat(frames, 2, axis=1)[:, ::2]  # a strided view of the same values
    np.testing.assert_array_equal(cpu_model.to_bvh(wide).values, want.values)


def test_huge_arrays_are_refused_before_any_copy(cpu_model, frames, speech):
    # A broadcast view costs no memory; converting it would take 4 TB.
    huge = np.broadcast_to(np.float32(0), (2**40,))
    with pytest.raises(ValueError, match=r"pcm: 1099511627776 values is more than the input limit"):
        cpu_model.generate(huge, 16000)
    with pytest.raises(ValueError, match="frames: .* values is more than the input limit"):
        cpu_model.to_bvh(np.broadcast_to(frames[:1], (2**32, frames.shape[1])))
    with pytest.raises(ValueError, match="pcm: .* input limit"):
        casg.mel(huge, 16000)


def test_the_input_limit_follows_casg_max_input_bytes(model_dir):
    # The limit is read once per process: a child with one above the model's files (13 MB) and
    # below 20 MB of PCM.
    code = ("import warnings, numpy as np, casg\n"
            "warnings.simplefilter('ignore')\n"
            f"m = casg.Model({str(model_dir)!r}, device='cpu')\n"
            "try:\n"
            "    m.generate(np.zeros(5_000_000, np.float32), 16000)\n"
            "except ValueError as e:\n"
            "    print(e)\n")
    env = dict(os.environ, CASG_MAX_INPUT_BYTES="16000000")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr
    assert "pcm: 5000000 values is more than the input limit of 16000000 bytes" in r.stdout, r.stdout


def test_non_finite_values_are_refused(cpu_model, speech, frames):
    pcm = speech[1][:16000].copy()
    pcm[9] = np.inf
    with pytest.raises(casg.Error, match=r"pcm: sample 9 .* is not finite"):
        cpu_model.generate(pcm, 16000)
    # float64 beyond float32's range becomes inf in the conversion, and is refused as such.
    with np.errstate(over="ignore"), pytest.raises(casg.Error, match=r"pcm: sample 3 .* is not finite"):
        cpu_model.generate(np.where(np.arange(16000) == 3, 1e300, 0.0), 16000)
    bad = frames.copy()
    bad[1, 2] = np.nan
    with pytest.raises(ValueError, match=r"frames\[1\]\[2\] is nan \(values must be finite\)"):
        cpu_model.to_bvh(bad)
    m = cpu_model.to_bvh(frames)
    values = m.values.copy()
    values[0, 4] = -np.inf
    with pytest.raises(ValueError, match=r"values\[0\]\[4\] is -inf"):
        m.with_values(values)


def test_zero_lengths_are_refused(cpu_model, frames):
    with pytest.raises(ValueError, match="pcm: the audio is empty"):
        cpu_model.generate(np.zeros(0, np.float32), 16000)
    with pytest.raises(ValueError, match=r"frames: no frames \(a BVH needs a frame\)"):
        cpu_model.to_bvh(frames[:0])
