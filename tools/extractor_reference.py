#!/usr/bin/env python3
"""Golden fixture for casg's FGD extractor (eval/extractor_model.hpp): BEAT (2022)'s own
PoseEncoderConv / PoseDecoderConv, run by PyTorch, on small random weights and windows.

    /usr/bin/python3 tools/extractor_reference.py [--panto MIRROR]

needs Debian's python3-torch and python3-numpy. MIRROR is a git directory of PantoMatrix/PantoMatrix
(default: /work/.mirror/PantoMatrix+PantoMatrix/repo); the module is read from commit PANTO_COMMIT
(scripts/BEAT_2022/models/motion_autoencoder.py) and exec'd unchanged.

casg's extractor has no BatchNorm (docs/EVAL_EXTRACTOR.md), so every BatchNorm1d of BEAT's module is
set to the identity (eval mode, running mean 0, running var 1, weight 1, bias 0, eps 0): the rest
of the network, its layouts and its ConvTranspose1d layers, is BEAT's code as written. The loss is
BEAT's (ae_trainer.py: per-window mean |recon - x| + 0.1 per-window mean (Δrecon - Δx)²) averaged
over the batch instead of summed, as casg's reconstruction_loss is.

Writes tests/data/eval/extractor/:
  model.safetensors   the weights under casg's names, casg's layouts (PyTorch's, with each
                      ConvTranspose1d [in, out, k] stored as casg's equivalent Conv1d [out, in, k]
                      with the kernel flipped)
  input.npy           [B, D, W] normalised windows (casg's layout; BEAT's module takes [B, W, D])
  mu.npy              [B, L] the embedding (BEAT's fc_mu, z = mu)
  recon.npy           [B, D, W] the decoder's reconstruction
  grads.safetensors   d loss / d every weight, casg's names and layouts
  reference.json      sizes, the two loss terms, the commit
"""
import argparse
import json
import os
import struct
import subprocess
import sys

import numpy as np
import torch

PANTO_COMMIT = "6ca70b9541285b124da2eeedcd80f7c5a54eb111"
MODULE_PATH = "scripts/BEAT_2022/models/motion_autoencoder.py"
FEATURE_LENGTH = 16  # BEAT's vae_length (300); C = L = this, decoder channels = this // 8
DIMS = 12            # pose dims (BEAT 141): casg's root+rotations features of 1 joint
WINDOW = 34          # BEAT's pose_length: PoseEncoderConv's 12 * base assumes 34 frames
BATCH = 3
VEL_WEIGHT = 0.1


def load_beat_module(mirror):
    src = subprocess.run(["git", "--git-dir", mirror, "show", f"{PANTO_COMMIT}:{MODULE_PATH}"],
                         check=True, capture_output=True, text=True).stdout
    scope = {"__name__": "motion_autoencoder"}
    exec(compile(src, MODULE_PATH, "exec"), scope)
    return scope


def identity_batchnorms(model):
    for m in model.modules():
        if isinstance(m, torch.nn.BatchNorm1d):
            m.eps = 0.0
            m.running_mean.zero_()
            m.running_var.fill_(1.0)
            with torch.no_grad():
                m.weight.fill_(1.0)
                m.bias.zero_()


def casg_layers(enc, dec):
    """casg name -> (module, transposed conv?) in the order of eval/extractor_model.cpp's table."""
    return [
        ("encoder.conv1", enc.net[0][0], False),
        ("encoder.conv2", enc.net[1][0], False),
        ("encoder.conv3", enc.net[2][0], False),
        ("encoder.conv4", enc.net[3], False),
        ("encoder.fc1", enc.out_net[0], False),
        ("encoder.fc2", enc.out_net[3], False),
        ("encoder.fc3", enc.out_net[6], False),
        ("encoder.mu", enc.fc_mu, False),
        ("decoder.fc1", dec.pre_net[0], False),
        ("decoder.fc2", dec.pre_net[3], False),
        ("decoder.tconv1", dec.net[0], True),
        ("decoder.tconv2", dec.net[3], True),
        ("decoder.conv1", dec.net[6], False),
        ("decoder.conv2", dec.net[7], False),
    ]


