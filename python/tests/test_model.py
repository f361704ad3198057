"""casg.Model: generation's shape, determinism, devices, the CLI's frames, the GIL, errors."""
import threading
import time

import numpy as np
import pytest

import casg
from conftest import TEST_DATA, ZEGGS_BVH, load_untrained, run_casg, write_wav16

# Relative L2 difference allowed between the Vulkan and CPU frames of 4 s from the random
# casg-small model: float sums in another order, through 120 autoregressive steps. The C++
# pipeline tests' bound; lavapipe measures 1e-8 (docs/PYTHON.md).
CPU_VULKAN_TOLERANCE = 1e-5


def rel_err(a, b):
    return float(np.linalg.norm(a.astype(np.float64) - b) / np.linalg.norm(b.astype(np.float64)))


def test_properties(vulkan_model):
    m = vulkan_model
    assert (m.sample_rate, m.fps, m.joints, m.dims) == (16000, 30.0, 75, 15 + 15 * 75)
    assert m.device == "vulkan" and not m.trained
    assert m.config["preset"] == "casg-small"
    assert m.skeleton.joint_names == casg.read_bvh(ZEGGS_BVH).joint_names


def test_generate_shape_and_ownership(vulkan_model, speech):
    frames = vulkan_model.generate(speech[1], 16000)
    assert frames.shape == (120, vulkan_model.dims) and frames.dtype == np.float32
    assert np.isfinite(frames).all()
    # The array reads the C++ result in place: its base is the capsule that owns the vector.
    assert not frames.flags.owndata and type(frames.base).__name__ == "PyCapsule"
    assert frames.flags.c_contiguous and frames.flags.writeable


def test_deterministic_and_seeded(vulkan_model, speech):
    pcm = speech[1]
    np.testing.assert_array_equal(vulkan_model.generate(pcm, 16000), vulkan_model.generate(pcm, 16000))
    style = casg.read_bvh(ZEGGS_BVH)
    a = vulkan_model.generate(pcm, 16000, style, seed=1, temperature=1.0)
    b = vulkan_model.generate(pcm, 16000, style, seed=1, temperature=1.0)
    c = vulkan_model.generate(pcm, 16000, style, seed=2, temperature=1.0)
    np.testing.assert_array_equal(a, b)
    assert rel_err(c, a) > 1e-3
    # A path and the motion read from it are the same style.
    np.testing.assert_array_equal(vulkan_model.generate(pcm, 16000, str(ZEGGS_BVH), seed=1, temperature=1.0), a)


def test_cpu_agrees_with_vulkan(vulkan_model, cpu_model, speech):
    v = vulkan_model.generate(speech[1], 16000)
    c = cpu_model.generate(speech[1], 16000)
    assert c.shape == v.shape
    assert rel_err(v, c) < CPU_VULKAN_TOLERANCE


@pytest.mark.parametrize("device", ["vulkan", "cpu"])
def test_frames_equal_the_cli(model_dir, speech, tmp_path, device, vulkan_model, cpu_model):
    model = vulkan_model if device == "vulkan" else cpu_model
    cli = tmp_path / "cli.bvh"
    r = run_casg("generate", "--model", model_dir, "--audio", speech[0], "--out", cli, "--device", device)
    assert r.returncode == 0, r.stderr
    py = tmp_path / "py.bvh"
    casg.write_bvh(py, model.to_bvh(model.generate(speech[1], 16000)), decimals=6)
    assert py.read_text() == cli.read_text()


def test_resamples_as_the_cli(model_dir, speech, tmp_path, vulkan_model):
    # The same speech at 22050 Hz: the bindings resample it with the CLI's code.
    pcm22, rate = casg.load_audio(speech[0], 22050)
    wav = tmp_path / "speech22k.wav"
    write_wav16(wav, pcm22, rate)
    pcm22, _ = casg.load_audio(wav)
    cli = tmp_path / "cli.bvh"
    r = run_casg("generate", "--model", model_dir, "--audio", wav, "--out", cli)
    assert r.returncode == 0, r.stderr
    frames = vulkan_model.generate(pcm22, 22050)
    assert frames.shape[0] == 120
    assert vulkan_model.to_bvh(frames).to_string(6) == cli.read_text()


def test_input_conversions(vulkan_model, speech):
    pcm = speech[1]
    want = vulkan_model.generate(pcm, 16000)
    # float64 and a strided view are converted once; the result is the same.
    np.testing.assert_array_equal(vulkan_model.generate(pcm.astype(np.float64), 16000), want)
    doubled = np.repeat(pcm, 2)
    np.testing.assert_array_equal(vulkan_model.generate(doubled[::2], 16000), want)


def main_thread_gaps_during(generate, pcm):
    """Runs generate(pcm, 16000) on a thread; returns (its time, the main thread's longest stall)."""
    t = threading.Thread(target=generate, args=(pcm, 16000))
    # The clock starts before start(): a thread that held the GIL throughout would stall the main
    # thread inside start() (checked against ctypes.PyDLL's usleep, which holds it: a 1 s gap).
    start = last = time.perf_counter()
    longest = 0.0
    t.start()
    while True:
        now = time.perf_counter()
        longest, last = max(longest, now - last), now
        if not t.is_alive():
            break
    elapsed = time.perf_counter() - start
    t.join()
    return elapsed, longest


def test_generation_releases_the_gil(cpu_model, speech):
    # The speech is made longer until its generation takes long enough to tell a stall from the
    # scheduler's noise on this machine (24 s of speech took 0.8 s here and 0.2 s on CI).
    for tiles in (6, 24, 96):
        elapsed, longest = main_thread_gaps_during(cpu_model.generate, np.tile(speech[1], tiles))
        if elapsed > 0.2:
            break
    assert elapsed > 0.2, f"{4 * tiles} s of speech took only {elapsed:.3f} s: too short to tell"
    assert longest < 0.5 * elapsed, f"the main thread stalled {longest:.3f} s of {elapsed:.3f} s"


