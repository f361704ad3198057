#!/usr/bin/env python3
"""Writes speech-and-gesture takes whose right answer is known: the learnability benchmark
(tools/learnability.sh, docs/EVAL.md "Timing score").

The audio is speech-like: voiced harmonic syllables, about four a second, in phrases with
pauses between them. Some syllables are stressed (louder, higher). An arm stroke starts 50 ms
after each stressed syllable's onset, so the audio decides *when* the arms move. The stroke's
form (which arms, and a direction and sign per shoulder, elbow and wrist) is drawn at random
per phrase, so the audio cannot decide *how* they move: a model that averages the possible
forms shrinks the strokes, one that samples a form keeps their size. In pauses the body only
sways, slowly and a little. A model that learned the task times its strokes like the recording
(timing score near the recording's) at the recording's speed (speed ratio near 1).

    /usr/bin/python3 tools/make_synthetic_gestures.py --out DIR --takes 30 --seconds 60 --seed 1
    ... --layout beat                 BEAT's folders: DIR/<speaker>/<id>_<name>_0_<k>_<k>.*
    ... --upper-body --rate 6000 --bits 8    14 joints, small files: the CI fixture
    ... --form-seed 1                 the same takes with other stroke forms and sway: the score
                                      a model could reach that times every stroke right

Layouts (what `casg data prepare --data DIR` reads):
  zeggs  DIR/synthetic_<k>.bvh + .wav, 30 fps, the bundled ZEGGS skeleton (data/zeggs/*.bvh)
  beat   DIR/<speaker>/<speaker>_synthetic_0_<k>_<k>.bvh + .wav + .TextGrid, 120 fps, the same
         skeleton (BEAT's joints carry ZEGGS's names), as make_synthetic_beat.py lays them out
Take k is the same for a given seed whatever --takes is. Deterministic for given options.
"""
import argparse
import pathlib
import sys

import numpy as np

REPO = pathlib.Path(__file__).resolve().parents[1]
LAYOUT_FPS = {"zeggs": 30, "beat": 120}
# The reduced skeleton: the joints casg eval scores by default (eval/joints.hpp) and the root.
UPPER_BODY = ["Hips", "Spine", "Spine2", "Spine3", "Neck", "Head", "LeftShoulder", "LeftArm",
              "LeftForeArm", "LeftHand", "RightShoulder", "RightArm", "RightForeArm", "RightHand"]
ARM_JOINTS = ["Arm", "ForeArm", "Hand"]  # shoulder, elbow, wrist
STROKE_DEGREES = np.array([18.0, 24.0, 14.0])  # per arm joint, at full stress
STROKE_DELAY, STROKE_SECONDS = 0.05, 0.5  # s after the stressed onset; length of the stroke
SWAY_JOINTS = {"Spine": 1.5, "Spine2": 1.0, "Spine3": 1.0, "Neck": 1.5, "Head": 2.0,
               "LeftArm": 1.5, "RightArm": 1.5}  # degrees


class Joint:
    def __init__(self, name, parent, offset):
        self.name, self.parent, self.offset = name, parent, np.array(offset, float)
        self.channels, self.children, self.end = [], [], None


def read_skeleton(path):
    """The hierarchy of a BVH (joints in file order) and its per-channel median pose."""
    lines = path.read_text().splitlines()
    joints, stack, pending_end = [], [], False
    i = 0
    while not lines[i].strip().startswith("MOTION"):
        w = lines[i].split()
        if w and w[0] in ("ROOT", "JOINT"):
            joints.append(Joint(w[1], stack[-1] if stack else None, [0, 0, 0]))
        elif w and w[0] == "End":
            pending_end = True
        elif w and w[0] == "{":
            stack.append(None if pending_end else joints[-1])
        elif w and w[0] == "}":
            stack.pop()
            pending_end = False
        elif w and w[0] == "OFFSET":
            if pending_end:
                stack[-2].end = np.array(w[1:4], float)
            else:
                joints[-1].offset = np.array(w[1:4], float)
        elif w and w[0] == "CHANNELS":
            joints[-1].channels = w[2:]
        i += 1
    values = np.loadtxt(lines[i + 3:], ndmin=2)
    pose, at = {}, 0
    for j in joints:
        for c in j.channels:
            pose[(j.name, c)] = float(np.median(values[:, at]))
            at += 1
    return joints, pose


