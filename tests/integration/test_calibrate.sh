#!/usr/bin/env bash
# Noise calibration end to end: simulate 50 captures of a wall at 1 m (exposure 1), calibrate,
# check the noise model file; and the clear error for captures without intensity.
# Usage: bash test_calibrate.sh <path-to-sightline> <project-root>
set -euo pipefail
SL=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

fail() { echo "FAIL: $*" >&2; exit 1; }

echo "== simulate a wall at 1 m, stationary sensor (50 frames), exposure 1"
"$SL" simulate "$tmp/wall" --scene wall --trajectory stationary --exposure 1
echo "== calibrate --distance 1.0"
"$SL" calibrate "$tmp/wall" --distance 1.0 -o "$tmp/noise.json" | tee "$tmp/cal.out"

echo "check: noise.json exists"
[ -s "$tmp/noise.json" ] || fail "no noise.json written"
echo "check: calibrate printed a fit"
grep -q '^calibrate: fit error' "$tmp/cal.out" || fail "no fit error line in the output"

echo "check: noise.json is JSON of kind intensity, >= 3 sigma knots, every sigma in [1 mm, 5 cm], |bias| <= 5 cm"
/usr/bin/python3 - "$tmp/noise.json" <<'PY' || fail "noise.json check failed"
import json, sys
model = json.load(open(sys.argv[1]))
assert model["kind"] == "intensity", "kind is %r" % model["kind"]
knots, sigmas = model["sigma"]["intensity"], model["sigma"]["m"]
assert len(knots) >= 3 and len(knots) == len(sigmas), "%d knots, %d sigmas" % (len(knots), len(sigmas))
bad = [s for s in sigmas if not 0.001 <= s <= 0.05]
assert not bad, "sigmas outside [1 mm, 5 cm]: %r" % bad
biases = model["bias"]["m"]
bad = [b for b in biases if abs(b) > 0.05]  # the simulator's bias is ~1 cm at a 1 m wall
assert not bad, "biases beyond +-5 cm (wrong distance?): %r" % bad
print("       %d knots, sigma %.2f..%.2f mm over I = %.0f..%.0f"
      % (len(knots), 1e3 * min(sigmas), 1e3 * max(sigmas), knots[0], knots[-1]))
PY

echo "check: captures without intensity fail with one line naming the problem"
cp -r "$tmp/wall" "$tmp/depth-only"
rm "$tmp/depth-only/intensity.txt"
rc=0
"$SL" calibrate "$tmp/depth-only" --distance 1.0 -o "$tmp/x.json" 2>"$tmp/err.txt" || rc=$?
echo "       exit $rc: $(cat "$tmp/err.txt")"
[ "$rc" -eq 1 ] || fail "expected exit 1, got $rc"
[ "$(wc -l <"$tmp/err.txt")" -eq 1 ] && grep -q 'no intensity' "$tmp/err.txt" ||
  fail "expected one line saying the captures have no intensity"
[ ! -e "$tmp/x.json" ] || fail "a failed calibration wrote $tmp/x.json"

echo "PASS: calibrate"
