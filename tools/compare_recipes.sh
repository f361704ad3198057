#!/usr/bin/env bash
# Trains the generator on the bundled ZEGGS take (first 55 s; the last 14 s held out) under
# several recipes, each from the same stage-1 (SEM) model and for the same wall time, then
# generates the whole take's speech and scores it with `casg eval` on the training part and on
# the held-out part, with the SEM at weight 1 and without it (docs/TRAINING.md "Recipes, measured").
#
#   tools/compare_recipes.sh OUT BUDGET RUN...   BUDGET = minutes, or iN for N iterations;
#                                                RUN = name=[binary:]flags for `train gen`
#                                                [| flags for `generate`]
#   tools/compare_recipes.sh build/recipes 4 'casg=' 'tf=--teacher-forcing' 'old=/tmp/casg_old:' \
#     'mdn=--head mdn|--temperature 1 --seed 2'
#
# A run's binary defaults to $CASG or ./build/casg (another one, e.g. an older build, trains only; the
# current build generates and scores every run). Writes OUT/<name>/{model,gen,gen_nosem}.bvh,
# eval JSONs, and OUT/summary.md (a table; python3 reads the JSONs).
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -ge 3 ] || { sed -n 2,13p "$0"; exit 2; }
out=$1 budget=(--minutes "$2")
[[ $2 == i* ]] && budget=(--iterations "${2#i}")
shift 2
casg=${CASG:-./build/casg}  # the binary that trains by default, generates and scores
take=data/zeggs/067_Speech_2_x_1_0
mkdir -p "$out"
if [ ! -f "$out/cache/index.json" ]; then
  "$casg" data prepare --data data/zeggs --out "$out/cache" --val-seconds 14 --overwrite --quiet
fi
if [ ! -f "$out/sem/config.json" ]; then
  "$casg" train sem --cache "$out/cache" --out "$out/sem" --device cpu --iterations 250 --batch 32 \
    --val-every 50 --quiet
fi
frames=$(awk '/^Frames:/ {print $2}' "$take.bvh")
end=$(awk -v n="$frames" 'BEGIN {printf "%.3f", n / 30}')
segments=("train 0:55" "held-out 55:$end")
for run in "$@"; do
  name=${run%%=*} spec=${run#*=}
  gen_flags=
  if [[ $spec == *'|'* ]]; then gen_flags=${spec#*|} spec=${spec%%|*}; fi
  bin=$casg flags=$spec
  if [[ $spec == *:* ]]; then bin=${spec%%:*} flags=${spec#*:}; fi
  dir=$out/$name
  rm -rf "$dir"
  mkdir -p "$dir"
  cp -r "$out/sem" "$dir/model"
  rm -f "$dir/model"/train-gen.*
  # shellcheck disable=SC2086  # flags are words
  "$bin" train gen --cache "$out/cache" --model "$dir/model" --device cpu "${budget[@]}" \
    --val-every 50 --quiet $flags | tee "$dir/train.txt"
  # The SEM at full weight (new models have it off: docs/TRAINING.md "The SEM, crossfaded").
  # shellcheck disable=SC2086
  "$casg" generate --model "$dir/model" --audio "$take.wav" --out "$dir/gen.bvh" --sem-weight 1 $gen_flags > /dev/null
  # shellcheck disable=SC2086
  "$casg" generate --model "$dir/model" --audio "$take.wav" --out "$dir/gen_nosem.bvh" --no-sem $gen_flags > /dev/null
  for s in "${segments[@]}"; do
    part=${s%% *} range=${s#* }
    for v in gen gen_nosem; do
      "$casg" eval --audio "$take.wav" --motion "$dir/$v.bvh" --reference "$take.bvh" --segment "$range" \
        --json "$dir/$v.$part.json" > /dev/null
    done
  done
done
for s in "${segments[@]}"; do
  part=${s%% *} range=${s#* }
  "$casg" eval --baseline mean-pose --audio "$take.wav" --reference "$take.bvh" --segment "$range" \
    --json "$out/mean_pose.$part.json" > /dev/null
done
python3 - "$out" "$@" <<'EOF'
import json, sys
out, runs = sys.argv[1], [r.split("=", 1)[0] for r in sys.argv[2:]]
def row(label, path, role="generated"):
    d = json.load(open(path))
    e = d["beat_align"]["emage"]
    g, r = d["stats"][role], d["stats"]["reference"]
    # FID_k compares the motion with the recording: none for the recording itself.
    fid = f"{d['fid_k']['value']:.1f}" if role == "generated" and "fid_k" in d else "–"
    return (f"| {label} | {e[role]['score']:.3f} | {e[role]['margin']:+.3f} | "
            f"{g['speed_cm_s'] / r['speed_cm_s']:.2f} | {g['jerk_cm_s3'] / r['jerk_cm_s3']:.2f} | "
            f"{g['frozen_fraction']:.2f} | {fid} | {g['l1div']:.2f} |")
lines = []
for part in ["train", "held-out"]:
    lines += [f"\n**{part}**\n", "| motion | EMAGE | margin | speed × rec. | jerk × rec. | frozen | FID_k | L1div |",
              "|---|---|---|---|---|---|---|---|"]
    first = f"{out}/{runs[0]}/gen_nosem.{part}.json"
    lines.append(row("recording", first, "reference"))
    for name in runs:
        lines.append(row(f"{name}, no SEM", f"{out}/{name}/gen_nosem.{part}.json"))
        lines.append(row(f"{name}, SEM", f"{out}/{name}/gen.{part}.json"))
    lines.append(row("mean pose", f"{out}/mean_pose.{part}.json"))
open(f"{out}/summary.md", "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
EOF