def reduced(joints, keep):
    """Only the joints named in `keep`; a dropped joint's offset moves to its kept children
    (exact while the dropped joint does not rotate, as it does not here)."""
    by_name = {j.name: j for j in joints}
    out = {}
    for j in joints:
        if j.name not in keep:
            continue
        offset, p = j.offset.copy(), j.parent
        while p is not None and p.name not in keep:
            offset += p.offset
            p = p.parent
        out[j.name] = Joint(j.name, out[p.name] if p else None, offset)
        out[j.name].channels = j.channels
    for j in out.values():
        if j.parent:
            j.parent.children.append(j)
    for j in out.values():
        if not j.children:  # a leaf: its old end site, or where its first child started
            old = by_name[j.name]
            kids = [k for k in joints if k.parent is old]
            j.end = old.end if old.end is not None else (kids[0].offset if kids else [0, 5, 0])
    return list(out.values())


def linked(joints):
    for j in joints:
        j.children = [k for k in joints if k.parent is j]
    return joints


def header(joints):
    lines = ["HIERARCHY"]

    def emit(j, depth):
        ind = "\t" * depth
        lines.append(f"{ind}{'ROOT' if j.parent is None else 'JOINT'} {j.name}")
        lines.append(ind + "{")
        lines.append(f"{ind}\tOFFSET {j.offset[0]:.6f} {j.offset[1]:.6f} {j.offset[2]:.6f}")
        lines.append(f"{ind}\tCHANNELS {len(j.channels)} {' '.join(j.channels)}")
        for k in j.children:
            emit(k, depth + 1)
        if not j.children:
            e = j.end if j.end is not None else np.zeros(3)
            lines.extend([f"{ind}\tEnd Site", ind + "\t{",
                          f"{ind}\t\tOFFSET {e[0]:.6f} {e[1]:.6f} {e[2]:.6f}", ind + "\t}"])
        lines.append(ind + "}")

    emit(joints[0], 0)
    return "\n".join(lines) + "\n"


def phrases(rng, seconds):
    """[(onset s, length s, stressed)] per phrase; phrases apart by pauses of 0.4-1.2 s."""
    t, out = rng.uniform(0.3, 0.8), []
    while t < seconds - 1.0:
        syl = []
        for _ in range(rng.integers(4, 11)):
            length = rng.uniform(0.14, 0.26)
            if t + length > seconds - 0.3:
                break
            syl.append([t, length, False])
            t += length + rng.uniform(0.02, 0.06)
        # About one syllable in three stressed, never two in a row, at least one per phrase.
        k = int(rng.integers(0, min(2, len(syl)))) if syl else 0
        while k < len(syl):
            syl[k][2] = True
            k += int(rng.integers(2, 5))
        if syl:
            out.append(syl)
        t += rng.uniform(0.4, 1.2)
    return out


VOWELS = [(700, 1200), (400, 2000), (300, 2300), (500, 900), (350, 800)]  # F1, F2 in Hz


