#!/usr/bin/env bash
# The tour: simulate the paper's robot run in the furnished room (64x64, 150 frames), track it with
# a mesh, evaluate against ground truth; --help of every command; one-line errors on bad input.
# Usage: bash test_tour.sh <path-to-sightline> <project-root>
set -euo pipefail
SL=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

fail() { echo "FAIL: $*" >&2; exit 1; }

# Measured 0.242 m (core at 93a5e98, seed 1, default flags: inv-sigma, no median, pyramid 1);
# the bound is ~2x that.
ATE_BOUND_M=0.5

echo "== simulate robot run (room, 64x64)"
"$SL" simulate "$tmp/run" --scene room --trajectory robot-run --width 64 --height 64
echo "== track with --mesh"
"$SL" track "$tmp/run" -o "$tmp/t.tum" --mesh "$tmp/map.ply" --stats-json "$tmp/stats.json" |
  tee "$tmp/track.out"
grep -q "(fused surface of [0-9]* tracked frames" "$tmp/track.out" || fail "no fused surface"
echo "== the fused surface: one sheet per wall, every edge in at most two triangles"
/usr/bin/python3 - "$tmp/map.ply" <<'PY' || fail "the fused surface is not a clean mesh"
import sys
import numpy as np
import open3d as o3d
mesh = o3d.io.read_triangle_mesh(sys.argv[1])
t = np.asarray(mesh.triangles)
edges = np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1)
_, counts = np.unique(edges, axis=0, return_counts=True)
v = np.asarray(mesh.vertices)
print(f"fused surface: {len(v)} vertices, {len(t)} triangles, {(counts > 2).sum()} edges in more "
      f"than two, {len(v) - len(np.unique(v, axis=0))} duplicate vertices")
assert len(t) > 1000 and (counts > 2).sum() == 0 and len(np.unique(v, axis=0)) == len(v)
PY
"$SL" track "$tmp/run" -o "$tmp/tk.tum" --mesh "$tmp/keyframes.ply" --mesh-kind keyframes |
  grep -q "keyframe meshes" || fail "--mesh-kind keyframes does not write keyframe meshes"
! "$SL" track "$tmp/run" -o "$tmp/tk.tum" --mesh-kind keyframes 2>"$tmp/kind.err" &&
  grep -q "goes with --mesh" "$tmp/kind.err" || fail "--mesh-kind without --mesh is not refused"
echo "== evaluate"
"$SL" evaluate "$tmp/run/groundtruth.txt" "$tmp/t.tum" | tee "$tmp/eval.out"

ate=$(awk '$1 == "ate_rmse_m:" {print $2}' "$tmp/eval.out")
echo "check: ATE $ate m < $ATE_BOUND_M m"
awk -v a="$ate" -v b="$ATE_BOUND_M" 'BEGIN {exit !(a == a + 0 && a < b)}' ||
  fail "ATE $ate m not below $ATE_BOUND_M m"

echo "== track again with --threads 2 (preparation on a second thread): the same trajectory"
"$SL" track "$tmp/run" -o "$tmp/t2.tum" --threads 2 >/dev/null 2>&1
cmp "$tmp/t.tum" "$tmp/t2.tum" || fail "--threads 2 changed the trajectory"
echo "== --print-config writes every parameter; --config of it runs the same tracker"
"$SL" track --print-config >"$tmp/default.json"
grep -q '"frame_iteration_budget"' "$tmp/default.json" || fail "--print-config lacks a tuning field"
"$SL" track --print-config --config "$tmp/default.json" >"$tmp/default2.json"
cmp "$tmp/default.json" "$tmp/default2.json" || fail "--config of --print-config's file changed it"
"$SL" track "$tmp/run" -o "$tmp/c.tum" --config "$tmp/default.json" >/dev/null 2>&1
cmp "$tmp/t.tum" "$tmp/c.tum" || fail "--config of the default's file changed the trajectory"
# One parameter changed in the file changes the run (the file is read, not ignored).
sed 's/"recovery_turn_rad": [0-9.e-]*/"recovery_turn_rad": 0/; s/"wide_starts": true/"wide_starts": false/; s/"pyramid_levels": 3/"pyramid_levels": 1/' \
  "$tmp/default.json" >"$tmp/one-level.json"