def casg_weight(t, transposed):
    """A ConvTranspose1d weight [in, out, k] (stride 1, no padding) is the Conv1d [out, in, k]
    with the kernel flipped, run with padding k - 1 on each side."""
    t = t.detach().double().numpy()
    return np.ascontiguousarray(np.flip(t.transpose(1, 0, 2), axis=2)) if transposed else t


def write_safetensors(path, tensors):
    header, blobs, offset = {}, [], 0
    for name, a in tensors:
        b = np.ascontiguousarray(a, dtype="<f4").tobytes()
        header[name] = {"dtype": "F32", "shape": list(a.shape), "data_offsets": [offset, offset + len(b)]}
        blobs.append(b)
        offset += len(b)
    h = json.dumps(header, separators=(",", ":")).encode()
    h += b" " * ((8 - len(h) % 8) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(h)) + h + b"".join(blobs))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--panto", default="/work/.mirror/PantoMatrix+PantoMatrix/repo")
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "..", "tests", "data", "eval", "extractor"))
    args = ap.parse_args()
    beat = load_beat_module(args.panto)
    torch.manual_seed(7)
    enc = beat["PoseEncoderConv"](WINDOW, DIMS, feature_length=FEATURE_LENGTH).double()
    dec = beat["PoseDecoderConv"](WINDOW, DIMS, feature_length=FEATURE_LENGTH).double()
    identity_batchnorms(enc)
    identity_batchnorms(dec)
    enc.eval()
    dec.eval()

    x_casg = torch.randn(BATCH, DIMS, WINDOW).double()  # float32 values, so the fixture holds them exactly
    poses = x_casg.transpose(1, 2).contiguous()  # BEAT's [B, W, D]
    z, mu, _ = enc(poses)
    recon = dec(z)  # [B, W, D]
    l1 = torch.mean(torch.abs(recon - poses), dim=(1, 2)).mean()
    diff = lambda p: p[:, 1:] - p[:, :-1]
    delta = VEL_WEIGHT * torch.mean((diff(recon) - diff(poses)) ** 2, dim=(1, 2)).mean()
    (l1 + delta).backward()

    os.makedirs(args.out, exist_ok=True)
    layers = casg_layers(enc, dec)
    weights, grads = [], []
    for name, m, transposed in layers:
        weights += [(name + ".weight", casg_weight(m.weight, transposed)), (name + ".bias", m.bias.detach().numpy())]
        grads += [(name + ".weight", casg_weight(m.weight.grad, transposed)), (name + ".bias", m.bias.grad.numpy())]
    write_safetensors(os.path.join(args.out, "model.safetensors"), weights)
    write_safetensors(os.path.join(args.out, "grads.safetensors"), grads)
    np.save(os.path.join(args.out, "input.npy"), x_casg.numpy().astype(np.float32))
    np.save(os.path.join(args.out, "mu.npy"), mu.detach().numpy().astype(np.float32))
    np.save(os.path.join(args.out, "recon.npy"), recon.detach().transpose(1, 2).numpy().astype(np.float32))
    with open(os.path.join(args.out, "reference.json"), "w") as f:
        json.dump({"source": f"PantoMatrix/PantoMatrix@{PANTO_COMMIT}:{MODULE_PATH}",
                   "torch": torch.__version__,
                   "window": WINDOW, "input_dims": DIMS, "channels": FEATURE_LENGTH, "latent": FEATURE_LENGTH,
                   "decoder_channels": FEATURE_LENGTH // 8, "batch": BATCH, "delta_weight": VEL_WEIGHT,
                   "l1": l1.item(), "delta": delta.item()}, f, indent=1)
        f.write("\n")
    print(f"wrote {args.out}: l1 {l1.item():.6f}, delta {delta.item():.6f}, mu[0,:3] {mu[0, :3].tolist()}")


if __name__ == "__main__":
    sys.exit(main())
