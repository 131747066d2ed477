#!/usr/bin/env bash
# bench/restart.sh on a simulated robot run (64x64, 40 frames): without snapshots the restarted
# server fuses all 39 stored frames; with one every 10 frames it starts from the snapshot of
# frames 0-29 and fuses the 9 since. Skipped when the server or the agent is not built.
# Usage: bash test_restart.sh <path-to-sightline> <project-root>
set -euo pipefail
SL=$1
ROOT=$2
BUILD=$(cd "$(dirname "$SL")/../.." && pwd)
if [ ! -x "$BUILD/server/sightline-server" ] || [ ! -x "$BUILD/robot_agent/sightline-agent" ]; then
  echo "SKIPPED: sightline-server or sightline-agent not built"
  exit 0
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$SL" simulate "$tmp/run" --scene room --trajectory robot-run >/dev/null 2>&1
bash "$ROOT/bench/restart.sh" "$BUILD" "$tmp/run" "$tmp/run/sensor.json" 40 0 10 | tee "$tmp/out"
grep -qx -- "--map-snapshot-every 0: session 'k': tracker restored from 39 frames in .* s (map fused again)" \
  "$tmp/out" || fail "without snapshots: expected a restore from all 39 frames"
grep -qx -- "--map-snapshot-every 10: session 'k': tracker restored from its map snapshot of frames 0-29 and the 9 frames since in .* s" \
  "$tmp/out" || fail "with snapshots every 10 frames: expected a restore from the snapshot of frames 0-29"
grep -qx "  snapshot stored: frames 0-39, [0-9]* bytes" "$tmp/out" ||
  fail "expected the snapshot after frame 40 to be stored"
echo "PASS: restart from a map snapshot"
