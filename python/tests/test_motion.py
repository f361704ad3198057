"""casg.Motion, read_bvh, write_bvh: arrays, views, round trips, errors."""
import numpy as np
import pytest

import casg
from conftest import SOURCE_DIR, TEST_DATA, ZEGGS_BVH


@pytest.mark.parametrize("path", sorted((SOURCE_DIR / "data" / "zeggs").glob("*.bvh")))
def test_round_trip(path, tmp_path):
    m = casg.read_bvh(path)
    out = tmp_path / "copy.bvh"
    casg.write_bvh(out, m)
    back = casg.read_bvh(out)
    assert (back.frames, back.frame_time) == (m.frames, m.frame_time)
    assert back.joint_names == m.joint_names and back.parents == m.parents and back.channels == m.channels
    np.testing.assert_array_equal(back.offsets, m.offsets)
    np.testing.assert_array_equal(back.values, m.values)  # every value read back exactly
    assert out.read_text() == m.to_string()


def test_arrays():
    m = casg.read_bvh(ZEGGS_BVH)
    J = len(m.joint_names)
    assert J == 75 and m.parents[0] == -1 and all(p < j for j, p in enumerate(m.parents))
    assert m.values.shape == (m.frames, sum(len(c) for c in m.channels)) and m.values.dtype == np.float64
    assert m.offsets.shape == (J, 3) and m.rotations.shape == (m.frames, J, 3)
    # Every channel's value sits in rotations / positions at its joint and axis.
    col = 0
    for j, chans in enumerate(m.channels):
        for c in chans:
            axis = "XYZ".index(c[0])
            target = m.positions if c.endswith("position") else m.rotations
            np.testing.assert_array_equal(target[:, j, axis], m.values[:, col])
            col += 1
    has_pos = [any(c.endswith("position") for c in chans) for chans in m.channels]
    assert np.isnan(m.positions[:, [j for j in range(J) if not has_pos[j]]]).all()
    assert set(m.rotation_orders) <= {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"}


def test_world_positions_keep_bone_lengths():
    m = casg.read_bvh(ZEGGS_BVH)
    p = m.world_positions()[:50]
    for j, parent in enumerate(m.parents):
        if parent < 0 or any(c.endswith("position") for c in m.channels[j]):
            continue
        length = np.linalg.norm(p[:, j] - p[:, parent], axis=1)
        np.testing.assert_allclose(length, np.linalg.norm(m.offsets[j]), rtol=1e-9, atol=1e-9)


def test_values_is_a_view(tmp_path):
    m = casg.read_bvh(ZEGGS_BVH)
    v = m.values
    assert v.base is m and not v.flags.owndata and np.shares_memory(v, m.values)
    v[0, 0] += 12.5
    assert m.values[0, 0] == v[0, 0]
    casg.write_bvh(tmp_path / "edited.bvh", m)
    assert casg.read_bvh(tmp_path / "edited.bvh").values[0, 0] == v[0, 0]
    del m  # the view keeps the motion alive
    assert np.isfinite(v).all()


def test_with_values_and_copy():
    m = casg.read_bvh(ZEGGS_BVH)
    short = m.with_values(m.values[:10] * 1.0)
    assert short.frames == 10 and short.joint_names == m.joint_names
    np.testing.assert_array_equal(short.values, m.values[:10])
    c = m.copy()
    c.values[:] = 0
    assert m.values.any()
    c.frame_time = 1 / 60
    assert c.fps == pytest.approx(60)


def test_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such file"):
        casg.read_bvh(tmp_path / "missing.bvh")
    with pytest.raises(casg.Error, match=r"unknown_channel\.bvh:\d+: .*channel"):
        casg.read_bvh(TEST_DATA / "bvh" / "unknown_channel.bvh")
    m = casg.read_bvh(ZEGGS_BVH)
    with pytest.raises(ValueError, match="values: 3 channels a frame"):
        m.with_values(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="frame_time"):
        m.frame_time = 0
    with pytest.raises(casg.Error):
        casg.write_bvh(tmp_path / "no" / "such" / "dir" / "x.bvh", m)
