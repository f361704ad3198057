#!/usr/bin/env bash
# Gestures for speech no one recorded: tools/say_passage.txt spoken by espeak-ng in two voices
# (`casg say`), each take scored by `casg eval` against its own delayed controls, with its speed
# and frozen fraction (docs/EVAL.md "Speech from espeak-ng"). Run after tools/demo.sh (its model,
# or MODEL=dir); outputs go to build/say-eval/.
set -euo pipefail
cd "$(dirname "$0")/.."
casg=./build/casg
model=${MODEL:-build/demo/casg-small-zeggs}
out=build/say-eval
mkdir -p "$out"
text=$(tr '\n' ' ' < tools/say_passage.txt)
for voice in en-us en-gb+f3; do
  name=${voice//+/_}
  "$casg" say "$text" --model "$model" --voice "$voice" --out "$out/$name"
  "$casg" eval --audio "$out/$name.wav" --motion "$out/$name.bvh" --json "$out/$name.json"
done
echo "eval_say: scores in $out/*.json"
