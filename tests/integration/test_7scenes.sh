#!/usr/bin/env bash
# Real data: 300 frames of 7-Scenes redkitchen (640x480 Kinect depth), tracked and evaluated.
# No accuracy bound (the numbers are reported); requires every frame processed and a finite ATE.
# Skipped when the data set is absent.
# Usage: bash test_7scenes.sh <path-to-sightline> <project-root>
set -euo pipefail
SL=$1
DATA="$2/../shared/data/7scenes-redkitchen-300"
if [ ! -f "$DATA/depth.txt" ]; then
  echo "SKIP: 7-Scenes data absent"
  exit 0
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

fail() { echo "FAIL: $*" >&2; exit 1; }

# The default tracker (its pyramid and sample budget spelled out): ~3 ms/frame tracking on one
# core (docs/benchmarks.md); the map at --mesh-width 160 is ~1 M vertices.
echo "== track 7-Scenes redkitchen (300 frames) --sensor 7scenes --pyramid 3 --max-samples 19200"
"$SL" track "$DATA" --sensor 7scenes -o "$tmp/t.tum" --pyramid 3 --max-samples 19200 \
  --mesh "$tmp/map.ply" 2>"$tmp/track.err" | tee "$tmp/track.out"
cat "$tmp/track.err" >&2
echo "== evaluate"
"$SL" evaluate "$DATA/groundtruth.txt" "$tmp/t.tum" | tee "$tmp/eval.out"

camera="track: camera from $DATA/camera-intrinsics.txt: 640x480, fx 585, fy 585, cx 320, cy 240 (the same as the 7scenes preset's)"
echo "check: the folder's camera-intrinsics.txt is read and said so"
grep -qxF "$camera" "$tmp/track.err" || fail "expected the line '$camera' on stderr"
processed=$(awk '$1 == "track:" && $3 == "frames," {print $2}' "$tmp/track.out")
echo "check: all 300 frames processed (got $processed)"
[ "$processed" = 300 ] || fail "expected 300 frames processed, got '$processed'"
poses=$(grep -cv '^#' "$tmp/t.tum" || true)
echo "check: TUM file has 300 poses (got $poses)"
[ "$poses" -eq 300 ] || fail "expected 300 poses, got $poses"
vertices=$(LC_ALL=C sed -n '1,/^end_header/p' "$tmp/map.ply" | awk '$2 == "vertex" {print $3}')
echo "check: the map is meshed at map size: 100 k < vertices < 3 M (got $vertices)"
[ "$vertices" -gt 100000 ] && [ "$vertices" -lt 3000000 ] || fail "map has '$vertices' vertices"
ate=$(awk '$1 == "ate_rmse_m:" {print $2}' "$tmp/eval.out")
echo "check: ATE is a finite number (got $ate)"
/usr/bin/python3 -c 'import math, sys; sys.exit(0 if math.isfinite(float(sys.argv[1])) else 1)' \
  "$ate" || fail "ATE '$ate' is not a finite number"
rpe_t=$(awk '$1 == "rpe_trans_rmse_m_per_delta:" {print $2}' "$tmp/eval.out")
rpe_r=$(awk '$1 == "rpe_rot_rmse_deg_per_delta:" {print $2}' "$tmp/eval.out")
echo "7-Scenes: ATE $ate m, RPE $rpe_t m / $rpe_r deg per 1 s"

echo "PASS: 7scenes"
