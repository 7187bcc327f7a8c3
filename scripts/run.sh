#!/usr/bin/env bash
# Quick start: install what is missing, build (Release), and start the dashboard on embedded
# defaults: generated scene sets, SQLite and job files in ./data, http://127.0.0.1:8080.
# Extra arguments go to `segnav serve` (e.g. --port 9000).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
bash scripts/build.sh
mkdir -p data/episodes
if [ ! -f data/episodes/val_objectgoal.json.gz ]; then
  ./build/backend/segnav episodes generate --task objectgoal --scenes val --count 200 \
    --out data/episodes/val_objectgoal.json.gz
fi
exec ./build/backend/segnav serve --host 127.0.0.1 --port 8080 --data data "$@"