def test_threads_give_the_serial_results(model_dir, cpu_model, vulkan_model, speech):
    # Two calls on one model queue on its lock; another CPU model runs beside them; Vulkan models
    # take turns on the device.
    pcm = speech[1]
    other = load_untrained(model_dir, "cpu")
    models = [cpu_model, cpu_model, other, vulkan_model, vulkan_model]
    want = {id(m): m.generate(pcm, 16000) for m in models}
    got = [None] * len(models)

    def run(k):
        got[k] = models[k].generate(pcm, 16000)

    threads = [threading.Thread(target=run, args=(k,)) for k in range(len(models))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for m, g in zip(models, got):
        np.testing.assert_array_equal(g, want[id(m)])


def test_audio_features_are_the_log_mel_at_the_motion_rate(cpu_model, speech):
    pcm = speech[1]
    f = cpu_model.audio_features(pcm, 16000)
    assert f.shape == (120, 81) and f.dtype == np.float32 and type(f.base).__name__ == "PyCapsule"
    # 80 STFT frames a second resampled to 30: motion frame 3k sits on STFT frame 8k, where the
    # row is ln(max(mel, 1e-10)) of casg.mel with the model's settings (then the log energy).
    log_mel = np.log(np.maximum(casg.mel(pcm, 16000, **casg.CASG_MEL), 1e-10))
    np.testing.assert_allclose(f[::3, :80], log_mel[::8][:40], atol=1e-5)
    # At another rate the PCM is resampled first, as generate() does.
    pcm22, _ = casg.load_audio(speech[0], 22050)
    assert cpu_model.audio_features(pcm22, 22050).shape == (120, 81)


def test_to_bvh(vulkan_model, speech):
    frames = vulkan_model.generate(speech[1], 16000)
    motion = vulkan_model.to_bvh(frames)
    assert motion.frames == 120 and motion.fps == pytest.approx(30.0)
    assert motion.joint_names == vulkan_model.skeleton.joint_names


def test_wavlm_branch_equals_the_cli(model_dir, speech, tmp_path):
    # A model with the high-level branch, on the WavLM tests' small random WavLM.
    wavlm = TEST_DATA / "model" / "wavlm_base"
    out = tmp_path / "w"
    r = run_casg("init", "--preset", "casg-small", "--skeleton", ZEGGS_BVH, "--seed", 4, "--wavlm", wavlm, "--out", out)
    assert r.returncode == 0, r.stderr
    wav = tmp_path / "1s.wav"
    write_wav16(wav, speech[1][:16000], 16000)
    cli = tmp_path / "cli.bvh"
    r = run_casg("generate", "--model", out, "--audio", wav, "--out", cli, "--device", "cpu")
    assert r.returncode == 0, r.stderr
    model = load_untrained(out, "cpu")
    frames = model.generate(casg.load_audio(wav)[0], 16000)
    assert model.to_bvh(frames).to_string(6) == cli.read_text()
    with pytest.raises(FileNotFoundError):
        casg.Model(out, device="cpu", wavlm=tmp_path / "no-such-dir")
    with pytest.raises(casg.Error, match="has no WavLM branch"):
        casg.Model(model_dir, device="cpu", wavlm=wavlm)


def test_untrained_model_warns(model_dir):
    with pytest.warns(UserWarning, match="untrained .* the motion is noise"):
        casg.Model(model_dir, device="cpu")


def test_errors(model_dir, vulkan_model, speech, tmp_path):
    pcm = speech[1]
    with pytest.raises(FileNotFoundError, match="no such file"):
        casg.Model(tmp_path / "nowhere")
    with pytest.raises(ValueError, match="device 'gpu': expected vulkan or cpu"):
        casg.Model(model_dir, device="gpu")
    with pytest.raises(casg.Error, match="config.json"):
        casg.Model(tmp_path)  # a folder that is not a model
    with pytest.raises(ValueError, match="pcm: expected a 1-D array, got 2-D"):
        vulkan_model.generate(pcm.reshape(2, -1), 16000)
    with pytest.raises(TypeError, match="pcm: expected a numeric array"):
        vulkan_model.generate("speech.wav", 16000)
    with pytest.raises(ValueError, match="pcm: the audio is empty"):
        vulkan_model.generate(np.zeros(0, np.float32), 16000)
    with pytest.raises(casg.Error, match="pcm: the audio is too short"):
        vulkan_model.generate(pcm[:100], 16000)
    with pytest.raises(casg.Error, match="pcm: sample rate 100 Hz is outside"):
        vulkan_model.generate(pcm, 100)
    bad = pcm.copy()
    bad[5] = np.nan
    with pytest.raises(casg.Error, match=r"pcm: sample 5 .* is not finite"):
        vulkan_model.generate(bad, 16000)
    with pytest.raises(casg.Error, match="style"):
        vulkan_model.generate(pcm, 16000, str(TEST_DATA / "bvh" / "good.bvh"))
    with pytest.raises(FileNotFoundError):
        vulkan_model.generate(pcm, 16000, str(tmp_path / "missing.bvh"))
    with pytest.raises(ValueError, match="frames: 3 values a frame"):
        vulkan_model.to_bvh(np.zeros((4, 3), np.float32))
    # casg.Error is both: a bad input and a failure of the library.
    assert issubclass(casg.Error, ValueError) and issubclass(casg.Error, RuntimeError)
