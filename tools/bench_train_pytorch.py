#!/usr/bin/python3
"""Time one CASG stage-2 (generator) training iteration in PyTorch (Debian python3-torch).

The same modules and shapes as `casg bench train --stage gen` (train/gen_trainer.cpp): audio
encoder (Conv1d k1 + ELU, Conv1d k31 + ELU, Conv1d k1 + ELU on log-mel + energy, replicate
padded), gesture encoder (Conv1d k3 + ReLU + LayerNorm twice, positional encoding, attention
blocks x = LN(x + MHA(x)), mean over time, Linear -> mu | logvar, reparameterised z), cell-state
encoder (Linear + ELU, Linear + tanh per layer -> h0), generator (input Linear + ELU on
[pose_prev | audio | z], a 2-layer GRU fed [ELU(Linear(x)) | x], output Linear) over the window:
free-running (--rollout free, the default: one GRU step a frame, each frame's input pose the
previous prediction through generation's affine feedback, back-propagated through the whole
rollout) or teacher-forced (--rollout teacher: the recorded previous poses, the GRU over the whole
window at once). The style clip is twice the window, as train gen's default. Losses as
GenLossWeights' defaults (train/gen_recipe.hpp), every term on: L1 per feature group weighted by
ZeroEGGS' lambdas, finite differences of local positions and rotations, the integrated root
(yaw) against the recorded one, character-space joints after forward kinematics (ZeroEGGS'
xform_fk_vel on the chain skeleton of `casg bench train`) and their differences, accel MAE,
annealed KL; global-norm clip 1, Adam.
One iteration is batch assembly (windows sliced from random clips, normalised), forward,
backward, clip and step. Writes one JSON object per preset (same keys as `casg bench train`).

  /usr/bin/python3 tools/bench_train_pytorch.py --preset casg-small,casg-base --batch 32 --frames 128 --json out.json
"""
import argparse
import json
import math
import time

import torch
import torch.nn as nn
import torch.nn.functional as F

PRESETS = {
    # joints, audio channels, audio dim, style dim, style hidden, heads, blocks, hidden, layers (model/config.cpp)
    "casg-base": (75, 64, 64, 64, 512, 4, 1, 1024, 2),
    "casg-small": (75, 32, 32, 32, 64, 2, 1, 256, 2),
}
N_MELS, AUDIO_KERNEL, STYLE_KERNEL = 80, 31, 3


