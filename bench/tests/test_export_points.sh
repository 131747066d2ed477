#!/usr/bin/env bash
# sightline_bench_points (the Open3D peer's frames on simulated sequences, bench/peers.sh): real
# processes on a simulated DP200 sequence. Checks the listing, each file's size, that every valid
# point lies on its own pixel's ray at a range the room holds, bad arguments, and, when
# python3-open3d is installed, that the Open3D peer tracks the exported frames.
# Usage: bash test_export_points.sh <sightline_bench_points> <sightline> <project-root>
set -euo pipefail
POINTS=$1 SL=$2 ROOT=$3
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$SL" simulate "$tmp/seq" --scene room --trajectory lateral --seed 3 --exposure 3 >/dev/null 2>&1
mkdir "$tmp/points"
"$POINTS" "$tmp/seq" "$tmp/points" | tee "$tmp/out"
grep -q " 30 frames" "$tmp/out" || fail "expected the 30 frames of the lateral run"

/usr/bin/python3 - "$tmp/seq" "$tmp/points" <<'PY'
import json, os, sys
import numpy as np
seq, points = sys.argv[1:]
cam = json.load(open(os.path.join(seq, "sensor.json")))["camera"]
w, h = cam["width"], cam["height"]
rows = [l.split() for l in open(os.path.join(points, "points.txt")) if not l.startswith("#")]
stamps = [l.split()[0] for l in open(os.path.join(seq, "depth.txt")) if not l.startswith("#")]
assert len(rows) == len(stamps), f"points.txt lists {len(rows)} frames, depth.txt {len(stamps)}"
assert [float(r[0]) for r in rows] == [float(s) for s in stamps], "timestamps differ from depth.txt"
v, u = np.mgrid[0:h, 0:w]
ray_x = ((u - cam["cx"]) / cam["fx"]).ravel()
ray_y = ((v - cam["cy"]) / cam["fy"]).ravel()
for stamp, name in rows:
    raw = np.fromfile(os.path.join(points, name), dtype="<f4")
    assert raw.size == 3 * w * h, f"{name}: {raw.size} floats, expected {3 * w * h}"
    xyz = raw.reshape(-1, 3)
    ok = np.isfinite(xyz).all(axis=1)
    assert ok.mean() > 0.8, f"{name}: only {ok.mean():.0%} of the pixels valid"
    p = xyz[ok]
    assert (p[:, 2] > 0).all(), f"{name}: points behind the sensor"
    off = np.maximum(np.abs(p[:, 0] / p[:, 2] - ray_x[ok]), np.abs(p[:, 1] / p[:, 2] - ray_y[ok]))
    assert off.max() < 1e-4, f"{name}: a point {off.max():.2e} off its pixel's ray"
    r = np.linalg.norm(p, axis=1)
    assert 0.3 < r.min() and r.max() < 8, f"{name}: ranges {r.min():.2f}-{r.max():.2f} m"
print(f"check: {len(rows)} frames of {w}x{h} points on their pixels' rays")
PY

echo "check: bad arguments are refused"
if "$POINTS" "$tmp/seq" 2>"$tmp/err"; then fail "one argument accepted"; fi
grep -q usage "$tmp/err" || fail "no usage for one argument"
if "$POINTS" "$tmp/absent" "$tmp/points" 2>"$tmp/err"; then fail "absent dataset accepted"; fi
grep -q "no such dataset" "$tmp/err" || fail "absent dataset: $(cat "$tmp/err")"
if "$POINTS" "$tmp/seq" "$tmp/points" --sensor kinect9 2>"$tmp/err"; then
  fail "unknown sensor accepted"
fi
[ -s "$tmp/err" ] || fail "unknown sensor: no message"

if /usr/bin/python3 -c "import open3d" 2>/dev/null; then
  /usr/bin/python3 "$ROOT/bench/peer_open3d_sequence.py" "$tmp/seq" "$tmp/o3d.tum" \
    --points "$tmp/points" --normal-radius 0.2
  ate=$("$SL" evaluate "$tmp/seq/groundtruth.txt" "$tmp/o3d.tum" | awk '$1 == "ate_rmse_m:" {print $2}')
  echo "check: Open3D tracks the exported frames within 3 cm ATE (got $ate m)"
  awk -v a="$ate" 'BEGIN {exit !(a < 0.03)}' || fail "Open3D ATE $ate m"
else
  echo "note: python3-open3d not installed: the Open3D run on the exported frames is skipped"
fi
echo "PASS"
