"""tools/make_synthetic_gestures.py, the learnability benchmark's data: strokes start 50 ms after
each stressed syllable and nowhere else, stressed syllables are the loud ones, a seed fixes every
take, both layouts are read by `casg data prepare`, and bad options get one line."""
import importlib.util
import subprocess
import sys

import numpy as np

from conftest import SOURCE_DIR, run_casg

TOOL = SOURCE_DIR / "tools" / "make_synthetic_gestures.py"
spec = importlib.util.spec_from_file_location("make_synthetic_gestures", TOOL)
tool = importlib.util.module_from_spec(spec)
spec.loader.exec_module(tool)


def make(out, *args):
    return subprocess.run([sys.executable, TOOL, "--out", out, *map(str, args)], capture_output=True, text=True)


def upper_body():
    joints, pose = tool.read_skeleton(sorted((SOURCE_DIR / "data/zeggs").glob("*.bvh"))[0])
    return tool.reduced(joints, set(tool.UPPER_BODY)), pose


def test_a_stroke_starts_50_ms_after_a_stressed_onset_and_only_there():
    joints, pose = upper_body()
    fps, onset = 120, 1.0
    stressed = [[[0.5, 0.2, False], [0.75, 0.2, False], [onset, 0.2, True], [1.25, 0.2, False]]]
    calm = [[[s, n, False] for s, n, _ in stressed[0]]]
    # The same draws (sway, then the phrase's form) with and without the stress: the difference
    # is the stroke alone.
    with_stroke = tool.motion(np.random.default_rng(3), joints, pose, stressed, 4.0, fps)
    without = tool.motion(np.random.default_rng(3), joints, pose, calm, 4.0, fps)
    moved = np.abs(with_stroke - without).max(axis=1)
    t = np.arange(len(moved)) / fps
    start, end = onset + tool.STROKE_DELAY, onset + tool.STROKE_DELAY + tool.STROKE_SECONDS
    assert moved[t <= start + 1e-9].max() == 0
    assert moved[t >= end - 1e-9].max() < 1e-9
    assert moved[np.abs(t - (start + end) / 2) < 0.01].min() > 5  # degrees at the stroke's peak
    # Only the arms' shoulder, elbow and wrist stroke.
    arms = {side + name for side in ("Left", "Right") for name in tool.ARM_JOINTS}
    columns = [j.name for j in joints for _ in j.channels]
    for name, m in zip(columns, np.abs(with_stroke - without).max(axis=0)):
        assert name in arms or m == 0, name


def test_stressed_syllables_are_the_loud_ones():
    rng = np.random.default_rng(4)
    plist = tool.phrases(rng, 30.0)
    audio = tool.speech(rng, plist, 30.0, 16000)
    rms = {True: [], False: []}
    for syl in plist:
        assert any(s for _, _, s in syl)  # every phrase has a stress
        for onset, length, s in syl:
            a = int(onset * 16000)
            rms[s].append(np.sqrt(np.mean(audio[a:a + int(length * 16000)] ** 2)))
    assert min(rms[True]) > 2 * max(rms[False])


def test_a_seed_fixes_every_take_whatever_the_count(tmp_path):
    assert make(tmp_path / "a", "--takes", 2, "--seconds", 4, "--seed", 7, "--upper-body").returncode == 0
    assert make(tmp_path / "b", "--takes", 1, "--seconds", 4, "--seed", 7, "--upper-body").returncode == 0
    assert make(tmp_path / "c", "--takes", 1, "--seconds", 4, "--seed", 8, "--upper-body").returncode == 0
    for ext in ("bvh", "wav"):
        first = (tmp_path / "a" / f"synthetic_000.{ext}").read_bytes()
        assert first == (tmp_path / "b" / f"synthetic_000.{ext}").read_bytes()
        assert first != (tmp_path / "c" / f"synthetic_000.{ext}").read_bytes()
        assert first != (tmp_path / "a" / f"synthetic_001.{ext}").read_bytes()
    # --form-seed redraws the motion the audio does not decide and keeps the speech.
    assert make(tmp_path / "f", "--takes", 1, "--seconds", 4, "--seed", 7, "--upper-body", "--form-seed", 1).returncode == 0
    assert (tmp_path / "f/synthetic_000.wav").read_bytes() == (tmp_path / "b/synthetic_000.wav").read_bytes()
    assert (tmp_path / "f/synthetic_000.bvh").read_bytes() != (tmp_path / "b/synthetic_000.bvh").read_bytes()


def test_both_layouts_prepare(tmp_path):
    # Two 8 s takes and their mirrors, at the model's 30 fps (the beat layout's 120 resampled).
    for layout, flags in (("zeggs", []), ("beat", ["--upper-body"])):
        r = make(tmp_path / layout, "--takes", 2, "--seconds", 8, "--layout", layout, *flags)
        assert r.returncode == 0, r.stderr
        r = run_casg("data", "prepare", "--data", tmp_path / layout, "--out", tmp_path / f"{layout}.cache",
                     "--val-seconds", 1, "--quiet")
        assert r.returncode == 0, r.stdout + r.stderr
        assert "2 take(s), 4 clip(s) with mirrors, 960 frames" in r.stdout, r.stdout
    assert sorted(p.suffix for p in (tmp_path / "beat" / "1").iterdir()) == [".TextGrid", ".bvh", ".wav"]


def test_bad_options_get_one_line(tmp_path):
    (tmp_path / "file").write_text("x")
    for args, want in ((["--takes", 0], "--takes 0: expected at least 1"),
                       (["--seconds", 1], "--seconds 1: expected at least 2"),
                       ([], "not a folder")):
        r = make(tmp_path / ("file" if not args else "out"), *args)
        assert r.returncode != 0
        assert r.stderr.count("\n") == 1 and want in r.stderr, r.stderr