class GenStage(nn.Module):
    def __init__(self, J, C, A, S, Sh, heads, blocks, H, L, T):
        super().__init__()
        self.Dp, self.Dq, self.S, self.L = 6 + 15 * J, 15 + 15 * J, S, L
        Fa, Din = N_MELS + 1, self.Dp + A + S
        self.a1, self.a2, self.a3 = nn.Conv1d(Fa, C, 1), nn.Conv1d(C, C, AUDIO_KERNEL), nn.Conv1d(C, A, 1)
        self.g1 = nn.Conv1d(self.Dp, Sh, STYLE_KERNEL, padding=STYLE_KERNEL // 2, padding_mode="replicate")
        self.n1 = nn.LayerNorm(Sh)
        self.g2 = nn.Conv1d(Sh, S, STYLE_KERNEL, padding=STYLE_KERNEL // 2, padding_mode="replicate")
        self.n2 = nn.LayerNorm(S)
        self.attn = nn.ModuleList(nn.MultiheadAttention(S, heads, batch_first=True) for _ in range(blocks))
        self.attn_norm = nn.ModuleList(nn.LayerNorm(S) for _ in range(blocks))
        self.head = nn.Linear(S, 2 * S)
        self.cell_in = nn.Linear(self.Dp + S, H)
        self.cell_out = nn.ModuleList(nn.Linear(H, H) for _ in range(L))
        self.inp = nn.Linear(Din, H)
        self.gru = nn.GRU(H + Din, H, L)
        self.out = nn.Linear(H, self.Dq)
        t = torch.arange(T, dtype=torch.float64)[:, None]
        i = torch.arange(S)
        f = torch.pow(10000.0, -(2 * (i // 2)).double() / S)
        self.register_buffer("pe", torch.where(i % 2 == 0, torch.sin(t * f), torch.cos(t * f)).float())

    def forward(self, feats, style, prev, seed, eps, free):
        # feats [B, F, T + 30] (replicate padded), style [B, Dp, Ts], prev [T, B, Dp], seed [B, Dp]
        a = F.elu(self.a3(F.elu(self.a2(F.elu(self.a1(feats))))))  # [B, A, T]
        audio = a.permute(2, 0, 1)  # [T, B, A]
        h = self.n1(F.relu(self.g1(style)).transpose(1, 2)).transpose(1, 2)
        h = self.n2(F.relu(self.g2(h)).transpose(1, 2)) + self.pe
        for att, norm in zip(self.attn, self.attn_norm):
            h = norm(h + att(h, h, h, need_weights=False)[0])
        stats = self.head(h.mean(1))
        mu, logvar = stats[:, : self.S], stats[:, self.S :]
        z = mu + torch.exp(0.5 * logvar) * eps
        e = F.elu(self.cell_in(torch.cat([seed, z], 1)))
        h0 = torch.stack([torch.tanh(l(e)) for l in self.cell_out])
        if not free:
            x = torch.cat([prev, audio, z.expand(prev.shape[0], -1, -1)], 2)
            y, _ = self.gru(torch.cat([F.elu(self.inp(x)), x], 2), h0)
            return self.out(y), mu, logvar
        # The feedback is affine in the prediction (statistics mean 0, std 1 here: the identity
        # on the pose columns, which start at the root velocity, column 9).
        pose, h, preds = seed, h0, []
        for t in range(prev.shape[0]):
            x = torch.cat([pose, audio[t], z], 1)
            y, h = self.gru(torch.cat([F.elu(self.inp(x)), x], 1)[None], h)
            p = self.out(y[0])
            preds.append(p)
            pose = p[:, 9 : 9 + self.Dp]
        return torch.stack(preds), mu, logvar


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--preset", default="casg-small,casg-base")
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--frames", type=int, default=128)
    ap.add_argument("--rounds", type=int, default=2, help="timed iterations after one warm-up; the best is kept")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--rollout", default="free", choices=["free", "teacher"])
    ap.add_argument("--json")
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    B, T = a.batch, a.frames
    results = []
    print("%-10s %-5s %-7s %-8s %6s %7s %12s %10s" % ("preset", "stage", "backend", "rollout", "batch", "frames", "ms/iter",
                                                     "frames/s"))
    for preset in a.preset.split(","):
        torch.manual_seed(0)
        J, C, A, S, Sh, heads, blocks, H, L = PRESETS[preset]
        Ts = 2 * T
        m = GenStage(J, C, A, S, Sh, heads, blocks, H, L, Ts)
        Dp, Dq, p = m.Dp, m.Dq, AUDIO_KERNEL // 2
        # Per-group weights over the prediction layout: lambda * Dq / width (each term the mean over
        # its group), ZeroEGGS' lambdas; accel over positions and rotations, per s^2 (x 30^2).
        spans = {"root_vel": (9, 12, 0.1), "root_vrt": (12, 15, 5.0), "lpos": (15, 15 + 3 * J, 15.0),
                 "lrot": (15 + 3 * J, 15 + 9 * J, 15.0), "lvel": (15 + 9 * J, 15 + 12 * J, 10.0),
                 "lvrt": (15 + 12 * J, 15 + 15 * J, 7.0)}
        w = torch.zeros(Dq)
        for a0, a1, lam in spans.values():
            w[a0:a1] = lam * Dq / (a1 - a0)
        wa = torch.zeros(Dq)
        wa[15 : 15 + 9 * J] = 900.0 * Dq / (9 * J)
        dt = 1.0 / 30
        wd = torch.zeros(Dq)  # ldvl 7, ldvt 8 over dt
        wd[15 : 15 + 3 * J] = 7.0 / dt * Dq / (3 * J)
        wd[15 + 3 * J : 15 + 9 * J] = 8.0 / dt * Dq / (6 * J)
        opt = torch.optim.Adam(m.parameters(), lr=1e-3)
        # Two random clips, windows every T / 4 frames (as the synthetic cache of `casg bench train`).
        frames = (B // 2 + 1) * T // 4 + T
        clips = [(torch.randn(frames, Dp), torch.randn(frames, Dq), torch.randn(frames, N_MELS + 1)) for _ in range(2)]
        windows = [(c, s) for c in range(2) for s in range(0, frames - T + 1, T // 4)]
        mean_in, std_in, mean_out, std_out = torch.zeros(Dp), torch.ones(Dp), torch.zeros(Dq), torch.ones(Dq)

        def root(pred):  # yaw-only integration of the root velocities (train/root_integration_backward)
            th = torch.cumsum(torch.cat([torch.zeros(1, B), pred[1:, :, 13] * dt]), 0)
            c, s = torch.cos(th[:-1]), torch.sin(th[:-1])
            v = pred[1:, :, 9:12] * dt
            step_ = torch.stack([c * v[..., 0] + s * v[..., 2], v[..., 1], -s * v[..., 0] + c * v[..., 2]], -1)
            pos = torch.cat([torch.zeros(1, B, 3), torch.cumsum(step_, 0)])
            cs, sn = torch.cos(th), torch.sin(th)
            zero, one = torch.zeros_like(cs), torch.ones_like(cs)
            return pos, torch.stack([cs, zero, -sn, zero, one, zero], -1)

        def fk(pred):  # character space: ZeroEGGS' xform_orthogonalize_from_xy + xform_fk_vel, parent j - 1
            lpos = pred[..., 15 : 15 + 3 * J].reshape(T, B, J, 3)
            xy = pred[..., 15 + 3 * J : 15 + 9 * J].reshape(T, B, J, 2, 3)
            lvel = pred[..., 15 + 9 * J : 15 + 12 * J].reshape(T, B, J, 3)
            lvrt = pred[..., 15 + 12 * J : 15 + 15 * J].reshape(T, B, J, 3)
            x, b = xy[..., 0, :], xy[..., 1, :]
            zx = torch.cross(x, b, dim=-1)
            yx = torch.cross(zx, x, dim=-1)
            n = lambda v: v / (v.norm(dim=-1, keepdim=True) + 1e-10)  # noqa: E731
            L = torch.stack([n(x), n(yx), n(zx)], -1)  # columns
            gr, gp, gt, gv = [L[:, :, 0]], [lpos[:, :, 0]], [lvrt[:, :, 0]], [lvel[:, :, 0]]
            for i in range(1, J):
                R = gr[i - 1]
                u = (R @ lpos[:, :, i, :, None])[..., 0]
                gp.append(gp[i - 1] + u)
                gr.append(R @ L[:, :, i])
                gt.append(gt[i - 1] + (R @ lvrt[:, :, i, :, None])[..., 0])
                gv.append(gv[i - 1] + (R @ lvel[:, :, i, :, None])[..., 0] + torch.cross(gt[i - 1], u, dim=-1))
            return torch.stack(gr, 2), torch.stack(gp, 2), torch.stack(gt, 2), torch.stack(gv, 2)

        def step(it):
            ws = [windows[(it * B + b) % len(windows)] for b in range(B)]
            pose = torch.stack([(clips[c][0][s : s + T] - mean_in) / std_in for c, s in ws], 1)  # [T, B, Dp]
            prev = torch.cat([torch.zeros(1, B, Dp), pose[:-1]])
            target = torch.stack([(clips[c][1][s : s + T] - mean_out) / std_out for c, s in ws], 1)
            # The style clip: Ts frames centred on the window, shifted into the clip (GenTrainer::style_frame).
            start = lambda s: max(0, min(s + T // 2 - Ts // 2, frames - Ts))
            style = torch.stack([clips[c][0][[min(start(s) + i, frames - 1) for i in range(Ts)]] for c, s in ws])
            style = style.permute(0, 2, 1)
            feats = torch.stack([clips[c][2][[min(max(s - p + i, 0), frames - 1) for i in range(T + 2 * p)]].t()
                                 for c, s in ws])
            pred, mu, logvar = m(feats, style, prev, prev[0], torch.randn(B, S), a.rollout == "free")
            frame = (w * (pred - target).abs()).mean()
            acc = lambda x: x[2:] - 2 * x[1:-1] + x[:-2]
            accel = (wa * (acc(pred) - acc(target)).abs()).mean()
            pos, rot = root(pred)
            tpos, trot = root(target)
            root_loss = 0.1 * (pos - tpos).abs().mean() + 10.0 * (rot - trot).abs().mean()
            dif = lambda x: x[1:] - x[:-1]  # noqa: E731
            local_diff = (wd * (dif(pred) - dif(target)).abs()).mean()
            cr, cp, cw, cv = fk(pred)
            tr, tp, tw, tv = fk(target)
            kin = (0.1 * (cp - tp).abs().mean() + 3.0 * (cr - tr).abs().mean() + 0.06 * (cv - tv).abs().mean()
                   + 1.25 * (cw - tw).abs().mean() + 0.06 / dt * (dif(cp) - dif(tp)).abs().mean()
                   + 1.25 / dt * (dif(cr) - dif(tr)).abs().mean())
            kl = 0.2 / 64 * (0.5 * (mu ** 2 + logvar.exp() - 1 - logvar)).sum(1).mean()
            loss = frame + local_diff + accel + root_loss + kin + kl
            opt.zero_grad(set_to_none=False)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(m.parameters(), 1.0)
            opt.step()
            return loss.item()

        step(0)  # warm-up
        best = math.inf
        for r in range(a.rounds):
            t0 = time.perf_counter()
            step(r + 1)
            best = min(best, time.perf_counter() - t0)
        fps = B * T / best
        print("%-10s %-5s %-7s %-8s %6d %7d %12.1f %10.0f" % (preset, "gen", "pytorch", a.rollout, B, T, best * 1000, fps),
              flush=True)
        results.append({"preset": preset, "stage": "gen", "rollout": a.rollout, "batch": B, "frames": T, "backend": "pytorch",
                        "device": "cpu (torch %s, %d threads)" % (torch.__version__, torch.get_num_threads()),
                        "ms": best * 1000, "frames_per_s": fps, "rounds": a.rounds})
    if a.json:
        with open(a.json, "w") as f:
            json.dump(results, f, indent=2)


if __name__ == "__main__":
    main()
