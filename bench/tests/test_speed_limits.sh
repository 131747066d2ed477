#!/usr/bin/env bash
# sightline_bench_speed: --help and bad arguments, then the in-motion sweep of the default: its
# sample budget counts sensor pixels (19200), so a 160x120 frame keeps every pixel, and the
# default then tracks sideways up to 240 cm/s and forward to 210 within 1 cm per frame (with
# 4800 samples, `--max-samples 4800`: 60 and 70; docs/benchmarks.md, 2026-12-23). The sweep is
# deterministic; the bounds leave one speed step.
# Usage: bash test_speed_limits.sh <sightline_bench_speed>
set -euo pipefail
SPEED=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$SPEED" --help >"$tmp/help" || fail "--help should exit 0"
grep -q -- "--max-samples N" "$tmp/help" || fail "--help should name --max-samples"
for bad in "--max-samples" "--max-samples -1" "--max-samples 12x" "--fast" "--in-motion --turning"; do
  # shellcheck disable=SC2086
  if "$SPEED" $bad >"$tmp/out" 2>"$tmp/err"; then fail "'$bad' should be refused"; fi
  [ -s "$tmp/err" ] || fail "'$bad' should say why on stderr"
done
if "$SPEED" --max-samples "" >"$tmp/out" 2>"$tmp/err"; then fail "an empty --max-samples should be refused"; fi

"$SPEED" --in-motion | tee "$tmp/sweep"
read -r side fwd <<<"$(awk '/^Summary in motion/ { s = 1 } s && $1 == "default" && $2 == "160x120" { print $3, $4 }' "$tmp/sweep")"
[ -n "$side" ] || fail "no summary row for the default at 160x120"
awk -v s="$side" 'BEGIN { exit !(s >= 210) }' || fail "sideways limit should be >= 210 cm/s, got $side"
awk -v f="$fwd" 'BEGIN { exit !(f >= 140) }' || fail "forward limit should be >= 140 cm/s, got $fwd"
echo "PASS: the default in motion at 160x120: sideways $side cm/s, forward $fwd cm/s"
