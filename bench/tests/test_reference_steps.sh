#!/usr/bin/env bash
# bench/reference_steps.py on a made-up reference that jumps 6 cm between two poses and an estimate
# that does not: the jump is found where it is, with the jump taken out of the reference (and on
# each stretch on its own) the estimate matches within the noise, the whole-run ATE is the one
# `sightline evaluate` prints, and a malformed file is refused.
# Usage: bash test_reference_steps.sh <sightline> <project-root>
set -euo pipefail
SL=$1 ROOT=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

/usr/bin/python3 - "$tmp" <<'PY'
import math, random, sys
out = sys.argv[1]
random.seed(5)
with open(f"{out}/gt.tum", "w") as gt, open(f"{out}/est.tum", "w") as est:
    for k in range(60):
        t = k / 30
        x, y, z = 0.01 * k, 0.02 * math.sin(k / 9), 0.004 * k
        jump = 0.06 if k >= 30 else 0.0  # the reference moves 6 cm sideways between poses 29 and 30
        gt.write(f"{t:.6f} {x:.6f} {y + jump:.6f} {z:.6f} 0 0 0 1\n")
        noise = [random.gauss(0, 0.0005) for _ in range(3)]
        est.write(f"{t:.6f} {x + noise[0]:.6f} {y + noise[1]:.6f} {z + noise[2]:.6f} 0 0 0 1\n")
PY
/usr/bin/python3 "$ROOT/bench/reference_steps.py" "$tmp/gt.tum" "$tmp/est.tum" | tee "$tmp/out"
grep -q "jumps (> .* mm): 1$" "$tmp/out" || fail "expected exactly one jump"
grep -Eq "jump into pose 30 \(t = 1.000 s\): (5|6)[0-9]\.[0-9] mm" "$tmp/out" || fail "the jump is into pose 30"
grep -q "poses 0-29 | poses 30-59" "$tmp/out" || fail "expected the stretches 0-29 and 30-59"
read -r whole jump_free first second <<<"$(sed -n 's|.*est.tum: ||p' "$tmp/out" | tr -d '|')"
# 0.5 mm per axis: 0.87 mm in 3-D
awk -v a="$first" -v b="$second" 'BEGIN { exit !(a < 0.15 && b < 0.15) }' ||
  fail "each stretch should match within the noise (0.09 cm), got $first and $second cm"
awk -v w="$whole" 'BEGIN { exit !(w > 1.0) }' || fail "the whole run should show the jump, got $whole cm"
awk -v j="$jump_free" 'BEGIN { exit !(j < 0.15) }' ||
  fail "with the jump taken out of the reference the estimate should match within the noise, got $jump_free cm"
grep -Eq "jumps taken out: ATE (1|2)\.[0-9]{2} cm" "$tmp/out" ||
  fail "the reference against its jump-free self should cost about what the estimate's whole run does"
evaluated=$("$SL" evaluate "$tmp/gt.tum" "$tmp/est.tum" | awk -F': ' '/^ate_rmse_m/{printf "%.2f", 100 * $2}')
[ "$evaluated" = "$whole" ] || fail "whole-run ATE $whole cm, sightline evaluate says $evaluated cm"

# A smooth reference has no jump and one stretch.
/usr/bin/python3 "$ROOT/bench/reference_steps.py" "$tmp/est.tum" "$tmp/est.tum" >"$tmp/out2"
grep -q "jumps (> .* mm): 0$" "$tmp/out2" || fail "a smooth reference has no jump"

# Malformed input is refused with the file and line named.
printf '0 1 2 3\n' >"$tmp/bad.tum"
if /usr/bin/python3 "$ROOT/bench/reference_steps.py" "$tmp/bad.tum" "$tmp/est.tum" 2>"$tmp/err"; then
  fail "a malformed reference was accepted"
fi
grep -q "bad.tum:1: expected 8 fields" "$tmp/err" || fail "the error should name the file and line"
echo "PASS"
