#!/usr/bin/env bash
# The main job on the bundled sample: train a casg-small model on the ZEGGS take (both stages,
# a few minutes on the CPU backend; or use MODEL=dir), generate gestures for its 69 s of speech
# on Vulkan, draw a contact sheet of them and score them against the recording (casg eval); then
# speak a sentence with espeak-ng and gesture to it (casg say).
# Run from the repository root after the build; outputs go to build/demo/. SEM_ITERATIONS /
# GEN_ITERATIONS set the training lengths.
set -euo pipefail
cd "$(dirname "$0")/.."
casg=./build/casg
out=build/demo
mkdir -p "$out"
model=${MODEL:-$out/casg-small-zeggs}
if [ ! -f "$model/config.json" ]; then
  # First 55 s train, last 14 s validation; no transcript, so the SEM trains without the CLIP term.
  "$casg" data prepare --data data/zeggs --out "$out/cache" --val-seconds 14 --overwrite --quiet
  "$casg" train sem --cache "$out/cache" --out "$model" --device cpu --iterations "${SEM_ITERATIONS:-250}" \
    --batch 32 --val-every 50 --quiet
  # The token head: the generator is fed a SEM code every 4 frames, which it predicts itself
  # (the most likely at generate's default temperature 0); docs/TRAINING.md "Generative heads,
  # measured": it moves at the recording's speed, where the regression head shrinks the strokes.
  "$casg" train gen --cache "$out/cache" --model "$model" --device cpu --iterations "${GEN_ITERATIONS:-800}" \
    --batch 16 --window 64 --val-every 50 --head tokens --quiet
fi
"$casg" generate --model "$model" --audio data/zeggs/067_Speech_2_x_1_0.wav --out "$out/gesture.bvh"
"$casg" motion info "$out/gesture.bvh"
"$casg" render --bvh "$out/gesture.bvh" --out "$out/gesture.png"
# How well it follows the speech, against the recording and the controls (docs/EVAL.md).
"$casg" eval --audio data/zeggs/067_Speech_2_x_1_0.wav --motion "$out/gesture.bvh" \
  --reference data/zeggs/067_Speech_2_x_1_0.bvh --json "$out/eval.json" --plot "$out/eval.png"
# Speech no one recorded: a sentence spoken by espeak-ng, its words' times and the gestures, and a
# video of them (casg say; docs/CLI.md).
"$casg" say "Hello, and welcome. This is casg: it speaks, and it moves its hands as it speaks." \
  --model "$model" --out "$out/hello" --render
echo "demo: wrote $out/gesture.bvh, its contact sheet $out/gesture.png and its scores $out/eval.json, $out/eval.png; and $out/hello.{wav,TextGrid,bvh,mp4} from casg say (model: $model)"
