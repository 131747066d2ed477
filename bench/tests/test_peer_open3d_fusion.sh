#!/usr/bin/env bash
# bench/peer_open3d_fusion.py (Open3D's frame-to-model tracking, bench/peers.sh's "o3d-tsdf"):
# a real Open3D process on the first 60 frames of 7-Scenes. Checks one pose per frame, that it
# tracks the camera (an ATE well under that of standing still at the first pose, and under 1 cm),
# and that a dataset without its index files is refused with a message. Skipped when
# python3-open3d or the 7-Scenes data is absent.
# Usage: bash test_peer_open3d_fusion.sh <sightline> <project-root>
set -euo pipefail
SL=$1 ROOT=$2
DATA="$ROOT/../shared/data/7scenes-redkitchen-300"
skip=""
/usr/bin/python3 -c "import open3d" 2>/dev/null || skip="python3-open3d not installed"
[ -f "$DATA/depth.txt" ] || skip="${skip:+$skip; }7-Scenes data absent"
[ -z "$skip" ] || { echo "SKIP: $skip"; exit 0; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

OMP_NUM_THREADS=1 /usr/bin/python3 "$ROOT/bench/peer_open3d_fusion.py" "$DATA" "$tmp/o3d.tum" \
  --max-frames 60 | tee "$tmp/out"
grep -q "60 frames (0 not tracked)" "$tmp/out" || fail "expected 60 frames, all tracked"
[ "$(grep -vc '^#' "$tmp/o3d.tum")" = 60 ] || fail "expected 60 poses in the trajectory"
# Standing still at the first pose: what an odometry that never moves would score.
first=$(grep -v '^#' "$tmp/o3d.tum" | head -1 | cut -d' ' -f2-)
grep -v '^#' "$tmp/o3d.tum" | awk -v pose="$first" '{print $1, pose}' >"$tmp/still.tum"
ate() { "$SL" evaluate "$DATA/groundtruth.txt" "$1" | awk '$1 == "ate_rmse_m:" {print $2}'; }
tracked=$(ate "$tmp/o3d.tum") still=$(ate "$tmp/still.tum")
echo "check: ATE $tracked m tracked, $still m standing still"
awk -v a="$tracked" -v s="$still" 'BEGIN { exit !(a < 0.01 && a < s / 3) }' ||
  fail "Open3D's frame-to-model run does not follow the camera ($tracked m, still $still m)"

echo "check: a folder without depth.txt is refused"
mkdir "$tmp/empty"
if /usr/bin/python3 "$ROOT/bench/peer_open3d_fusion.py" "$tmp/empty" "$tmp/x.tum" 2>"$tmp/err"; then
  fail "an empty folder was accepted"
fi
grep -q "has no depth.txt" "$tmp/err" || fail "empty folder: $(cat "$tmp/err")"
echo "PASS"
