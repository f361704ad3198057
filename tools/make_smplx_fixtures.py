#!/usr/bin/env python3
"""Writes a synthetic SMPL-X body model and golden joint positions from smplx's own code:

  tests/data/motion/smplx_synthetic.npz   a stand-in for SMPLX_NEUTRAL_2020.npz (which cannot
                                          ship: its licence) with the real file's key names and
                                          shapes except the vertex count (40, not 10475):
                                          v_template [V, 3], shapedirs [V, 3, 400] (300 shape +
                                          100 expression), J_regressor [55, V] (rows summing to
                                          1), kintree_table [2, 55] (SMPL-X's tree, the root's
                                          parent 2^32 - 1 as SMPL's pickles store it), and
                                          members casg does not read (f, weights, posedirs,
                                          gender as a string), written np.savez_compressed
                                          (deflated members).
  tests/data/motion/smplx_golden.json     the world joint positions (metres, model order) of
                                          the first 12 frames of data/beat2/2_scott_0_1_1.npz on
                                          that model shaped by the take's betas: smplx's lbs.py
                                          blend_shapes + vertices2joints + batch_rodrigues +
                                          batch_rigid_transform, then + trans, as its SMPLX
                                          layer poses joints.

    git --git-dir=SMPLX.git show 1265df7:smplx/lbs.py > SCRATCH/smplx/lbs.py
    git --git-dir=SMPLX.git show 1265df7:smplx/utils.py > SCRATCH/smplx/utils.py
    touch SCRATCH/smplx/__init__.py
    /usr/bin/python3 tools/make_smplx_fixtures.py SCRATCH     # Debian python3-torch

The committed fixtures came from vchoutas/smplx at 1265df7ba545e8b00f72e7c557c766e15c71632f,
computed in float64 from the model's float32 arrays.
"""
import json
import pathlib
import sys

import numpy as np
import torch

ROOT = pathlib.Path(__file__).resolve().parent.parent
OUT = ROOT / "tests" / "data" / "motion"
TAKE = ROOT / "data" / "beat2" / "2_scott_0_1_1.npz"
# SMPL-X's kinematic tree (kintree_table[0] of the released models).
PARENTS = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 15, 15, 15,
           20, 25, 26, 20, 28, 29, 20, 31, 32, 20, 34, 35, 20, 37, 38,
           21, 40, 41, 21, 43, 44, 21, 46, 47, 21, 49, 50, 21, 52, 53]
V, COMPONENTS, FRAMES = 40, 400, 12


def main():
    sys.path.insert(0, sys.argv[1])
    from smplx import lbs

    rng = np.random.default_rng(7)
    # float32, as the golden values are computed from exactly what the file holds
    v_template = (rng.uniform(-0.5, 0.5, (V, 3)) * [0.4, 1.0, 0.2] + [0, 0.3, 0]).astype(np.float32)
    shapedirs = rng.normal(0, 0.002, (V, 3, COMPONENTS)).astype(np.float32)
    regressor = rng.uniform(0, 1, (55, V)) * (rng.uniform(0, 1, (55, V)) < 0.2)
    regressor[:, 0] += 1e-3  # no empty row
    regressor = (regressor / regressor.sum(axis=1, keepdims=True)).astype(np.float32)
    kintree = np.array([[4294967295] + PARENTS[1:], list(range(55))], dtype=np.int64)
    OUT.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(
        OUT / "smplx_synthetic.npz", v_template=v_template, shapedirs=shapedirs,
        J_regressor=regressor, kintree_table=kintree,
        f=rng.integers(0, V, (20, 3)).astype(np.int32), weights=np.zeros((V, 55), np.float32),
        posedirs=np.zeros((V, 3, 486), np.float32), gender=np.array("neutral"))

    take = np.load(TAKE)
    betas = torch.tensor(take["betas"][:300], dtype=torch.float64)[None]
    poses = torch.tensor(take["poses"][:FRAMES], dtype=torch.float64)
    trans = torch.tensor(take["trans"][:FRAMES], dtype=torch.float64)
    v_shaped = torch.tensor(v_template, dtype=torch.float64)[None] + lbs.blend_shapes(
        betas, torch.tensor(shapedirs[:, :, :300], dtype=torch.float64))
    joints = lbs.vertices2joints(torch.tensor(regressor, dtype=torch.float64), v_shaped)  # [1, 55, 3]
    rot = lbs.batch_rodrigues(poses.reshape(-1, 3)).reshape(FRAMES, 55, 3, 3)
    parents = torch.tensor(PARENTS, dtype=torch.long)
    posed, _ = lbs.batch_rigid_transform(rot, joints.expand(FRAMES, -1, -1), parents)
    world = posed + trans[:, None, :]
    golden = {"source": "vchoutas/smplx 1265df7ba545e8b00f72e7c557c766e15c71632f lbs.py",
              "take": "data/beat2/2_scott_0_1_1.npz", "frames": FRAMES,
              "rest_joints": joints[0].tolist(), "world_joints": world.tolist()}
    (OUT / "smplx_golden.json").write_text(json.dumps(golden) + "\n")


if __name__ == "__main__":
    main()
