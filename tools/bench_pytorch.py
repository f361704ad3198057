#!/usr/bin/python3
"""Time CASG's generator shapes in PyTorch (Debian python3-torch), one frame at a time.

The same per-frame work as `casg bench generate` (model/generator.hpp): input Linear + ELU on
[pose | audio | z], a 2-layer GRU fed [ELU(Linear(x)) | x], the output Linear, and the
feedback of the prediction's pose part into the next frame's input. Weights are random; only the
shapes matter. Writes one JSON object per batch size (same keys as `casg bench generate`).

  /usr/bin/python3 tools/bench_pytorch.py --preset casg-base --batch 1,8,64 --frames 300 --json out.json
"""
import argparse
import json
import time

import torch

PRESETS = {
    # joints, hidden, layers, audio dim, style dim
    "casg-base": (75, 1024, 2, 64, 64),
    "casg-small": (75, 256, 2, 32, 32),
}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--preset", default="casg-base", choices=sorted(PRESETS))
    ap.add_argument("--batch", default="1,8,64")
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--threads", type=int, default=0, help="torch threads (0: PyTorch's default)")
    ap.add_argument("--json")
    a = ap.parse_args()
    if a.threads:
        torch.set_num_threads(a.threads)
    J, H, L, A, S = PRESETS[a.preset]
    Dp, Dq = 6 + 15 * J, 15 + 15 * J
    Din = Dp + A + S
    torch.manual_seed(0)
    inp = torch.nn.Linear(Din, H)
    gru = torch.nn.GRU(H + Din, H, L)
    out = torch.nn.Linear(H, Dq)
    results = []
    for B in [int(b) for b in a.batch.split(",")]:
        audio = torch.randn(a.frames, B, A)
        z = torch.randn(B, S)
        with torch.no_grad():
            def run(frames):
                pose = torch.zeros(B, Dp)
                h = torch.zeros(L, B, H)
                for t in range(frames):
                    x = torch.cat([pose, audio[t], z], dim=1)
                    g = torch.cat([torch.nn.functional.elu(inp(x)), x], dim=1)
                    y, h = gru(g.unsqueeze(0), h)
                    pred = out(y[0])
                    pose = pred[:, 9:]  # the feedback (denormalise / root integration are elementwise)
            run(5)
            t0 = time.perf_counter()
            run(a.frames)
            s = time.perf_counter() - t0
        fps = B * a.frames / s
        r = {"preset": a.preset, "batch": B, "backend": "pytorch", "device": "cpu (torch %s, %d threads)"
             % (torch.__version__, torch.get_num_threads()), "frames": a.frames, "seconds": s,
             "frames_per_s": fps, "realtime_factor": fps / 30.0}
        print("%-10s %6d %-8s %8d %12.1f %10.1f %10.2f" % (a.preset, B, "pytorch", a.frames, s * 1000, fps, fps / 30.0),
              flush=True)
        results.append(r)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(results, f, indent=2)


if __name__ == "__main__":
    main()
