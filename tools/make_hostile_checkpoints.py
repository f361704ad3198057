#!/usr/bin/env python3
"""Writes tests/data/weights/hostile_*.pt: PyTorch zip checkpoints (torch.save's layout:
archive/data.pkl + archive/data/<key>) whose pickles are hostile, for
Weights.HostileTorchCheckpoints. Needs Debian's python3-torch (1.13) for the storage classes.

    /usr/bin/python3 tools/make_hostile_checkpoints.py

- hostile_self.pt: a state dict that holds itself (d["loop"] = d)
- hostile_deep.pt: dicts nested 5000 levels deep
- hostile_stride.pt: a tensor whose stride 2^62 wraps the view's last element index past 2^63
"""
import collections
import io
import os
import pickle
import sys
import zipfile

import torch

OUT = os.path.join(os.path.dirname(__file__), "..", "tests", "data", "weights")


class FakeStorage:
    key = "0"


class Tensorish:
    """Pickles as torch's own rebuild call, with any size and stride."""

    def __init__(self, size, stride):
        self.size, self.stride = size, stride

    def __reduce__(self):
        return (torch._utils._rebuild_tensor_v2,
                (FakeStorage(), 0, self.size, self.stride, False, collections.OrderedDict()))


class TorchPickler(pickle.Pickler):
    def persistent_id(self, obj):
        if isinstance(obj, FakeStorage):
            return ("storage", torch.FloatStorage, obj.key, "cpu", 4)
        return None


def write(name, obj, storage_bytes=16):
    buf = io.BytesIO()
    TorchPickler(buf, protocol=2).dump(obj)
    with zipfile.ZipFile(os.path.join(OUT, name), "w", zipfile.ZIP_STORED) as z:
        z.writestr("archive/data.pkl", buf.getvalue())
        z.writestr("archive/data/0", b"\0" * storage_bytes)
        z.writestr("archive/version", "3\n")


def main():
    d = collections.OrderedDict(w=Tensorish((2,), (1,)))
    d["loop"] = d
    write("hostile_self.pt", d)
    sys.setrecursionlimit(100000)
    deep = collections.OrderedDict(w=Tensorish((2,), (1,)))
    for _ in range(5000):
        deep = collections.OrderedDict(inner=deep)
    write("hostile_deep.pt", deep)
    write("hostile_stride.pt", collections.OrderedDict(w=Tensorish((3, 2), (2 ** 62, 1))))
    print("wrote hostile_self.pt, hostile_deep.pt, hostile_stride.pt to", os.path.abspath(OUT))


if __name__ == "__main__":
    main()
