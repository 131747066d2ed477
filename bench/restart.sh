#!/usr/bin/env bash
# How long a killed server takes to restore a frame-to-model session, with and without map
# snapshots (docs/benchmarks.md): N-1 frames of a dataset into session k through the agent,
# kill -9 of the server, a new server on the same database, then frame N; prints the restarted
# server's "tracker restored ..." line and the stored snapshot's size.
# Usage: bash bench/restart.sh BUILD DATASET_DIR SENSOR N [SNAPSHOT_EVERY...]
#   e.g. bash bench/restart.sh build/release ../shared/data/7scenes-redkitchen-300 7scenes 300 0 100
set -euo pipefail
BUILD=$(cd "${1:?the build folder}" && pwd)
DATA=${2:?a dataset folder}
SENSOR=${3:?a sensor preset or sensor.json}
FRAMES=${4:?the frame count}
shift 4
[ -d "$DATA" ] || { echo "SKIP: $DATA absent"; exit 0; }
export SIGHTLINE_INSECURE_PLAINTEXT=1
# The server on core 0 and the agent on core 1 when there are two.
pin0=() pin1=()
if [ "$(nproc)" -ge 2 ]; then pin0=(taskset -c 0) pin1=(taskset -c 1); fi
port=$(/usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
pid="" tmp=""
trap 'kill -9 "$pid" 2>/dev/null || true; rm -rf "$tmp"' EXIT
for every in "${@:-0 1000}"; do
  tmp=$(mktemp -d)
  start() {
    "${pin0[@]}" "$BUILD/server/sightline-server" --db "$tmp/db.sqlite" --insecure-plaintext \
      --no-auth --listen "127.0.0.1:$port" --map-snapshot-every "$every" >"$tmp/out" 2>"$tmp/err.$1" &
    pid=$!
    for _ in $(seq 100); do grep -q "listening on" "$tmp/out" 2>/dev/null && break; sleep 0.1; done
  }
  agent() {
    "${pin1[@]}" "$BUILD/robot_agent/sightline-agent" --server "127.0.0.1:$port" --session k \
      --source "replay:$DATA" --sensor "$SENSOR" --rate max --frames "$1" --spool "$tmp/spool" \
      >/dev/null 2>&1
  }
  start 1
  agent $((FRAMES - 1))
  kill -9 "$pid"
  wait "$pid" 2>/dev/null || true
  : >"$tmp/out"
  start 2
  agent "$FRAMES"
  kill "$pid"
  wait "$pid" 2>/dev/null || true
  echo "--map-snapshot-every $every: $(grep -h "restored" "$tmp/err.2" | sed 's/^sightline-server: //')"
  echo "  snapshot stored: $(sqlite3 "$tmp/db.sqlite" "SELECT 'frames 0-' || (frames - 1) || ', ' || length(data) || ' bytes' FROM map_snapshots")"
  rm -rf "$tmp"
done