def speech(rng, phrase_list, seconds, rate):
    n = int(round(seconds * rate))
    out = 0.003 * rng.normal(size=n)  # room noise
    for syl in phrase_list:
        f_start = rng.uniform(100, 150)
        for i, (onset, length, stressed) in enumerate(syl):
            m = int(length * rate)
            a = int(onset * rate)
            m = min(m, n - a)
            tau = np.arange(m) / rate
            # A falling pitch over the phrase, raised on stress.
            f0 = f_start * (1 - 0.2 * i / len(syl)) * (1.15 if stressed else 1.0)
            f0 = f0 * (1 + 0.03 * np.sin(2 * np.pi * 5 * tau))
            phase = 2 * np.pi * np.cumsum(f0) / rate
            f1, f2 = VOWELS[rng.integers(len(VOWELS))]
            voice = np.zeros(m)
            for h in range(1, 40):
                fh = h * f0[0]
                if fh > rate / 2 - 200:
                    break
                gain = (1 + 3 * np.exp(-((fh - f1) / 120) ** 2) + 2 * np.exp(-((fh - f2) / 180) ** 2)) / h
                voice += gain * np.sin(h * phase)
            # Fast attack, slower decay; a short noise burst as the consonant.
            env = (1 - np.exp(-tau / 0.012)) * np.cos(0.5 * np.pi * tau / length) ** 1.5
            burst = np.exp(-tau / 0.015) * rng.normal(size=m) * 0.3
            loud = 1.0 if stressed else 0.3
            out[a:a + m] += loud * 0.25 * (env * voice / 3 + burst)
    return np.clip(out, -1, 1)


def motion(rng, joints, pose, phrase_list, seconds, fps):
    frames = int(round(seconds * fps))
    t = np.arange(frames) / fps
    columns = [(j.name, c) for j in joints for c in j.channels]
    index = {key: i for i, key in enumerate(columns)}
    vals = np.array([[pose.get(key, 0.0) for key in columns]] * frames)
    for axis in ("Xposition", "Zposition"):
        if ("Hips", axis) in index:
            vals[:, index[("Hips", axis)]] = 1.0 * np.sin(2 * np.pi * rng.uniform(0.05, 0.15) * t
                                                          + rng.uniform(0, 2 * np.pi))
    # Sway: slow (0.1-0.35 Hz), small, everywhere; strokes come on top of it.
    for name, degrees in SWAY_JOINTS.items():
        for c in ("Zrotation", "Yrotation", "Xrotation"):
            if (name, c) in index:
                f, ph = rng.uniform(0.1, 0.35), rng.uniform(0, 2 * np.pi)
                vals[:, index[(name, c)]] += degrees * np.sin(2 * np.pi * f * t + ph)
    for syl in phrase_list:
        # This phrase's form: which arms, and a direction and sign per arm joint.
        sides = [["Left", "Right"], ["Left"], ["Right"]][rng.integers(3)]
        form = {}
        for side in sides:
            for j, name in enumerate(ARM_JOINTS):
                d = rng.normal(size=3)
                form[side + name] = STROKE_DEGREES[j] * d / np.linalg.norm(d)
        for onset, _, stressed in syl:
            if not stressed:
                continue
            tau = (t - onset - STROKE_DELAY) / STROKE_SECONDS
            inside = (tau >= 0) & (tau <= 1)
            shape = np.where(inside, np.sin(np.pi * np.clip(tau, 0, 1)) ** 2, 0.0)
            for name, d in form.items():
                for c, amount in zip(("Zrotation", "Yrotation", "Xrotation"), d):
                    if (name, c) in index:
                        vals[:, index[(name, c)]] += amount * shape
    return vals


def wav_bytes(audio, rate, bits):
    if bits == 16:
        pcm = (audio * 32767).round().astype("<i2").tobytes()
    else:  # 8-bit WAV is unsigned
        pcm = (audio * 127 + 128).round().clip(0, 255).astype("u1").tobytes()
    width = bits // 8
    return (b"RIFF" + (36 + len(pcm)).to_bytes(4, "little") + b"WAVEfmt " + (16).to_bytes(4, "little")
            + (1).to_bytes(2, "little") + (1).to_bytes(2, "little") + rate.to_bytes(4, "little")
            + (rate * width).to_bytes(4, "little") + width.to_bytes(2, "little")
            + bits.to_bytes(2, "little") + b"data" + len(pcm).to_bytes(4, "little") + pcm)


