#!/usr/bin/env bash
# Runs Sightline's benchmarks from a build directory and prints the results (docs/benchmarks.md).
#   bash bench/run.sh BUILD_DIR      (./dev bench does this with build/release)
# Google Benchmark runs 5 repetitions and reports mean, median, stddev and cv; both programs are
# pinned to CPU 0 with taskset when it is available, so the numbers are single-core.
set -euo pipefail
BUILD=${1:?usage: bash bench/run.sh BUILD_DIR}
ICP="$BUILD/bench/sightline_bench_icp"
SPEED="$BUILD/bench/sightline_bench_speed"
for exe in "$ICP" "$SPEED"; do
  [ -x "$exe" ] || { echo "run.sh: $exe not built (cmake --build $BUILD --target $(basename "$exe"))" >&2; exit 1; }
done
PIN=()
command -v taskset >/dev/null && PIN=(taskset -c 0)

echo "== machine"
echo "date:    $(date -u '+%Y-%m-%d %H:%M:%S UTC')"
echo "nproc:   $(nproc)"
echo "cpu:     $(lscpu | grep 'Model name' | sed 's/Model name: *//')"
echo "load:    $(cut -d' ' -f1-3 /proc/loadavg) (1, 5, 15 min)"
echo "pinned:  ${PIN[*]:-no (taskset missing)}"
echo "commit:  $(git -C "$(dirname "$0")/.." rev-parse --short HEAD 2>/dev/null || echo unknown)"
echo

echo "== sightline_bench_icp (5 repetitions; aggregates)"
"${PIN[@]}" "$ICP" --benchmark_repetitions=5 --benchmark_report_aggregates_only=true \
  ${SIGHTLINE_BENCH_ARGS:-}
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
echo

echo "== sightline_bench_speed"
"${PIN[@]}" "$SPEED"
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
echo

echo "== peer: Open3D point-to-plane ICP on the 640x480 pair (bench/peer_open3d.py)"
EXPORT="$BUILD/bench/sightline_bench_export"
if [ -x "$EXPORT" ] && /usr/bin/python3 -c "import open3d" 2>/dev/null; then
  PEER_DIR=$(mktemp -d)
  trap 'rm -rf "$PEER_DIR"' EXIT
  "$EXPORT" "$PEER_DIR"
  OMP_NUM_THREADS=1 "${PIN[@]}" /usr/bin/python3 "$(dirname "$0")/peer_open3d.py" "$PEER_DIR"
  echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
else
  echo "skipped: needs $EXPORT and python3-open3d (apt-get install -y python3-open3d)"
fi

echo
echo "== peers on a real sequence: 7-Scenes redkitchen-300, Sightline and Open3D in one run"
DATA="$(cd "$(dirname "$0")/.." && pwd)/../shared/data/7scenes-redkitchen-300"
SL="$BUILD/clients/cli/sightline"
if [ ! -d "$DATA" ]; then
  echo "skipped: $DATA absent"
elif ! /usr/bin/python3 -c "import open3d" 2>/dev/null; then
  echo "skipped: needs python3-open3d (apt-get install -y python3-open3d)"
else
  SEQ_DIR=$(mktemp -d)
  # The default tracker and the paper's.
  for flags in "--method default" "--method paper"; do
    echo "-- sightline track $flags"
    # shellcheck disable=SC2086
    "${PIN[@]}" "$SL" track "$DATA" --sensor 7scenes -o "$SEQ_DIR/sightline.tum" $flags \
      --stats-json "$SEQ_DIR/stats.json" | grep -E "ATE|frames,"
    /usr/bin/python3 -c "import json,sys; s=json.load(open(sys.argv[1])); m=s['registration_ms']; c=s['registration_cpu_ms']; print('   registration %.1f ms/frame median, %.1f p95 (wall); CPU %.1f median, %.1f p95' % (m['median'], m['p95'], c['median'], c['p95']))" "$SEQ_DIR/stats.json"
  done
  echo "-- open3d (bench/peer_open3d_sequence.py: voxel 2 cm, point-to-plane, frame to frame)"
  OMP_NUM_THREADS=1 "${PIN[@]}" /usr/bin/python3 "$(dirname "$0")/peer_open3d_sequence.py" \
    "$DATA" "$SEQ_DIR/open3d.tum"
  "$SL" evaluate "$DATA/groundtruth.txt" "$SEQ_DIR/open3d.tum" | grep -E "ate|rpe"
  rm -rf "$SEQ_DIR"
fi
echo

echo "== the service: sightline_bench_service (real server on loopback, N paced simulated agents)"
SERVICE="$BUILD/bench/sightline_bench_service"
if [ -x "$SERVICE" ]; then
  "$SERVICE" --sessions 1,4,8,16,24,32 --seconds 10 2>/dev/null
  "$SERVICE" --width 320 --height 240 --rate 10 --sessions 1,2,4 --seconds 10 2>/dev/null
else
  echo "skipped: $SERVICE not built"
fi
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
