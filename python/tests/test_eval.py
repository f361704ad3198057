"""The eval metrics: known inputs, and casg.evaluate equal to `casg eval --json`."""
import json
import math

import numpy as np
import pytest
import scipy.linalg

import casg
from conftest import ZEGGS_BVH, ZEGGS_WAV, run_casg, write_wav16


def test_frechet_distance_known_sets():
    rng = np.random.default_rng(3)
    a = rng.normal(size=(400, 5))
    b = rng.normal(size=(300, 5)) * 1.5 + 0.7
    assert casg.frechet_distance(a, a) == pytest.approx(0, abs=1e-9)
    # The FID formula, with scipy's matrix square root.
    ca, cb = np.cov(a, rowvar=False), np.cov(b, rowvar=False)
    want = np.sum((a.mean(0) - b.mean(0)) ** 2) + np.trace(ca + cb - 2 * scipy.linalg.sqrtm(ca @ cb).real)
    assert casg.frechet_distance(a, b) == pytest.approx(want, rel=1e-9)
    assert casg.frechet_distance(a.astype(np.float32), b.astype(np.float32)) == pytest.approx(want, rel=1e-5)
    with pytest.raises(ValueError, match="b: 4 features where a has 5"):
        casg.frechet_distance(a, b[:, :4])
    with pytest.raises(casg.Error, match="a"):
        casg.frechet_distance(a[:1], b)  # one sample: no covariance


def test_gahr_known_beats():
    assert casg.gahr([1.0], [1.0, 1.3]) == pytest.approx((1 + math.exp(-0.09 / (2 * 0.09))) / 2)
    assert casg.gahr([], [1.0]) == 0
    with pytest.raises(casg.Error):
        casg.gahr([1.0], [])


def test_motion_stats_of_a_steady_walk():
    # Every joint carried 1 cm a frame along X, nothing turning: 30 cm/s, no jerk, never frozen.
    m = casg.read_bvh(ZEGGS_BVH)
    values = np.zeros((90, m.values.shape[1]))
    x = m.channels[0].index("Xposition")
    values[:, x] = np.arange(90)
    s = casg.motion_stats(m.with_values(values))
    assert s["speed"] == pytest.approx(30.0, rel=1e-9)
    assert s["jerk"] == pytest.approx(0.0, abs=1e-6)
    assert s["root_drift"] == pytest.approx(0.89, rel=1e-9)  # 89 cm, in metres
    assert s["frozen"] == 0 and s["frozen_longest"] == 0
    with pytest.raises(casg.Error, match="NoSuchJoint"):
        casg.motion_stats(m, joints=["NoSuchJoint"])


@pytest.fixture(scope="module")
def clip10s(tmp_path_factory):
    """The take's first 10 s: WAV, reference BVH, and a "generated" motion (the reference 1 s late)."""
    d = tmp_path_factory.mktemp("eval")
    pcm, rate = casg.load_audio(ZEGGS_WAV, 16000)
    write_wav16(d / "a.wav", pcm[:10 * rate], rate)
    ref = casg.read_bvh(ZEGGS_BVH)
    ref = ref.with_values(ref.values[:round(10 * ref.fps)])
    gen = ref.with_values(np.roll(ref.values, round(ref.fps), axis=0))
    casg.write_bvh(d / "ref.bvh", ref)
    casg.write_bvh(d / "gen.bvh", gen)
    return d


def test_evaluate_equals_the_cli(clip10s):
    d = clip10s
    r = run_casg("eval", "--audio", d / "a.wav", "--motion", d / "gen.bvh", "--reference", d / "ref.bvh",
                 "--json", d / "cli.json")
    assert r.returncode == 0, r.stderr
    cli = json.loads((d / "cli.json").read_text())
    got = casg.evaluate(str(d / "a.wav"), str(d / "gen.bvh"), str(d / "ref.bvh"))
    assert got == cli
    # The motion is the reference rolled by 1 s: its score is the reference's 1 s control.
    emage = got["beat_align"]["emage"]
    assert emage["generated"]["score"] == pytest.approx(emage["reference"]["delayed"]["1"], rel=1e-12)
    assert 0 < emage["generated"]["score"] < 1
    # In memory: PCM and casg.Motion objects give the same numbers; only the names differ.
    pcm, rate = casg.load_audio(d / "a.wav")
    mem = casg.evaluate(pcm, casg.read_bvh(d / "gen.bvh"), casg.read_bvh(d / "ref.bvh"), sample_rate=rate)
    assert (mem["audio"], mem["motion"], mem["reference"]) == ("audio", "motion", "reference")
    names = ("audio", "motion", "reference")
    assert {k: v for k, v in mem.items() if k not in names} == {k: v for k, v in cli.items() if k not in names}


def test_evaluate_errors(clip10s):
    d = clip10s
    with pytest.raises(ValueError, match="sample_rate: needed with PCM"):
        casg.evaluate(np.zeros(16000, np.float32), str(d / "gen.bvh"))
    with pytest.raises(FileNotFoundError):
        casg.evaluate(str(d / "missing.wav"), str(d / "gen.bvh"))
    with pytest.raises(casg.Error, match="--segment"):
        casg.evaluate(str(d / "a.wav"), str(d / "gen.bvh"), segment="5")
