#!/usr/bin/env bash
# Quick start: install what is missing, build, and run the main job on embedded defaults:
# generate a 5-room apartment and render it; prints where the images are.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
bash scripts/build.sh
mkdir -p data
./build/backend/segnav scene generate --seed 0 --rooms 5 --out data/scenes/apt_0.glb
./build/backend/segnav scene info data/scenes/apt_0.glb
echo "images:"
./build/backend/segnav render --scene data/scenes/apt_0.glb --width 256 --height 256 --out data/render/apt_0
