#!/usr/bin/env bash
# `sightline track` on a dataset with damaged frames (a truncated PNG, an empty one, a frame of
# another size): by default each is skipped with one warning line, the run goes on and writes a
# pose for every other frame, and --stats-json lists the skipped ones; --strict stops at the first
# with exit 1 and writes nothing; a dataset none of whose frames can be read fails. (A PNG that
# depth.txt names but that does not exist is refused before any frame is tracked.)
# Usage: bash test_track_unreadable_frames.sh <path-to-sightline> <project-root>
set -euo pipefail
SL=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

echo "== simulate a lateral run (room, 64x64)"
"$SL" simulate "$tmp/d" --scene room --trajectory lateral --seed 2 >/dev/null
frames=$(grep -cv '^#' "$tmp/d/depth.txt")
echo "== track it intact"
"$SL" track "$tmp/d" -o "$tmp/intact.tum" --stats-json "$tmp/intact.json" >/dev/null 2>&1

png() { awk -v n="$1" '!/^#/ && k++ == n {print $2}' "$tmp/d/depth.txt"; }
frame0=$(png 0) frame7=$(png 7) frame12=$(png 12) frame20=$(png 20)
head -c 300 "$tmp/d/$frame7" >"$tmp/cut.png" && mv "$tmp/cut.png" "$tmp/d/$frame7"
rm "$tmp/d/$frame12"
/usr/bin/python3 - "$tmp/d/$frame12" <<'PY'  # back, as a valid 16-bit PNG of another size
import struct, sys, zlib
w, h = 8, 4
rows = b"".join(b"\0" + b"\x03\xe8" * w for _ in range(h))
chunk = lambda t, d: struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d))
ihdr = struct.pack(">IIBBBBB", w, h, 16, 0, 0, 0, 0)
open(sys.argv[1], "wb").write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) +
                              chunk(b"IDAT", zlib.compress(rows)) + chunk(b"IEND", b""))
PY
echo "== track with frames 7 (truncated) and 12 (8x4) damaged"
"$SL" track "$tmp/d" -o "$tmp/t.tum" --stats-json "$tmp/t.json" >"$tmp/out" 2>"$tmp/err" ||
  fail "track exited $? on damaged frames; stderr: $(cat "$tmp/err")"
cat "$tmp/out"
grep skipped "$tmp/err" || true
echo "check: one warning per damaged frame, naming it"
[ "$(grep -c ' skipped: ' "$tmp/err")" -eq 2 ] || fail "expected 2 skip warnings: $(cat "$tmp/err")"
grep -q "^track: frame 7 of $frames skipped: .*$frame7" "$tmp/err" || fail "no warning for frame 7"
grep -q "^track: frame 12 of $frames skipped: .*$frame12: 8x4 but the sensor is 64x64" "$tmp/err" ||
  fail "no size warning for frame 12"
echo "check: the summary counts them"
grep -q "^track: $((frames - 2)) frames, .*, 2 unreadable (skipped)$" "$tmp/out" ||
  fail "summary line: $(grep '^track: [0-9]* frames' "$tmp/out")"
poses=$(grep -cv '^#' "$tmp/t.tum")
echo "check: a pose for each of the other frames ($poses of $frames)"
[ "$poses" -eq $((frames - 2)) ] || fail "expected $((frames - 2)) poses, got $poses"
/usr/bin/python3 - "$tmp/t.json" "$tmp/intact.json" <<'PY' || fail "statistics"
import json, sys
damaged, intact = (json.load(open(p)) for p in sys.argv[1:3])
print("check: unreadable_frames", damaged["unreadable_frames"], "(intact:", intact["unreadable_frames"],
      "); ATE %.2f mm against %.2f mm intact" % (1e3 * damaged["ate_rmse_m"], 1e3 * intact["ate_rmse_m"]))
assert damaged["unreadable_frames"] == [7, 12] and intact["unreadable_frames"] == []
assert damaged["frames"] == intact["frames"] - 2 == len(damaged["per_frame"])
# Two dropped frames of a slow lateral run: the tracker bridges them.
assert damaged["ate_rmse_m"] < 2 * intact["ate_rmse_m"] + 0.002
PY

echo "== --strict stops at frame 7"
rc=0
"$SL" track "$tmp/d" -o "$tmp/s.tum" --strict >/dev/null 2>"$tmp/err" || rc=$?
cat "$tmp/err"
[ "$rc" -eq 1 ] || fail "--strict: expected exit 1, got $rc"
grep -q "^sightline track: .*$frame7: .*(frame 7 of $frames; nothing written)$" "$tmp/err" ||
  fail "--strict: expected the frame 7 error"
[ ! -e "$tmp/s.tum" ] || fail "--strict wrote a trajectory"

echo "== the first frame empty too: the trajectory starts at the first one read"
: >"$tmp/d/$frame0"
"$SL" track "$tmp/d" -o "$tmp/t0.tum" >/dev/null 2>&1 || fail "track failed without frame 0"
first=$(grep -v '^#' "$tmp/t0.tum" | head -n1)
truth=$(grep -v '^#' "$tmp/d/groundtruth.txt" | sed -n 2p)
echo "check: the first pose is ground truth's at frame 1 ($first against $truth)"
/usr/bin/python3 -c '
import sys
a, b = ([float(x) for x in s.split()[:4]] for s in sys.argv[1:3])
sys.exit(max(abs(x - y) for x, y in zip(a, b)) > 1e-6)' "$first" "$truth" ||
  fail "the first pose is not ground truth's at frame 1"

echo "== no frame readable"
mkdir "$tmp/none"
cp "$tmp/d/sensor.json" "$tmp/none/"
printf '0.0 %s\n0.1 %s\n' "$frame0" "$frame20" >"$tmp/none/depth.txt"
mkdir -p "$tmp/none/$(dirname "$frame0")"
: >"$tmp/none/$frame0"
: >"$tmp/none/$frame20"
rc=0
"$SL" track "$tmp/none" -o "$tmp/n.tum" >/dev/null 2>"$tmp/err" || rc=$?
tail -n1 "$tmp/err"
[ "$rc" -eq 1 ] || fail "no readable frame: expected exit 1, got $rc"
grep -q "^sightline track: none of the 2 frames could be read (nothing written)$" "$tmp/err" ||
  fail "no readable frame: expected the 'none of the 2 frames' error"

echo "PASS: track skips unreadable frames"
