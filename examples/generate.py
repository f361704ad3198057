#!/usr/bin/env python3
"""Speech in, gesture BVH out, through the casg Python bindings (docs/PYTHON.md).

    PYTHONPATH=build/python python3 examples/generate.py MODEL_DIR speech.wav gesture.bvh [--style ref.bvh]
"""
import argparse
import sys

import casg


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model", help="model directory (casg init / casg train)")
    ap.add_argument("audio", help="speech audio (WAV, FLAC, OGG; any rate)")
    ap.add_argument("out", help="output BVH")
    ap.add_argument("--style", help="reference BVH on the model's skeleton")
    ap.add_argument("--device", default="vulkan", choices=["vulkan", "cpu"])
    args = ap.parse_args()
    try:
        model = casg.Model(args.model, device=args.device)
        pcm, rate = casg.load_audio(args.audio)
        frames = model.generate(pcm, rate, style=args.style)
        casg.write_bvh(args.out, model.to_bvh(frames), decimals=6)
    except (OSError, ValueError, RuntimeError) as e:
        sys.exit(f"generate.py: {e}")
    print(f"{args.out}: {len(frames)} frames ({len(frames) / model.fps:.2f} s)")


if __name__ == "__main__":
    main()
