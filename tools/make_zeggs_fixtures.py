#!/usr/bin/env python3
"""Writes golden values from ZeroEGGS' own code, run unchanged:

  tests/data/train/fk_zeggs.json     its forward kinematics (ZEGGS/anim/txform.py:
                                     xform_orthogonalize_from_xy, xform_fk_vel) on random local
                                     features, and the gradients autograd takes through it, for
                                     train/forward_kinematics. The loss whose gradient is stored
                                     is sum(dfk * fk) with a random dfk, so its gradient w.r.t.
                                     each input is exactly the op's backward applied to dfk.
  tests/data/train/radam_zeggs.json  its RAdam (ZEGGS/optimizers.py) over random gradients, the
                                     parameters after every step, for train/optimizer's RAdam.

    git --git-dir=ZEROEGGS.git show 4992d9a:ZEGGS/anim/txform.py > SCRATCH/txform.py
    git --git-dir=ZEROEGGS.git show 4992d9a:ZEGGS/optimizers.py > SCRATCH/optimizers.py
    /usr/bin/python3 tools/make_zeggs_fixtures.py SCRATCH       # Debian python3-torch

The committed fixtures came from ubisoft/ubisoft-laforge-ZeroEGGS at
4992d9ab5e28bc4bb13219a598906562f5786448, in float64.
"""
import json
import pathlib
import sys

import torch

OUT = pathlib.Path(__file__).resolve().parent.parent / "tests" / "data" / "train"
PARENTS = [-1, 0, 1, 2, 1, 4, 0, 6]  # two chains off a spine joint, one off the root
# Not 3: xform_orthogonalize_from_xy calls torch.cross without dim, which takes the first
# dimension of size 3, so a batch of 3 rows would be crossed across rows (ZeroEGGS' own batches,
# [32, T, J, 1, 3], never hit it).
N = 4


def fk():
    import txform  # ZeroEGGS' module, unchanged

    g = torch.Generator().manual_seed(7)
    J = len(PARENTS)
    r = lambda *s: (torch.rand(*s, generator=g, dtype=torch.float64) * 2 - 1)  # noqa: E731
    lpos = (r(N, J, 3) * 20).requires_grad_()   # BVH units: cm
    ltxy = r(N, J, 2, 3).requires_grad_()      # 2-axis rows: R·x, R·y (not orthonormal)
    lvel = (r(N, J, 3) * 50).requires_grad_()
    lvrt = (r(N, J, 3) * 3).requires_grad_()
    lmat = txform.xform_orthogonalize_from_xy(ltxy)
    cmat, cpos, cvrt, cvel = txform.xform_fk_vel(lmat, lpos, lvrt, lvel, PARENTS)
    # Our per-joint layout: R row-major | position | angular velocity | velocity.
    fk = torch.cat([cmat.reshape(N, J, 9), cpos, cvrt, cvel], dim=-1)
    dfk = r(N, J, 18)
    (fk * dfk).sum().backward()
    flat = lambda t: [float(v) for v in t.detach().reshape(-1)]  # noqa: E731
    write("fk_zeggs.json", {
        "source": "ubisoft/ubisoft-laforge-ZeroEGGS@4992d9a ZEGGS/anim/txform.py xform_fk_vel",
        "parents": PARENTS, "rows": N,
        "positions": flat(lpos), "rotations": flat(ltxy), "velocities": flat(lvel),
        "angular_velocities": flat(lvrt), "fk": flat(fk), "dfk": flat(dfk),
        "d_positions": flat(lpos.grad), "d_rotations": flat(ltxy.grad),
        "d_velocities": flat(lvel.grad), "d_angular_velocities": flat(lvrt.grad),
    })


def radam():
    from optimizers import RAdam  # ZeroEGGS' module, unchanged

    g = torch.Generator().manual_seed(9)
    n, steps, lr, eps = 37, 12, 0.01, 1e-5  # ZeroEGGS' eps; rho_t passes 5 at step 6
    w = torch.nn.Parameter(torch.rand(n, generator=g, dtype=torch.float64) * 2 - 1)
    opt = RAdam([w], lr=lr, eps=eps)
    w0, grads, after = [float(v) for v in w.detach()], [], []
    for _ in range(steps):
        grad = torch.rand(n, generator=g, dtype=torch.float64) * 4 - 2
        w.grad = grad.clone()
        opt.step()
        grads.append([float(v) for v in grad])
        after.append([float(v) for v in w.detach()])
    write("radam_zeggs.json", {"source": "ubisoft/ubisoft-laforge-ZeroEGGS@4992d9a ZEGGS/optimizers.py RAdam",
                               "lr": lr, "eps": eps, "beta1": 0.9, "beta2": 0.999,
                               "param": w0, "grads": grads, "after": after})


def write(name, obj):
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / name).write_text(json.dumps(obj) + "\n")
    print(f"wrote {OUT / name}")


def main():
    sys.path.insert(0, sys.argv[1])
    fk()
    radam()


if __name__ == "__main__":
    main()
