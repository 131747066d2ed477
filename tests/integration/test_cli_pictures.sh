#!/usr/bin/env bash
# sightline plot and sightline render against a real server filled by a real agent: PNG files of
# the stated size that are not blank, with the trajectory's colour in the plot.
# Usage: bash test_cli_pictures.sh <path-to-sightline> <project-root>
set -euo pipefail
# The server here runs in the development mode (loopback plaintext, no tokens: docs/security.md);
# the agent and the CLI are told so. tests/integration/test_security.sh covers TLS and tokens.
export SIGHTLINE_INSECURE_PLAINTEXT=1
SL=$1
BIN=$(dirname "$SL")/../..
SERVER="$BIN/server/sightline-server"
AGENT="$BIN/robot_agent/sightline-agent"
tmp=$(mktemp -d)
server_pid=""
cleanup() {
  [ -n "$server_pid" ] && kill "$server_pid" 2>/dev/null || true
  rm -rf "$tmp"
}
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$SERVER" --insecure-plaintext --no-auth --listen 127.0.0.1:0 --db "$tmp/s.db" --shutdown-grace-ms 500 >"$tmp/out" 2>"$tmp/log" &
server_pid=$!
for _ in $(seq 100); do grep -q "^listening on" "$tmp/out" && break; sleep 0.1; done
addr=$(sed -n 's/^listening on //p' "$tmp/out")
[ -n "$addr" ] || fail "server did not start: $(cat "$tmp/log")"
"$AGENT" --server "$addr" --session pics --source sim --frames 30 --spool "$tmp/spool" 2>/dev/null
"$SL" simulate "$tmp/truth" --scene room --trajectory robot-run >/dev/null 2>&1

# Width, height and pixel statistics of an 8-bit RGB PNG, decoded with the standard library only.
png_stats() {
  python3 - "$1" <<'PY'
import struct, sys, zlib
data = open(sys.argv[1], "rb").read()
assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
pos, idat, w = 8, b"", 0
while pos < len(data):
    n, kind = struct.unpack(">I4s", data[pos:pos + 8])
    body = data[pos + 8:pos + 8 + n]
    if kind == b"IHDR":
        w, h, depth, color = struct.unpack(">IIBB", body[:10])
        assert depth == 8 and color == 2, "expected 8-bit RGB"
    elif kind == b"IDAT":
        idat += body
    pos += 12 + n
raw, stride, prev, pixels = zlib.decompress(idat), 3 * w, bytearray(3 * w), []
for r in range(h):
    f, line = raw[r * (stride + 1)], bytearray(raw[r * (stride + 1) + 1:(r + 1) * (stride + 1)])
    for i in range(stride):  # undo the PNG row filters
        a = line[i - 3] if i >= 3 else 0
        b, c = prev[i], (prev[i - 3] if i >= 3 else 0)
        p = a + b - c
        pred = [0, a, b, (a + b) // 2, a if abs(p - a) <= abs(p - b) and abs(p - a) <= abs(p - c) else (b if abs(p - b) <= abs(p - c) else c)][f]
        line[i] = (line[i] + pred) & 0xFF
    pixels += [tuple(line[i:i + 3]) for i in range(0, stride, 3)]
    prev = line
background = max(set(pixels), key=pixels.count)
blue = sum(1 for p in pixels if p == (30, 80, 220))
print(w, h, sum(1 for p in pixels if p != background), blue)
PY
}

echo "== plot with ground truth"
"$SL" plot pics --server "$addr" -o "$tmp/plot.png" --groundtruth "$tmp/truth/groundtruth.txt" \
  --width 500 | tee "$tmp/plot.out"
read -r w h drawn blue < <(png_stats "$tmp/plot.png")
echo "check: plot ${w}x${h}, $drawn non-background pixels, $blue in the trajectory's blue"
[ "$w" -eq 500 ] || fail "plot width $w, asked for 500"
[ "$drawn" -gt 2000 ] || fail "plot nearly blank ($drawn pixels)"
[ "$blue" -gt 50 ] || fail "no trajectory drawn ($blue blue pixels)"

echo "== render"
"$SL" render pics --server "$addr" -o "$tmp/render.png" --width 320 --height 240 | tee "$tmp/render.out"
read -r w h drawn blue < <(png_stats "$tmp/render.png")
echo "check: render ${w}x${h}, $drawn non-background pixels"
[ "$w" -eq 320 ] && [ "$h" -eq 240 ] || fail "render is ${w}x${h}, asked for 320x240"
[ "$drawn" -gt $((320 * 240 / 10)) ] || fail "render nearly blank ($drawn pixels)"

echo "== errors"
if "$SL" render nope --server "$addr" -o "$tmp/x.png" 2>"$tmp/err"; then fail "unknown session accepted"; fi
grep -q "no session named 'nope'" "$tmp/err" || fail "unclear error: $(cat "$tmp/err")"
[ ! -e "$tmp/x.png" ] || fail "a failed render left a file"
rc=0; "$SL" plot pics --server "$addr" 2>/dev/null || rc=$?
[ "$rc" -eq 2 ] || fail "plot without -o exited $rc, expected 2"
grep -q "usage: sightline plot" <<<"$("$SL" plot --help)" || fail "plot --help"
grep -q "usage: sightline render" <<<"$("$SL" render --help)" || fail "render --help"
echo "PASS: cli pictures"