"$SL" track "$tmp/run" -o "$tmp/c1.tum" --config "$tmp/one-level.json" >/dev/null 2>&1
! cmp -s "$tmp/t.tum" "$tmp/c1.tum" || fail "a --config with one pyramid level tracked the same"
echo "check: --config round-trips --print-config, and its parameters take effect"
# The temporal median filter keeps history: it must run in order on the second thread too.
"$SL" track "$tmp/run" -o "$tmp/m1.tum" --median 3x3x3 >/dev/null 2>&1
"$SL" track "$tmp/run" -o "$tmp/m2.tum" --median 3x3x3 --threads 2 >/dev/null 2>&1
cmp "$tmp/m1.tum" "$tmp/m2.tum" || fail "--threads 2 changed the trajectory with --median 3x3x3"
# The default tracks frame-to-model; the map is updated in capture order on the second thread
# (the check above). Without it (--no-model), the same.
"$SL" track "$tmp/run" -o "$tmp/f1.tum" --no-model >/dev/null 2>&1
"$SL" track "$tmp/run" -o "$tmp/f2.tum" --no-model --threads 2 >/dev/null 2>&1
cmp "$tmp/f1.tum" "$tmp/f2.tum" || fail "--threads 2 changed the trajectory with --no-model"
echo "check: --threads 1 and 2 give byte-identical trajectories (with and without --median, --no-model)"
"$SL" evaluate "$tmp/run/groundtruth.txt" "$tmp/f1.tum" >"$tmp/eval-no-model.out"
ate_no_model=$(awk '$1 == "ate_rmse_m:" {print $2}' "$tmp/eval-no-model.out")
echo "check: --no-model ATE $ate_no_model m < $ATE_BOUND_M m"
awk -v a="$ate_no_model" -v b="$ATE_BOUND_M" 'BEGIN {exit !(a == a + 0 && a < b)}' ||
  fail "--no-model ATE $ate_no_model m not below $ATE_BOUND_M m"

echo "== track with --refine 3 (against the map of all frames): the JSON reports each pass"
"$SL" track "$tmp/run" -o "$tmp/r1.tum" --refine 3 --mesh "$tmp/refined.ply" \
  --stats-json "$tmp/refined.json" >"$tmp/refine.out" 2>"$tmp/refine.err"
grep -q "refined against the map of all frames" "$tmp/refine.out" || fail "no refinement line"
grep -q "refine pass 1/3" "$tmp/refine.err" || fail "no refinement progress on stderr"
! cmp -s "$tmp/t.tum" "$tmp/r1.tum" || fail "--refine 3 left the trajectory unchanged"
"$SL" track "$tmp/run" -o "$tmp/r2.tum" --refine 3 --threads 2 >/dev/null 2>&1
cmp "$tmp/r1.tum" "$tmp/r2.tum" || fail "--threads 2 changed the refined trajectory"
[ -s "$tmp/refined.ply" ] || fail "no refined mesh written"
/usr/bin/python3 - "$tmp/refined.json" "$tmp/stats.json" "$ATE_BOUND_M" <<'PY' ||
import json, sys
r, t = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
passes = r["refine"]["per_pass"]
assert 1 <= r["refine"]["passes"] == len(passes) <= 3, r["refine"]
assert passes[0]["moved"] > 100 and passes[0]["rms_correction_m"] > 0, passes[0]
assert r["ate_rmse_m"] < float(sys.argv[3]), r["ate_rmse_m"]
print("       %d passes, first moved %d frames by %.2f mm RMS; ATE %.4f m (tracked alone %.4f m)"
      % (len(passes), passes[0]["moved"], 1000 * passes[0]["rms_correction_m"], r["ate_rmse_m"],
         t["ate_rmse_m"]))
PY
  fail "refined stats JSON check failed"