def textgrid(phrase_list, seconds):
    items, last = [], 0.0
    for syl in phrase_list:
        for onset, length, stressed in syl:
            if onset > last:
                items.append((last, onset, ""))
            items.append((onset, onset + length, "BA" if stressed else "ba"))
            last = onset + length
    items.append((last, seconds, ""))
    out = ['File type = "ooTextFile"', 'Object class = "TextGrid"', "", "xmin = 0",
           f"xmax = {seconds}", "tiers? <exists>", "size = 1", "item []:", "    item [1]:",
           '        class = "IntervalTier"', '        name = "words"', "        xmin = 0",
           f"        xmax = {seconds}", f"        intervals: size = {len(items)}"]
    for i, (a, b, w) in enumerate(items, 1):
        out += [f"        intervals [{i}]:", f"            xmin = {a:.4f}",
                f"            xmax = {b:.4f}", f'            text = "{w}"']
    return "\n".join(out) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=pathlib.Path, required=True, help="folder to write (made)")
    ap.add_argument("--takes", type=int, default=30, help="number of takes (default 30)")
    ap.add_argument("--seconds", type=float, default=60.0, help="seconds per take (default 60)")
    ap.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    ap.add_argument("--layout", choices=sorted(LAYOUT_FPS), default="zeggs")
    ap.add_argument("--upper-body", action="store_true",
                    help=f"the {len(UPPER_BODY)}-joint upper body only (a CI-sized set)")
    ap.add_argument("--rate", type=int, default=16000, help="audio sample rate (default 16000)")
    ap.add_argument("--bits", type=int, choices=[8, 16], default=16, help="audio sample bits")
    ap.add_argument("--speakers", type=int, default=4, help="beat layout: speaker folders")
    ap.add_argument("--form-seed", type=int, default=0,
                    help="redraw what the audio does not decide (stroke forms, sway), keeping the "
                         "speech and the stroke times: what an ideal sampler could make (default 0)")
    a = ap.parse_args()
    for flag, value, low in (("--takes", a.takes, 1), ("--seconds", a.seconds, 2),
                             ("--rate", a.rate, 4000), ("--speakers", a.speakers, 1)):
        if value < low:
            sys.exit(f"make_synthetic_gestures.py: {flag} {value:g}: expected at least {low}")
    if a.out.exists() and not a.out.is_dir():
        sys.exit(f"make_synthetic_gestures.py: --out {a.out}: not a folder")
    sources = sorted((REPO / "data/zeggs").glob("*.bvh"))
    if not sources:
        sys.exit(f"make_synthetic_gestures.py: no ZEGGS skeleton in {REPO / 'data/zeggs'}")
    joints, pose = read_skeleton(sources[0])
    joints = reduced(joints, set(UPPER_BODY)) if a.upper_body else linked(joints)
    fps = LAYOUT_FPS[a.layout]
    head = header(joints)
    for k in range(a.takes):
        rng = np.random.default_rng([a.seed, k])
        plist = phrases(rng, a.seconds)
        audio = speech(rng, plist, a.seconds, a.rate)
        # What the audio does not decide (the forms, the sway) from a stream of its own.
        vals = motion(np.random.default_rng([a.seed, k, a.form_seed]), joints, pose, plist,
                      a.seconds, fps)
        if a.layout == "zeggs":
            a.out.mkdir(parents=True, exist_ok=True)
            stem = a.out / f"synthetic_{k:03d}"
        else:
            sid = k % a.speakers + 1
            (a.out / str(sid)).mkdir(parents=True, exist_ok=True)
            stem = a.out / str(sid) / f"{sid}_synthetic_0_{k + 1}_{k + 1}"
            stem.with_suffix(".TextGrid").write_text(textgrid(plist, a.seconds))
        stem.with_suffix(".wav").write_bytes(wav_bytes(audio, a.rate, a.bits))
        with open(stem.with_suffix(".bvh"), "w") as f:
            f.write(head + f"MOTION\nFrames: {len(vals)}\nFrame Time: {1 / fps:.10f}\n")
            np.savetxt(f, vals, fmt="%.2f")
    print(f"{a.out}: {a.takes} takes of {a.seconds:g} s, {a.layout} layout, {len(joints)} joints, "
          f"{fps} fps")


if __name__ == "__main__":
    main()
