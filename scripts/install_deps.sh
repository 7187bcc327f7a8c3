#!/usr/bin/env bash
# Installs every Debian package segnav needs, and the npm dev packages of the browser tests.
# Idempotent: packages already present are skipped; nothing is fetched outside Debian and npm.
# With --test, also the packages only the tests use (Slurm and munge for the cluster tests).
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(
  build-essential cmake ninja-build pkg-config git lld
  libeigen3-dev libopencv-dev libembree-dev libassimp-dev
  libfastrtps-dev fastddsgen fastdds-tools
  libtorch-dev libopenblas0-pthread libgloo-dev
  libboost-dev zlib1g-dev libsqlite3-dev sqlite3 nlohmann-json3-dev libcli11-dev libspdlog-dev libfmt-dev
  libopencv-videoio-dev libwebp-dev libcairo2-dev fonts-dejavu-core
  libgtest-dev libgmock-dev
  chromium
)
# --test: what only the tests need besides: a real one-node Slurm cluster (tests/slurm).
if [ "${1:-}" = "--test" ]; then
  packages+=(slurm-wlm slurm-client munge iproute2)
fi
# Node.js and npm: Debian's, unless the machine already has a node with npm.
command -v npm >/dev/null 2>&1 || packages+=(nodejs npm)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -gt 0 ]; then
  echo "installing: ${missing[*]}"
  sudo_cmd=""
  [ "$(id -u)" -ne 0 ] && sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# Browser tests drive Debian's chromium through playwright-core (no browser download).
if [ -f package.json ] && [ ! -d node_modules/playwright-core ]; then
  npm ci --no-audit --no-fund 2>/dev/null || npm install --no-audit --no-fund
fi
