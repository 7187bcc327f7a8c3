#!/usr/bin/env bash
# Install what is missing (the test-only packages too), build, and run every test (CTest: unit,
# integration, slurm, slow).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh --test
bash scripts/build.sh
cd build
ctest --output-on-failure -j"${SEGNAV_TEST_JOBS:-2}" --timeout 900
