#!/usr/bin/env bash
# The SEM ablation (docs/TRAINING.md "The temporal SEM"): one trained generator with several
# stage-1 SEMs swapped in (the generator never sees the SEM in training, so only the SEM
# differs), each crossfaded at several weights, and the generator alone; `casg eval` of the ZEGGS
# take's training part (0-55 s) and held-out part, with the acceleration at the SEM's window hops
# (16 frames) and at its code boundaries (4 frames) over elsewhere.
#
#   tools/sem_ablation.sh OUT GENERATOR_MODEL SEM_MODEL...      WEIGHTS="0.25 0.5 1" by default
#
# Every model directory must come from the same cache (the same input statistics: checked).
# Writes OUT/<sem>/ (the swapped model), OUT/<run>.{bvh,train16,train4,held16,held4}.json and
# OUT/summary.md. $CASG or ./build/casg generates (on the CPU backend) and scores.
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -ge 3 ] || { sed -n 2,12p "$0"; exit 2; }
out=$1 gen_model=$2
shift 2
casg=${CASG:-./build/casg}
take=data/zeggs/067_Speech_2_x_1_0
mkdir -p "$out"

# GENERATOR_MODEL's tensors and config with SEM_MODEL's sem.* tensors and "sem" config.
swap_sem() {
  python3 - "$gen_model" "$1" "$2" <<'EOF'
import json, shutil, struct, sys
def read(path):
    raw = open(path, "rb").read()
    n = struct.unpack("<Q", raw[:8])[0]
    header = json.loads(raw[8:8 + n])
    meta = header.pop("__metadata__", None)
    return {k: (v["dtype"], v["shape"], raw[8 + n + v["data_offsets"][0]:8 + n + v["data_offsets"][1]])
            for k, v in header.items()}, meta
gen, sem, out = sys.argv[1:4]
g, meta = read(gen + "/model.safetensors")
s, _ = read(sem + "/model.safetensors")
for k in ("norm.input.mean", "norm.input.std"):
    if g[k][2] != s[k][2]:
        sys.exit(f"{sem}: {k} differs from {gen}'s: not trained on the same cache")
tensors = {k: v for k, v in g.items() if not k.startswith("sem.")}
tensors.update({k: v for k, v in s.items() if k.startswith("sem.")})
header, blobs, offset = {}, [], 0
for k in sorted(tensors):
    dtype, shape, data = tensors[k]
    header[k] = {"dtype": dtype, "shape": shape, "data_offsets": [offset, offset + len(data)]}
    offset += len(data)
    blobs.append(data)
if meta:
    header["__metadata__"] = meta
h = json.dumps(header).encode()
h += b" " * (-len(h) % 8)
shutil.rmtree(out, ignore_errors=True)
shutil.copytree(gen, out, ignore=shutil.ignore_patterns("train-*", "model.safetensors", "config.json"))
open(out + "/model.safetensors", "wb").write(struct.pack("<Q", len(h)) + h + b"".join(blobs))
config, sem_config = json.load(open(gen + "/config.json")), json.load(open(sem + "/config.json"))
config["version"], config["sem"] = sem_config["version"], sem_config["sem"]
json.dump(config, open(out + "/config.json", "w"), indent=2)
EOF
}

score() {  # RUN: generate OUT/RUN.bvh with the remaining arguments, then score it four ways
  local run=$1
  shift
  "$casg" generate --audio "$take.wav" --out "$out/$run.bvh" --device cpu "$@" > /dev/null
  for part in "train 0:55" "held 55:68.833"; do
    for period in 16 4; do
      "$casg" eval --audio "$take.wav" --motion "$out/$run.bvh" --reference "$take.bvh" --segment "${part#* }" \
        --boundaries "$period" --json "$out/$run.${part%% *}$period.json" > /dev/null
    done
  done
}

runs=(off)
score off --model "$gen_model" --no-sem
for sem in "$@"; do
  name=$(basename "$sem")
  swap_sem "$sem" "$out/$name"
  for w in ${WEIGHTS:-0.25 0.5 1}; do
    runs+=("${name}_w$w")
    score "${name}_w$w" --model "$out/$name" --sem-weight "$w"
  done
done

python3 - "$out" "${runs[@]}" <<'EOF'
import json, sys
out, runs = sys.argv[1], sys.argv[2:]
def cells(run, part, role="generated"):
    d, d4 = (json.load(open(f"{out}/{run}.{part}{p}.json")) for p in (16, 4))
    g, r = d["stats"][role], d["stats"]["reference"]
    fid = f"{d['fid_k']['value']:.1f}" if role == "generated" else "–"
    return (f"{d['beat_align']['emage'][role]['margin']:+.3f} | {g['speed_cm_s'] / r['speed_cm_s']:.2f} | "
            f"{g['jerk_cm_s3'] / r['jerk_cm_s3']:.2f} | {fid} | "
            f"{g['boundary_accel_ratio']:.2f} / {d4['stats'][role]['boundary_accel_ratio']:.2f}")
lines = ["| run | train: margin | speed × | jerk × | FID_k | boundaries × (16 / 4) "
         "| held-out: margin | speed × | jerk × | FID_k | boundaries × (16 / 4) |", "|---" * 11 + "|"]
lines.append(f"| the recording | {cells('off', 'train', 'reference')} | {cells('off', 'held', 'reference')} |")
lines += [f"| {run} | {cells(run, 'train')} | {cells(run, 'held')} |" for run in runs]
open(f"{out}/summary.md", "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
EOF
