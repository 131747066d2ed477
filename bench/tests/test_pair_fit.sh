#!/usr/bin/env bash
# sightline_bench_pair_fit on a noise-free simulated sequence whose made-up reference jumps 4 cm
# along the view between frames 14 and 15: the true relative pose pairs nearly every sample, the
# jumped one far fewer, the free alignment finds the true step, a pair away from the jump scores
# both the same; over all pairs 5 frames apart (--gap) the summary counts the one pair that spans
# the jump against the jumped trajectory; bad arguments and files are refused with a clear error.
# Usage: bash test_pair_fit.sh <sightline_bench_pair_fit> <sightline>
set -euo pipefail
FIT=$1 SL=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$SL" simulate "$tmp/seq" --scene room --trajectory lateral --seed 3 --noise-free \
  --width 160 --height 120 >/dev/null 2>&1
# The lateral run steps 2 cm a frame (0.15 s) to the side; from frame 15 on, 4 cm forward too.
awk '!/^#/ && NF == 8 { if ($1 + 0 >= 2.24) $4 = $4 + 0.04 } { print }' \
  "$tmp/seq/groundtruth.txt" >"$tmp/jumped.tum"
"$FIT" "$tmp/seq" --pair 14:15 --pair 3:4 "$tmp/seq/groundtruth.txt" "$tmp/jumped.tum" |
  tee "$tmp/out"

# Row "name step turn paired rms" of the n-th table (1 = pair 14:15, 2 = pair 3:4).
row() { awk -v n="$1" -v name="$2" '/^frames/ { t++ } t == n && index($0, name) { print; exit }' \
  "$tmp/out"; }
read -r _ step _ paired _ <<<"$(row 1 groundtruth.txt)"
read -r _ jstep _ jpaired _ <<<"$(row 1 jumped.tum)"
read -r _ _ _ _ istep _ ipaired _ <<<"$(row 1 '(ICP from the identity)')"
awk -v s="$step" 'BEGIN { exit !(s > 19.9 && s < 20.1) }' || fail "true step should be 20 mm, got $step"
awk -v s="$jstep" 'BEGIN { exit !(s > 44.6 && s < 44.8) }' || fail "jumped step should be 44.7 mm, got $jstep"
awk -v p="$paired" 'BEGIN { exit !(p >= 90) }' || fail "the true pose should pair >= 90 %, got $paired"
awk -v p="$paired" -v j="$jpaired" 'BEGIN { exit !(j <= p - 30) }' ||
  fail "the jumped pose should pair far fewer: $jpaired % against $paired %"
awk -v s="$istep" 'BEGIN { exit !(s > 19 && s < 21) }' ||
  fail "the free alignment should find the 20 mm step, got $istep mm"
awk -v p="$paired" -v i="$ipaired" 'BEGIN { exit !(i >= p - 1) }' ||
  fail "the free alignment should pair as many as the truth: $ipaired % against $paired %"
[ "$(row 2 groundtruth.txt | awk '{ $1 = ""; print }')" = "$(row 2 jumped.tum | awk '{ $1 = ""; print }')" ] ||
  fail "away from the jump both trajectories give the same relative pose and score"

# --gap 5: pairs 0:5, 5:10, 10:15, 15:20, 20:25; only 10:15 spans the jump.
"$FIT" "$tmp/seq" --gap 5 "$tmp/seq/groundtruth.txt" "$tmp/jumped.tum" >"$tmp/gap"
summary() { awk -v name="$1" '/^summary/ { s = 1 } s && $1 == name { $1 = ""; print; exit }' "$tmp/gap"; }
read -r pairs _ more fewer <<<"$(summary jumped.tum)"
[ "$pairs $more $fewer" = "5 0 1" ] ||
  fail "jumped.tum against the truth over 5 pairs: expected 0 more and 1 fewer, got '$(summary jumped.tum)'"
read -r pairs _ more fewer <<<"$(summary groundtruth.txt)"
[ "$pairs $more $fewer" = "5 0 0" ] || fail "the first trajectory against itself: '$(summary groundtruth.txt)'"
[ "$(grep -c '^frames' "$tmp/gap")" = 5 ] || fail "--gap 5 over 30 frames should make 5 pairs"

# Bad input: each refused with what is wrong named.
expect_error() {  # pattern command...
  local pattern=$1
  shift
  if "$@" >/dev/null 2>"$tmp/err"; then fail "accepted: $*"; fi
  grep -q -- "$pattern" "$tmp/err" || { cat "$tmp/err"; fail "expected '$pattern' for: $*"; }
}
expect_error "wants A:B" "$FIT" "$tmp/seq" --pair 14-15 "$tmp/jumped.tum"
expect_error "wants A:B" "$FIT" "$tmp/seq" --pair 3:3 "$tmp/jumped.tum"
expect_error "the dataset has 30 frames" "$FIT" "$tmp/seq" --pair 14:99 "$tmp/jumped.tum"
expect_error "cannot read" "$FIT" "$tmp/seq" --pair 14:15 "$tmp/absent.tum"
printf '0 1 2 3\n' >"$tmp/bad.tum"
expect_error "bad.tum: line 1" "$FIT" "$tmp/seq" --pair 14:15 "$tmp/bad.tum"
expect_error "within-m wants" "$FIT" "$tmp/seq" --pair 14:15 --within-m -1 "$tmp/jumped.tum"
expect_error "usage" "$FIT" "$tmp/seq" "$tmp/jumped.tum"
expect_error "gap wants a frame count" "$FIT" "$tmp/seq" --gap 0 "$tmp/jumped.tum"
expect_error "every wants a frame count" "$FIT" "$tmp/seq" --gap 5 --every x "$tmp/jumped.tum"
expect_error "exclude each other" "$FIT" "$tmp/seq" --gap 5 --pair 1:2 "$tmp/jumped.tum"
expect_error "has only 30 frames" "$FIT" "$tmp/seq" --gap 30 "$tmp/jumped.tum"
"$FIT" --help | grep -q "usage" || fail "--help should print the usage"
echo "PASS"
