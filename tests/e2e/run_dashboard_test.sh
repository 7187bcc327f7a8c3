#!/usr/bin/env bash
# Runs the dashboard browser test against a fresh `segnav serve`.
# usage: tests/e2e/run_dashboard_test.sh PATH/TO/segnav
# Starts the server on a free loopback port with a temporary data folder, waits for /api/health,
# runs `node --test tests/e2e/dashboard.test.mjs`, stops the server and removes the folder on exit.
# Screenshots go to $SEGNAV_TEST_OUT (default: out/e2e under the repository); SEGNAV_TEST_PATTERN
# picks tests by name.
set -euo pipefail

segnav=${1:?usage: $0 PATH/TO/segnav}
segnav=$(cd "$(dirname "$segnav")" && pwd)/$(basename "$segnav")
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
cd "$repo"   # the server serves web_static/ and node finds node_modules/ from here

if [[ ! -d node_modules/playwright-core ]]; then
  echo "node_modules/playwright-core missing: run 'npm ci' in $repo" >&2
  exit 1
fi
# uPlot is normally copied by the build; keep a bare checkout working too.
if [[ ! -f web_static/vendor/uplot/uPlot.iife.min.js && -d node_modules/uplot/dist ]]; then
  mkdir -p web_static/vendor/uplot
  cp node_modules/uplot/dist/uPlot.iife.min.js node_modules/uplot/dist/uPlot.min.css web_static/vendor/uplot/
fi

data=$(mktemp -d "${TMPDIR:-/tmp}/segnav-e2e-XXXXXX")
server_pid=""
cleanup() {
  if [[ -n "$server_pid" ]] && kill -0 "$server_pid" 2>/dev/null; then
    kill "$server_pid" 2>/dev/null || true
    for _ in $(seq 50); do kill -0 "$server_pid" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$server_pid" 2>/dev/null || true
    wait "$server_pid" 2>/dev/null || true
  fi
  rm -rf "$data"
}
trap cleanup EXIT

port=$(node -e 'const s=require("net").createServer();s.listen(0,"127.0.0.1",()=>{console.log(s.address().port);s.close();})')
url="http://127.0.0.1:$port"
healthy() { node -e 'fetch(process.argv[1]).then((r) => process.exit(r.ok ? 0 : 1), () => process.exit(1))' "$url/api/health"; }

"$segnav" serve --host 127.0.0.1 --port "$port" --data "$data" >"$data/server.log" 2>&1 &
server_pid=$!

for _ in $(seq 150); do
  if healthy; then break; fi
  if ! kill -0 "$server_pid" 2>/dev/null; then
    echo "segnav serve exited early:" >&2; cat "$data/server.log" >&2; exit 1
  fi
  sleep 0.2
done
if ! healthy; then
  echo "segnav serve did not answer $url/api/health within 30 s:" >&2; cat "$data/server.log" >&2; exit 1
fi

export SEGNAV_URL="$url"
export SEGNAV_TEST_OUT="${SEGNAV_TEST_OUT:-$repo/out/e2e}"
status=0
# SEGNAV_TEST_PATTERN: run only the tests whose names match (node --test-name-pattern).
node --test ${SEGNAV_TEST_PATTERN:+--test-name-pattern="$SEGNAV_TEST_PATTERN"} tests/e2e/dashboard.test.mjs || status=$?
if [[ $status -ne 0 ]]; then
  echo "--- server log (tail) ---" >&2; tail -n 60 "$data/server.log" >&2
fi
exit $status