echo "check: --refine 3 moves the poses, reports each pass, and --threads 2 gives the same file"

echo "== simulate the wall: its default exposure leaves the pixels valid; a saturating one warns"
"$SL" simulate "$tmp/wall" --scene wall --trajectory lateral 2>"$tmp/wall.err" | tee "$tmp/wall.out"
grep -q "exposure 1)" "$tmp/wall.out" && ! grep -q warning "$tmp/wall.err" ||
  fail "the wall's default exposure is not 1 or it warned: $(cat "$tmp/wall.err")"
"$SL" simulate "$tmp/wall3" --scene wall --trajectory lateral --exposure 3 2>"$tmp/wall3.err" >/dev/null
grep -q "warning: only" "$tmp/wall3.err" || fail "no warning for a saturated wall at exposure 3"

echo "== simulate a Kinect-class depth camera (room, lateral, 160x120) and track it"
"$SL" simulate "$tmp/kinect" --scene room --trajectory lateral --sensor kinect --width 160 \
  --height 120 | tee "$tmp/kinect.out"
grep -q "160x120, kinect)" "$tmp/kinect.out" || fail "simulate --sensor kinect: unexpected summary"
[ ! -e "$tmp/kinect/intensity.txt" ] || fail "the depth camera wrote intensity frames"
grep -q '"kind": "depth"' "$tmp/kinect/sensor.json" &&
  grep -q '"range_kind": "z_depth"' "$tmp/kinect/sensor.json" ||
  fail "the depth camera's sensor.json is not a depth-only z-depth sensor"
"$SL" track "$tmp/kinect" -o "$tmp/kinect.tum" --stats-json "$tmp/kinect.json" >/dev/null
/usr/bin/python3 - "$tmp/kinect.json" <<'PY' || fail "the Kinect-class run is not tracked within 5 mm"
import json, sys
s = json.load(open(sys.argv[1]))
print("check: Kinect-class lateral run ATE %.2f mm, %d lost" % (1000 * s["ate_rmse_m"], s["lost"]))
sys.exit(0 if s["ate_rmse_m"] < 0.005 and s["lost"] == 0 else 1)
PY

poses=$(grep -cv '^#' "$tmp/t.tum" || true)
echo "check: TUM file has 150 poses (got $poses)"
[ "$poses" -eq 150 ] || fail "expected 150 poses in the TUM file, got $poses"

echo "check: PLY header (ply, element vertex N > 1000, element face)"
[ -s "$tmp/map.ply" ] || fail "no PLY written"
header=$(LC_ALL=C sed -n '1,/^end_header/p' "$tmp/map.ply")
[ "$(printf '%s\n' "$header" | head -n1)" = "ply" ] || fail "PLY does not start with 'ply'"
vertices=$(printf '%s\n' "$header" | awk '$1 == "element" && $2 == "vertex" {print $3}')
echo "       $vertices vertices"
[ -n "$vertices" ] && [ "$vertices" -gt 1000 ] || fail "expected > 1000 vertices, got '$vertices'"
printf '%s\n' "$header" | grep -q '^element face ' || fail "PLY header has no 'element face'"

echo "check: --stats-json is valid JSON with 150 frames, timings and the ATE evaluate printed"
/usr/bin/python3 - "$tmp/stats.json" "$ate" <<'PY' || fail "stats JSON check failed"
import json, sys
s = json.load(open(sys.argv[1]))
assert s["frames"] == 150 and len(s["per_frame"]) == 150, (s["frames"], len(s["per_frame"]))
assert s["failed"] <= s["frames"] - s["tracked"], (s["tracked"], s["failed"])
ms = s["registration_ms"]
assert 0 < ms["median"] <= ms["p95"] <= ms["max"], ms
assert abs(s["ate_rmse_m"] - float(sys.argv[2])) < 1e-6, (s["ate_rmse_m"], sys.argv[2])
assert all(f["ms"] > 0 and f["iterations"] >= 0 for f in s["per_frame"])
print("       median %.2f ms, p95 %.2f ms, ATE %.4f m" % (ms["median"], ms["p95"], s["ate_rmse_m"]))
PY

