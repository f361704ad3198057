#!/usr/bin/env python3
"""Writes tests/data/weights/: the same tensors as safetensors (own writer below, no
safetensors package) and as torch.save zip checkpoints, plus expected.json with their values.

    /usr/bin/python3 tools/make_weight_fixtures.py      # Debian python3-torch, python3-numpy

The torch file deliberately holds views: a transposed (non-contiguous) tensor, a slice with a
storage offset into a larger storage, F16, BF16, I64, a 0-d scalar and an nn.Parameter.
"""
import collections
import json
import pathlib
import struct

import torch

OUT = pathlib.Path(__file__).resolve().parent.parent / "tests" / "data" / "weights"
ST_DTYPE = {torch.float32: "F32", torch.float16: "F16", torch.bfloat16: "BF16",
            torch.int64: "I64", torch.float64: "F64", torch.int32: "I32", torch.uint8: "U8"}


def tensors():
    g = torch.Generator().manual_seed(4)
    big = torch.arange(20, dtype=torch.float32) * 0.25 - 2.0
    t = collections.OrderedDict()
    t["linear.weight"] = torch.nn.Parameter(torch.randn(3, 4, generator=g))
    t["linear.bias"] = torch.randn(3, generator=g)
    t["conv.weight"] = torch.randn(2, 3, 5, generator=g)
    t["transposed"] = torch.randn(4, 3, generator=g).t()            # strides (1, 3)
    t["view"] = big[5:11].view(2, 3)                                 # storage offset 5
    t["half"] = torch.tensor([0.5, -1.25, 65504.0, 6.1e-5, 3e-7], dtype=torch.float16)
    t["bf16"] = (torch.randn(2, 3, generator=g) * 100).to(torch.bfloat16)
    t["steps"] = torch.tensor([0, -3, 1 << 40, 7], dtype=torch.int64)
    t["scalar"] = torch.tensor(3.5)
    t["double"] = torch.tensor([1.0 / 3, -2.5], dtype=torch.float64)
    return t


def write_safetensors(path, named):
    header, blobs, offset = {"__metadata__": {"format": "pt"}}, [], 0
    for name, x in named.items():
        raw = x.detach().contiguous().view(torch.uint8).numpy().tobytes() if x.dim() else \
            x.detach().reshape(1).view(torch.uint8).numpy().tobytes()
        header[name] = {"dtype": ST_DTYPE[x.dtype], "shape": list(x.shape),
                        "data_offsets": [offset, offset + len(raw)]}
        blobs.append(raw)
        offset += len(raw)
    h = json.dumps(header, separators=(",", ":")).encode()
    h += b" " * ((8 - len(h) % 8) % 8)
    path.write_bytes(struct.pack("<Q", len(h)) + h + b"".join(blobs))


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    t = tensors()
    assert not t["transposed"].is_contiguous() and t["view"].storage_offset() == 5
    torch.save(t, OUT / "fixture.pt")
    torch.save({"model": t, "epoch": 3, "lr": 1e-5, "name": "casg"}, OUT / "nested.pt")
    write_safetensors(OUT / "fixture.safetensors", t)
    expected = {n: {"shape": list(x.shape), "dtype": ST_DTYPE[x.dtype],
                    "values": x.detach().double().reshape(-1).tolist()} for n, x in t.items()}
    (OUT / "expected.json").write_text(json.dumps(expected, indent=1) + "\n")


if __name__ == "__main__":
    main()
