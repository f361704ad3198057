#!/usr/bin/env bash
# The main job on the bundled sample: make a casg-small model (seeded; or use MODEL=dir),
# generate gestures for the 69 s ZEGGS speech on Vulkan, and draw a contact sheet of them.
# Run from the repository root after the build; outputs go to build/demo/.
set -euo pipefail
cd "$(dirname "$0")/.."
casg=./build/casg
out=build/demo
mkdir -p "$out"
model=${MODEL:-$out/casg-small}
if [ ! -f "$model/config.json" ]; then
  "$casg" init --preset casg-small --skeleton data/zeggs/067_Speech_2_x_1_0.bvh --seed 1 --out "$model"
fi
"$casg" generate --model "$model" --audio data/zeggs/067_Speech_2_x_1_0.wav --out "$out/gesture.bvh"
"$casg" motion info "$out/gesture.bvh"
"$casg" render --bvh "$out/gesture.bvh" --out "$out/gesture.png"
echo "demo: wrote $out/gesture.bvh and its contact sheet $out/gesture.png"
