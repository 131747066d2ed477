#!/usr/bin/env bash
# Real data: 300 frames of 7-Scenes redkitchen (640x480 Kinect depth), tracked and evaluated.
# No accuracy bound (the numbers are reported); requires every frame processed and a finite ATE.
# Skipped (exit 77) when the data set is absent.
# Usage: bash test_7scenes.sh <path-to-sightline> <project-root>
set -euo pipefail
SL=$1
DATA="$2/../shared/data/7scenes-redkitchen-300"
if [ ! -f "$DATA/depth.txt" ]; then
  echo "SKIP: 7-Scenes data absent"
  exit 77
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

fail() { echo "FAIL: $*" >&2; exit 1; }

# The default tracker: ~3 ms/frame tracking on one core (docs/results.md); the fused surface of
# the 300 frames is ~100 k vertices, the keyframe meshes (--mesh-kind keyframes)
# ~250 k.
echo "== track 7-Scenes redkitchen (300 frames) --sensor 7scenes"
"$SL" track "$DATA" --sensor 7scenes -o "$tmp/t.tum" --mesh "$tmp/map.ply" 2>"$tmp/track.err" | tee "$tmp/track.out"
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
echo "check: the fused surface is meshed at map size: 50 k < vertices < 500 k (got $vertices)"
[ "$vertices" -gt 50000 ] && [ "$vertices" -lt 500000 ] || fail "map has '$vertices' vertices"
grep -q "mesh $tmp/map.ply (fused surface of 300 tracked frames" "$tmp/track.out" ||
  fail "the summary does not say the mesh is the fused surface"
"$SL" track "$DATA" --sensor 7scenes -o "$tmp/k.tum" --mesh "$tmp/keyframes.ply" \
  --mesh-kind keyframes >"$tmp/keyframes.out" 2>/dev/null || fail "--mesh-kind keyframes failed"
kvertices=$(LC_ALL=C sed -n '1,/^end_header/p' "$tmp/keyframes.ply" | awk '$2 == "vertex" {print $3}')
echo "check: the keyframe meshes are several overlapping sheets: > 2x the fused ($kvertices)"
[ "$kvertices" -gt $((2 * vertices)) ] || fail "keyframe meshes have '$kvertices' vertices"
cmp "$tmp/t.tum" "$tmp/k.tum" || fail "the mesh kind changed the trajectory"
ate=$(awk '$1 == "ate_rmse_m:" {print $2}' "$tmp/eval.out")
echo "check: ATE is a finite number (got $ate)"
/usr/bin/python3 -c 'import math, sys; sys.exit(0 if math.isfinite(float(sys.argv[1])) else 1)' \
  "$ate" || fail "ATE '$ate' is not a finite number"
rpe_t=$(awk '$1 == "rpe_trans_rmse_m_per_delta:" {print $2}' "$tmp/eval.out")
rpe_r=$(awk '$1 == "rpe_rot_rmse_deg_per_delta:" {print $2}' "$tmp/eval.out")
echo "7-Scenes: ATE $ate m, RPE $rpe_t m / $rpe_r deg per 1 s"

# The same frames in 7-Scenes' own layout (frame-NNNNNN.depth.png + pose.txt, no index files),
# as links to the shared PNGs and pose.txt files written from groundtruth.txt.
seq="$tmp/seq-01"
mkdir "$seq"
/usr/bin/python3 - "$DATA" "$seq" <<'PY'
import os, sys
data, seq = sys.argv[1:3]
depth = [l.split() for l in open(f"{data}/depth.txt") if l.strip() and not l.startswith("#")]
poses = [l.split() for l in open(f"{data}/groundtruth.txt") if l.strip() and not l.startswith("#")]
assert len(depth) == len(poses)
for i, ((_, png), pose) in enumerate(zip(depth, poses)):
    os.symlink(os.path.abspath(os.path.join(data, png)), f"{seq}/frame-{i:06d}.depth.png")
    x, y, z, qx, qy, qz, qw = map(float, pose[1:8])
    R = [[1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
         [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
         [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)]]
    rows = [R[0] + [x], R[1] + [y], R[2] + [z], [0, 0, 0, 1]]
    with open(f"{seq}/frame-{i:06d}.pose.txt", "w") as f:
        f.write("".join("\t".join("%.18e" % v for v in row) + "\n" for row in rows))
PY
echo "== track the 7-Scenes layout (frame-NNNNNN.depth.png, pose.txt)"
"$SL" track "$seq" --sensor 7scenes -o "$tmp/seq.tum" --stats-json "$tmp/seq.json" \
  2>"$tmp/seq.err" >/dev/null
cat "$tmp/seq.err" >&2
layout="track: $seq: 300 frames in the 7-Scenes layout (frame-NNNNNN.depth.png, stamped at 30 Hz), 300 poses from their pose.txt"
echo "check: the folder is read in the 7-Scenes layout and said so"
grep -qxF "$layout" "$tmp/seq.err" || fail "expected the line '$layout' on stderr"
seq_ate=$(/usr/bin/python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["ate_rmse_m"])' \
  "$tmp/seq.json")
echo "check: the same ATE as from depth.txt within 0.5 mm ($seq_ate against $ate m)"
/usr/bin/python3 -c 'import sys; sys.exit(0 if abs(float(sys.argv[1]) - float(sys.argv[2])) < 5e-4 else 1)' \
  "$seq_ate" "$ate" || fail "ATE $seq_ate m from the 7-Scenes layout, $ate m from depth.txt"

echo "PASS: 7scenes"
