#!/usr/bin/env bash
# Writes fuzz/corpus/: the seed inputs of every libFuzzer harness (fuzz/), small valid files
# of each format plus the malformed ones the tests already hold. Needs a normal build
# (build/casg) and Debian's python3-numpy and python3-soundfile.
#
#   bash tools/make_fuzz_corpus.sh
set -euo pipefail
cd "$(dirname "$0")/.."
CASG=${CASG:-build/casg}
OUT=fuzz/corpus
PY=/usr/bin/python3
rm -rf "$OUT"
mkdir -p "$OUT"/{bvh,wav,npy,safetensors,torch,transcript,config,cache_index,cache_files,checkpoint}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# BVH: the reader's regression files (valid and malformed).
cp tests/data/bvh/*.bvh "$OUT/bvh/"

# Audio: tiny files in every encoding the readers take, and the damaged ones.
$PY - "$OUT/wav" <<'EOF'
import sys, numpy as np, soundfile as sf
out = sys.argv[1]
t = np.arange(800) / 16000
x = 0.3 * np.sin(2 * np.pi * 440 * t)
sf.write(f"{out}/pcm16_mono.wav", x, 16000, subtype="PCM_16")
sf.write(f"{out}/pcm24_stereo.wav", np.stack([x, -x], 1), 16000, subtype="PCM_24")
sf.write(f"{out}/pcm_u8.wav", x, 8000, subtype="PCM_U8")
sf.write(f"{out}/float_mono.wav", x.astype(np.float32), 22050, subtype="FLOAT")
sf.write(f"{out}/mono.flac", x, 16000, subtype="PCM_16")
EOF
cp tests/data/audio/damaged/* "$OUT/wav/"

# Feature .npy with its sidecar: "<sidecar JSON>\0<npy>" (fuzz/fuzz_npy.cpp splits there).
"$CASG" motion encode --bvh tests/data/bvh/good.bvh --out "$work/f.npy" > /dev/null
{ cat "$work/f.json"; printf '\0'; cat "$work/f.npy"; } > "$OUT/npy/features_with_sidecar"
{ printf '\0'; cat "$work/f.npy"; } > "$OUT/npy/features_alone"

# Weight files.
cp tests/data/weights/fixture.safetensors "$OUT/safetensors/"
cp tests/data/weights/{fixture,nested,hostile_self,hostile_stride}.pt "$OUT/torch/"

# Transcripts.
cp tests/data/transcripts/* "$OUT/transcript/"
head -c 3000 data/beat2/2_scott_0_1_1.TextGrid > "$OUT/transcript/beat2_long_format_head.TextGrid"

# Configs: casg's own, WavLM's and CLIP's.
"$CASG" init --skeleton tests/data/bvh/good.bvh --out "$work/model" > /dev/null
cp "$work/model/config.json" "$OUT/config/casg.json"
cp tests/data/model/wavlm_large/config.json "$OUT/config/wavlm_large.json"
cp tests/data/model/clip/config.json "$OUT/config/clip_text.json"

# A tiny cache (one 2 s take of the 4-joint test skeleton): its clip files stay fixed while
# the fuzzer edits index.json.
mkdir -p "$work/data"
$PY - "$work/data" <<'EOF'
import math, sys, numpy as np, soundfile as sf
d = sys.argv[1]
head = open("tests/data/bvh/good.bvh").read().split("MOTION")[0]
channels = head.count("Xrotation") * 3 + 3
rows = [" ".join(f"{10 * math.sin(f / 5 + c):.4f}" for c in range(channels)) for f in range(60)]
open(f"{d}/take.bvh", "w").write(head + "MOTION\nFrames: 60\nFrame Time: 0.0333333\n" + "\n".join(rows) + "\n")
t = np.arange(32000) / 16000
sf.write(f"{d}/take.wav", 0.3 * np.sin(2 * np.pi * 220 * t) * (1 + np.sin(2 * np.pi * 2 * t)), 16000, subtype="PCM_16")
EOF
"$CASG" data prepare --data "$work/data" --out "$work/cache" --no-mirror --val-seconds 0.5 --quiet > /dev/null
cp "$work/cache/index.json" "$OUT/cache_index/"
(cd "$work/cache" && find . -type f ! -name index.json -exec cp --parents {} "$OLDPWD/$OUT/cache_files/" \;)

# A checkpoint's shape: a safetensors file with the training state as JSON bytes.
$PY - "$OUT/checkpoint/tiny.safetensors" <<'EOF'
import json, struct, sys, numpy as np
state = json.dumps({"stage": "gen", "iteration": 3, "epoch": 0, "cursor": 5, "rng": [1, 2, 3],
                    "best_val": 0.5}).encode()
tensors = {"train.state_json": np.frombuffer(state, np.uint8).astype(np.float32),
           "gen.out.weight": np.arange(6, dtype=np.float32).reshape(2, 3),
           "adam.m.gen.out.weight": np.zeros((2, 3), np.float32)}
header, blobs, off = {"__metadata__": {"format": "casg-checkpoint"}}, [], 0
for k, v in tensors.items():
    b = v.tobytes()
    header[k] = {"dtype": "F32", "shape": list(v.shape), "data_offsets": [off, off + len(b)]}
    blobs.append(b)
    off += len(b)
h = json.dumps(header).encode()
h += b" " * (-len(h) % 8)
open(sys.argv[1], "wb").write(struct.pack("<Q", len(h)) + h + b"".join(blobs))
EOF
du -sh "$OUT"/* | sort -h | tail -3
echo "fuzz corpus written to $OUT ($(find "$OUT" -type f | wc -l) files)"
