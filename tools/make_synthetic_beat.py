#!/usr/bin/env python3
"""Writes a synthetic dataset in BEAT's v0.2.1 layout, of any size, for measuring data
preparation and training at scale (docs/TRAINING.md "At scale"):

  ROOT/<speaker id>/<id>_<name>_0_<k>_<k>.bvh        120 fps, a JOINTS-joint chain skeleton
  ROOT/<speaker id>/<id>_<name>_0_<k>_<k>.wav        16 kHz mono 16-bit, speech-like
  ROOT/<speaker id>/<id>_<name>_0_<k>_<k>.TextGrid   a words tier, one word a syllable

Motion and audio share a syllable rhythm (4-6 Hz bursts, gestures peaking on them), so the
data has the structure training looks for, not only its size. Deterministic for given options.

    /usr/bin/python3 tools/make_synthetic_beat.py --hours 0.5 --out /tmp/beat_0.5h
"""
import argparse
import pathlib

import numpy as np

FPS, SR = 120, 16000


def bvh_header(joints):
    lines = ["HIERARCHY", "ROOT Hips", "{", "\tOFFSET 0 90 0",
             "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation"]
    depth = 1
    for j in range(1, joints):
        ind = "\t" * depth
        lines += [f"{ind}JOINT {'Left' if j % 2 else 'Right'}Joint{j}", ind + "{",
                  f"{ind}\tOFFSET {(-1) ** j * 3} 8 0", f"{ind}\tCHANNELS 3 Zrotation Yrotation Xrotation"]
        depth += 1
    lines += ["\t" * depth + "End Site", "\t" * depth + "{", "\t" * depth + "\tOFFSET 0 5 0", "\t" * depth + "}"]
    for d in range(depth - 1, -1, -1):
        lines.append("\t" * d + "}")
    return "\n".join(lines) + "\n"


def syllables(rng, seconds):
    """Onset times (s) of syllables in phrases separated by pauses."""
    t, out = 0.3, []
    while t < seconds - 0.5:
        for _ in range(rng.integers(4, 14)):
            out.append(t)
            t += rng.uniform(0.16, 0.25)
        t += rng.uniform(0.3, 1.0)
    return np.array([s for s in out if s < seconds - 0.3])


def take(rng, seconds, joints):
    onsets = syllables(rng, seconds)
    n = int(seconds * SR)
    t = np.arange(n) / SR
    env = np.zeros(n)
    for s in onsets:
        i = int(s * SR)
        k = np.arange(min(int(0.18 * SR), n - i))
        env[i:i + len(k)] += np.sin(np.pi * k / len(k)) ** 2
    pitch = 120 + 30 * np.sin(2 * np.pi * 0.3 * t)
    voice = np.sin(2 * np.pi * np.cumsum(pitch) / SR) + 0.3 * np.sin(4 * np.pi * np.cumsum(pitch) / SR)
    audio = (0.3 * env * voice + 0.01 * rng.normal(size=n)).clip(-1, 1)
    frames = int(seconds * FPS)
    ft = np.arange(frames) / FPS
    accent = np.zeros(frames)
    for s in onsets:
        accent += np.exp(-0.5 * ((ft - s - 0.05) / 0.06) ** 2)
    vals = np.zeros((frames, 6 + 3 * (joints - 1)))
    vals[:, 0] = 2 * np.sin(0.2 * ft)
    vals[:, 1] = 90 + 0.5 * np.sin(0.5 * ft)
    vals[:, 3:6] = 3 * np.sin(np.outer(ft, [0.3, 0.2, 0.25]))
    for j in range(1, joints):
        phase = rng.uniform(0, 2 * np.pi, 3)
        base = 10 * np.sin(np.outer(ft, rng.uniform(0.2, 0.8, 3)) + phase)
        vals[:, 3 + 3 * j:6 + 3 * j] = base + (15 / j) * accent[:, None] * rng.uniform(0.5, 1.5, 3)
    return audio, vals, onsets


def write_textgrid(path, onsets, seconds):
    words = [(s, min(s + 0.16, seconds)) for s in onsets]
    items = []
    last = 0.0
    for a, b in words:
        if a > last:
            items.append((last, a, ""))
        items.append((a, b, "ba"))
        last = b
    items.append((last, seconds, ""))
    out = ['File type = "ooTextFile"', 'Object class = "TextGrid"', "", "xmin = 0", f"xmax = {seconds}",
           "tiers? <exists>", "size = 1", "item []:", "    item [1]:", '        class = "IntervalTier"',
           '        name = "words"', "        xmin = 0", f"        xmax = {seconds}",
           f"        intervals: size = {len(items)}"]
    for i, (a, b, w) in enumerate(items, 1):
        out += [f"        intervals [{i}]:", f"            xmin = {a}", f"            xmax = {b}",
                f'            text = "{w}"']
    path.write_text("\n".join(out) + "\n")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hours", type=float, required=True)
    ap.add_argument("--out", type=pathlib.Path, required=True)
    ap.add_argument("--speakers", type=int, default=4)
    ap.add_argument("--take-seconds", type=float, default=60.0)
    ap.add_argument("--joints", type=int, default=16)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    rng = np.random.default_rng(a.seed)
    takes = max(1, round(a.hours * 3600 / a.take_seconds))
    header = bvh_header(a.joints)
    for k in range(takes):
        sid = k % a.speakers + 1
        folder = a.out / str(sid)
        folder.mkdir(parents=True, exist_ok=True)
        stem = folder / f"{sid}_speaker{sid}_0_{k + 1}_{k + 1}"
        audio, vals, onsets = take(rng, a.take_seconds, a.joints)
        pcm = (audio * 32767).astype("<i2").tobytes()
        wav = (b"RIFF" + (36 + len(pcm)).to_bytes(4, "little") + b"WAVEfmt " + (16).to_bytes(4, "little")
               + (1).to_bytes(2, "little") + (1).to_bytes(2, "little") + SR.to_bytes(4, "little")
               + (2 * SR).to_bytes(4, "little") + (2).to_bytes(2, "little") + (16).to_bytes(2, "little")
               + b"data" + len(pcm).to_bytes(4, "little") + pcm)
        stem.with_suffix(".wav").write_bytes(wav)
        with open(stem.with_suffix(".bvh"), "w") as f:
            f.write(header + f"MOTION\nFrames: {len(vals)}\nFrame Time: {1 / FPS:.10f}\n")
            np.savetxt(f, vals, fmt="%.4f")
        write_textgrid(stem.with_suffix(".TextGrid"), onsets, a.take_seconds)
    print(f"{a.out}: {takes} takes of {a.take_seconds:g} s, {a.speakers} speakers, {a.joints} joints")


if __name__ == "__main__":
    main()