echo "check: --help of every command exits 0"
"$SL" --help >/dev/null || fail "sightline --help"
for command in simulate track evaluate calibrate; do
  "$SL" "$command" --help >/dev/null || fail "sightline $command --help exited non-zero"
  echo "       $command --help ok"
done

# Runs the command, expecting a non-zero exit and exactly one non-empty line on stderr.
expect_one_line_error() {
  local what=$1
  shift
  local rc=0
  "$@" >"$tmp/err.out" 2>"$tmp/err.txt" || rc=$?
  local lines
  lines=$(wc -l <"$tmp/err.txt")
  echo "check: $what -> exit $rc, stderr: $(head -n1 "$tmp/err.txt")"
  [ "$rc" -ne 0 ] || fail "$what: exit 0"
  [ "$lines" -eq 1 ] && [ -n "$(head -n1 "$tmp/err.txt")" ] ||
    fail "$what: expected a one-line message on stderr, got $lines lines"
}
expect_one_line_error "unknown command" "$SL" frobnicate
expect_one_line_error "missing dataset dir" "$SL" track "$tmp/no-such-dir" -o "$tmp/x.tum"
expect_one_line_error "a tuning flag (now a --config parameter)" "$SL" track "$tmp/run" \
  -o "$tmp/x.tum" --weighting huber
expect_one_line_error "bad --median 3x2x1" "$SL" track "$tmp/run" -o "$tmp/x.tum" --median 3x2x1
expect_one_line_error "bad --threads 3" "$SL" track "$tmp/run" -o "$tmp/x.tum" --threads 3
expect_one_line_error "bad --refine -1" "$SL" track "$tmp/run" -o "$tmp/x.tum" --refine -1
expect_one_line_error "bad simulate --sensor" "$SL" simulate "$tmp/x" --scene room \
  --trajectory lateral --sensor lidar
expect_one_line_error "simulate --exposure for the kinect" "$SL" simulate "$tmp/x" --scene room \
  --trajectory lateral --sensor kinect --exposure 2
# --config FILE: the session schema's JSON (docs/tracker-config.md); every mistake is one line.
echo '{"pyramid_level": 3}' >"$tmp/misspelt.json"
expect_one_line_error "--config with a misspelt parameter" "$SL" track "$tmp/run" \
  -o "$tmp/x.tum" --config "$tmp/misspelt.json"
echo '{"tuning": {"aligned_normal_radius_px": 65}}' >"$tmp/range.json"
expect_one_line_error "--config with a parameter out of range" "$SL" track "$tmp/run" \
  -o "$tmp/x.tum" --config "$tmp/range.json"
echo '{"tuning": {"voxel_m": 0.02, "truncation_m": 0.03}}' >"$tmp/trunc.json"
expect_one_line_error "--config: truncation under 2 voxels" "$SL" track "$tmp/run" \
  -o "$tmp/x.tum" --config "$tmp/trunc.json"
echo '{"tuning": {"voxel_m": "fine"}}' >"$tmp/type.json"
expect_one_line_error "--config: a word for a number" "$SL" track "$tmp/run" -o "$tmp/x.tum" \
  --config "$tmp/type.json"
echo '{"tuning": ' >"$tmp/cut.json"
expect_one_line_error "--config: cut short" "$SL" track "$tmp/run" -o "$tmp/x.tum" \
  --config "$tmp/cut.json"
expect_one_line_error "--config FILE missing" "$SL" track "$tmp/run" -o "$tmp/x.tum" \
  --config "$tmp/no-such.json"
expect_one_line_error "--config and --method" "$SL" track "$tmp/run" -o "$tmp/x.tum" \
  --config "$tmp/trunc.json" --method paper
expect_one_line_error "--model and --no-model" "$SL" track "$tmp/run" -o "$tmp/x.tum" --model \
  --no-model
[ ! -e "$tmp/x.tum" ] || fail "a failed track wrote $tmp/x.tum"

echo "PASS: tour"
