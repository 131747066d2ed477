#!/usr/bin/env bash
# The service commands of `sightline` as whole processes on loopback:
#  1. nothing listening: every command fails within its deadline with the one "cannot reach" line
#     and exit 1; a listener that never speaks gRPC gives the deadline line; bad flags exit 2;
#  2. with sightline-server built: an empty server lists an empty table, unknown sessions give the
#     server's NOT_FOUND line;
#  3. with sightline-agent built too: 20 simulated frames go in, then the trajectory (TUM, KITTI,
#     CSV), the mesh, a pose and live poses come out and are checked; a server killed under
#     `watch` ends it with one line and exit 1.
# Parts 2 and 3 are skipped (exit 77, which ctest reports as skipped) when their binaries are not
# built.
# Usage: bash test_cli_errors.sh <path-to-sightline> <project-root>
set -euo pipefail
# The server here runs in the development mode (loopback plaintext, no tokens: docs/security.md);
# the agent and the CLI are told so. tests/integration/test_security.sh covers TLS and tokens.
export SIGHTLINE_INSECURE_PLAINTEXT=1
SL=$1
BUILD=$(cd "$(dirname "$SL")/../.." && pwd)
SERVER=$BUILD/server/sightline-server
AGENT=$BUILD/robot_agent/sightline-agent
tmp=$(mktemp -d)
pids=()
cleanup() {
  for pid in "${pids[@]}"; do
    kill -9 "$pid" 2>/dev/null || true
    wait "$pid" 2>/dev/null || true
  done
  rm -rf "$tmp"
}
trap cleanup EXIT

fail() { echo "FAIL: $*" >&2; exit 1; }
now_ms() { date +%s%3N; }
free_port() {
  /usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

# expect_error WHAT RC LINE MAX_MS command...: exit status RC, exactly the one line LINE on stderr,
# within MAX_MS milliseconds.
expect_error() {
  local what=$1 want_rc=$2 want_line=$3 max_ms=$4
  shift 4
  local rc=0 start end
  start=$(now_ms)
  "$@" >"$tmp/out.txt" 2>"$tmp/err.txt" || rc=$?
  end=$(now_ms)
  echo "check: $what -> exit $rc in $((end - start)) ms: $(head -n1 "$tmp/err.txt")"
  [ "$rc" -eq "$want_rc" ] || fail "$what: expected exit $want_rc, got $rc"
  [ "$(wc -l <"$tmp/err.txt")" -eq 1 ] || fail "$what: expected one line on stderr, got:
$(cat "$tmp/err.txt")"
  [ "$(cat "$tmp/err.txt")" = "$want_line" ] || fail "$what: expected '$want_line'"
  [ $((end - start)) -le "$max_ms" ] || fail "$what: took $((end - start)) ms, more than $max_ms"
}

# expect_usage WHAT command...: exit 2 with one line on stderr starting "sightline ".
expect_usage() {
  local what=$1
  shift
  local rc=0
  "$@" >"$tmp/out.txt" 2>"$tmp/err.txt" || rc=$?
  echo "check: $what -> exit $rc: $(head -n1 "$tmp/err.txt")"
  [ "$rc" -eq 2 ] || fail "$what: expected exit 2, got $rc"
  [ "$(wc -l <"$tmp/err.txt")" -eq 1 ] && grep -q '^sightline [a-z ]*: ' "$tmp/err.txt" ||
    fail "$what: expected one 'sightline COMMAND: message' line, got: $(cat "$tmp/err.txt")"
}

echo "== part 1: no server"
port=$(free_port)
addr=127.0.0.1:$port
unreachable="cannot reach the server at $addr (is sightline-server running?)"
# Refused on loopback is immediate; the bound is the 5 s default deadline.
expect_error "sessions list, nothing listening" 1 "sightline sessions list: $unreachable" 5000 \
  "$SL" sessions list --server "$addr"
expect_error "sessions show" 1 "sightline sessions show: $unreachable" 5000 \
  "$SL" sessions show s1 --server "$addr"
expect_error "sessions close" 1 "sightline sessions close: $unreachable" 5000 \
  "$SL" sessions close s1 --server "$addr"
expect_error "trajectory" 1 "sightline trajectory: $unreachable" 5000 \
  "$SL" trajectory s1 --format csv -o "$tmp/t.csv" --server "$addr"
expect_error "mesh" 1 "sightline mesh: $unreachable" 5000 \
  "$SL" mesh s1 -o "$tmp/m.ply" --server "$addr"
expect_error "pose" 1 "sightline pose: $unreachable" 5000 \
  "$SL" pose s1 --at 12.5 --server "$addr"
expect_error "watch" 1 "sightline watch: $unreachable" 5000 "$SL" watch s1 --server "$addr"
expect_error "\$SIGHTLINE_SERVER is the default" 1 "sightline sessions list: $unreachable" 5000 \
  env SIGHTLINE_SERVER="$addr" "$SL" sessions list
[ ! -e "$tmp/t.csv" ] && [ ! -e "$tmp/m.ply" ] || fail "a failed query wrote its output file"

echo "== a listener that accepts connections and never answers: the deadline ends every call"
silent_port=$(free_port)
/usr/bin/python3 - "$silent_port" <<'PY' &
import socket, sys, time
s = socket.socket()
s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
s.bind(("127.0.0.1", int(sys.argv[1])))
s.listen(16)
held = []
while True:
    held.append(s.accept()[0])
PY
pids+=($!)
for _ in $(seq 50); do
  (exec 3<>"/dev/tcp/127.0.0.1/$silent_port") 2>/dev/null && break
  sleep 0.1
done
silent=127.0.0.1:$silent_port
late="the server did not answer within 400 ms"
expect_error "sessions list --deadline-ms 400" 1 "sightline sessions list: $late" 3000 \
  "$SL" sessions list --server "$silent" --deadline-ms 400
expect_error "trajectory --deadline-ms 400" 1 "sightline trajectory: $late" 3000 \
  "$SL" trajectory s1 -o "$tmp/t.tum" --server "$silent" --deadline-ms 400
expect_error "mesh --deadline-ms 400" 1 "sightline mesh: $late" 3000 \
  "$SL" mesh s1 -o "$tmp/m.ply" --server "$silent" --deadline-ms 400
expect_error "pose --deadline-ms 400" 1 "sightline pose: $late" 3000 \
  "$SL" pose s1 --at 1 --server "$silent" --deadline-ms 400
expect_error "watch --deadline-ms 400 (connecting)" 1 "sightline watch: $late" 3000 \
  "$SL" watch s1 --server "$silent" --deadline-ms 400

echo "== bad command lines: exit 2, one line"
expect_usage "sessions without a subcommand" "$SL" sessions
expect_usage "sessions frobnicate" "$SL" sessions frobnicate
expect_usage "sessions show without NAME" "$SL" sessions show
expect_usage "sessions list with an argument" "$SL" sessions list extra
expect_usage "sessions show with a bad name" "$SL" sessions show 'no spaces'
expect_usage "unknown flag" "$SL" sessions list --bogus
expect_usage "--server without a port" "$SL" sessions list --server localhost
expect_usage "--server port out of range" "$SL" sessions list --server 127.0.0.1:65536
expect_usage "bad \$SIGHTLINE_SERVER" env SIGHTLINE_SERVER=nowhere "$SL" sessions list
expect_usage "--deadline-ms 0" "$SL" sessions list --deadline-ms 0
expect_usage "--deadline-ms abc" "$SL" pose s1 --at 1 --deadline-ms abc
expect_usage "trajectory without -o" "$SL" trajectory s1
expect_usage "trajectory --format xyz" "$SL" trajectory s1 -o "$tmp/x" --format xyz
expect_usage "trajectory --from abc" "$SL" trajectory s1 -o "$tmp/x" --from abc
expect_usage "trajectory --from after --to" "$SL" trajectory s1 -o "$tmp/x" --from 5 --to 3
expect_usage "trajectory with two names" "$SL" trajectory s1 s2 -o "$tmp/x"
expect_usage "mesh without -o" "$SL" mesh s1
expect_usage "mesh --bbox with three numbers" "$SL" mesh s1 -o "$tmp/x" --bbox 1,2,3
expect_usage "mesh --bbox min above max" "$SL" mesh s1 -o "$tmp/x" --bbox 1,0,0,0,1,1
expect_usage "mesh --decimate 0" "$SL" mesh s1 -o "$tmp/x" --decimate 0
expect_usage "pose without --at" "$SL" pose s1
expect_usage "pose --at -1" "$SL" pose s1 --at -1
expect_usage "pose --at yesterday" "$SL" pose s1 --at yesterday
expect_usage "watch without NAME" "$SL" watch
expect_usage "watch --count 0" "$SL" watch s1 --count 0
[ ! -e "$tmp/x" ] || fail "a refused command line wrote $tmp/x"

echo "check: --help of every service command exits 0 and names --server"
for command in sessions trajectory mesh pose watch; do
  "$SL" "$command" --help >"$tmp/help.txt" || fail "sightline $command --help exited non-zero"
  grep -q -- '--server HOST:PORT' "$tmp/help.txt" || fail "sightline $command --help: no --server"
done

if [ ! -x "$SERVER" ]; then
  echo "SKIP: parts 2 and 3 ($SERVER is not built; part 1 passed)"
  exit 77
fi

echo "== part 2: an empty server"
"$SERVER" --insecure-plaintext --no-auth --listen 127.0.0.1:0 --db "$tmp/db.sqlite" >"$tmp/server.out" 2>"$tmp/server.err" &
server_pid=$!
pids+=("$server_pid")
for _ in $(seq 100); do
  grep -q '^listening on ' "$tmp/server.out" && break
  kill -0 "$server_pid" 2>/dev/null || fail "sightline-server exited: $(cat "$tmp/server.err")"
  sleep 0.1
done
server=$(sed -n 's/^listening on //p' "$tmp/server.out")
[ -n "$server" ] || fail "sightline-server did not print 'listening on HOST:PORT' within 10 s"
echo "       server at $server"

"$SL" sessions list --server "$server" >"$tmp/list.txt" || fail "sessions list on an empty server"
echo "check: sessions list on an empty server is the header only"
[ "$(wc -l <"$tmp/list.txt")" -eq 1 ] && grep -q '^NAME  *STATE  *REGISTERED' "$tmp/list.txt" ||
  fail "expected the header line only, got: $(cat "$tmp/list.txt")"
expect_error "sessions show nope" 1 "sightline sessions show: no session named 'nope'" 5000 \
  "$SL" sessions show nope --server "$server"
expect_error "trajectory nope" 1 "sightline trajectory: no session named 'nope'" 5000 \
  "$SL" trajectory nope -o "$tmp/nope.tum" --server "$server"
expect_error "mesh nope" 1 "sightline mesh: no session named 'nope'" 5000 \
  "$SL" mesh nope -o "$tmp/nope.ply" --server "$server"
expect_error "pose nope" 1 "sightline pose: no session named 'nope'" 5000 \
  "$SL" pose nope --at 1 --server "$server"
expect_error "watch nope" 1 "sightline watch: no session named 'nope'" 5000 \
  "$SL" watch nope --server "$server"
[ ! -e "$tmp/nope.tum" ] && [ ! -e "$tmp/nope.ply" ] || fail "a NOT_FOUND query wrote a file"

if [ ! -x "$AGENT" ]; then
  echo "SKIP: part 3 ($AGENT is not built; parts 1 and 2 passed)"
  exit 77
fi

echo "== part 3: 20 simulated frames from sightline-agent"
timeout 120 "$AGENT" --server "$server" --session s1 --source sim --frames 20 --rate max \
  --spool "$tmp/spool" 2>"$tmp/agent.err" || fail "sightline-agent failed: $(tail -n3 "$tmp/agent.err")"

"$SL" sessions list --server "$server" | tee "$tmp/list.txt"
echo "check: sessions list has one row, s1, open, 20 frames registered + failed"
[ "$(wc -l <"$tmp/list.txt")" -eq 2 ] || fail "expected a header and one row"
awk 'NR == 2 {exit !($1 == "s1" && $2 == "open" && $3 + $4 == 20 && $5 == 0)}' "$tmp/list.txt" ||
  fail "unexpected row: $(sed -n 2p "$tmp/list.txt")"

"$SL" sessions show s1 --server "$server" >"$tmp/show.txt" || fail "sessions show s1"
echo "check: sessions show s1 names the sensor, the tracker and the statistics"
for key in 'name: *s1$' 'state: *open$' 'sensor.camera.width: *64$' 'tracker.method: ' \
  'stats.frames_received: *20$' 'stats.last_capture_time_ns: '; do
  grep -q "^$key" "$tmp/show.txt" || fail "sessions show: no line matching '$key'"
done

for format in tum kitti csv; do
  "$SL" trajectory s1 --format "$format" -o "$tmp/t.$format" --server "$server" ||
    fail "trajectory --format $format"
done
echo "check: TUM has 20 poses of 8 numbers, KITTI 20 of 12, CSV a header and 20 rows of 41"
[ "$(grep -cv '^#' "$tmp/t.tum")" -eq 20 ] || fail "TUM: expected 20 poses"
awk '!/^#/ && NF != 8 {exit 1}' "$tmp/t.tum" || fail "TUM: a line without 8 fields"
[ "$(wc -l <"$tmp/t.kitti")" -eq 20 ] || fail "KITTI: expected 20 lines"
awk 'NF != 12 {exit 1}' "$tmp/t.kitti" || fail "KITTI: a line without 12 fields"
[ "$(wc -l <"$tmp/t.csv")" -eq 21 ] || fail "CSV: expected 21 lines"
awk -F, 'NF != 41 {exit 1}' "$tmp/t.csv" || fail "CSV: a line without 41 columns"
head -n1 "$tmp/t.csv" | grep -q '^seq,epoch,capture_time_ns,t_s,tx,' || fail "CSV: no header"
echo "check: the three files agree (times, translations, rotations) and the covariance is there"
/usr/bin/python3 - "$tmp/t.tum" "$tmp/t.kitti" "$tmp/t.csv" <<'PY' || fail "formats disagree"
import csv, math, sys
tum = [list(map(float, l.split())) for l in open(sys.argv[1]) if not l.startswith("#")]
kitti = [list(map(float, l.split())) for l in open(sys.argv[2])]
rows = list(csv.DictReader(open(sys.argv[3])))
assert len(tum) == len(kitti) == len(rows) == 20
times = [t[0] for t in tum]
assert times == sorted(times), "TUM not in time order"
for t, k, r in zip(tum, kitti, rows):
    assert abs(t[0] - float(r["t_s"])) < 1e-6
    assert float(r["t_s"]) * 1e9 - int(r["capture_time_ns"]) < 1e3
    for i, col in enumerate((3, 7, 11)):
        assert abs(t[1 + i] - k[col]) < 1e-9, (t, k)
    x, y, z, w = t[4:8]
    assert w >= 0 and abs(x * x + y * y + z * z + w * w - 1) < 1e-9
    # R from the TUM quaternion against KITTI's rotation block.
    R = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
         [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
         [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    for a in range(3):
        for b in range(3):
            assert abs(R[a][b] - k[4 * a + b]) < 1e-9
with_cov = [r for r in rows if r["cov_tx_tx"] != ""]
for r in with_cov:
    assert float(r["cov_tx_tx"]) > 0 and float(r["cov_rz_rz"]) > 0, r
tracked = sum(r["tracked"] == "1" for r in rows)
print("       %d poses, %d tracked, %d with a covariance; last at t = %.3f s, path to (%.3f, %.3f, %.3f)"
      % (len(rows), tracked, len(with_cov), times[-1], tum[-1][1], tum[-1][2], tum[-1][3]))
assert with_cov, "no pose has a covariance (was with_information asked for?)"
PY
"$SL" evaluate "$tmp/t.tum" "$tmp/t.tum" >"$tmp/eval.txt" || fail "evaluate cannot read the TUM file"
grep -q '^pairs: 20$' "$tmp/eval.txt" || fail "evaluate: expected 20 pairs: $(cat "$tmp/eval.txt")"

echo "check: --from/--to select poses by capture time"
from=$(awk '!/^#/ {n++} n == 5 {print $1; exit}' "$tmp/t.tum")
to=$(awk '!/^#/ {n++} n == 9 {print $1; exit}' "$tmp/t.tum")
"$SL" trajectory s1 -o "$tmp/part.tum" --from "$from" --to "$to" --server "$server" >/dev/null ||
  fail "trajectory --from --to"
[ "$(grep -cv '^#' "$tmp/part.tum")" -eq 5 ] ||
  fail "--from $from --to $to: expected poses 5..9, got $(grep -cv '^#' "$tmp/part.tum")"

"$SL" mesh s1 -o "$tmp/map.ply" --server "$server" | tee "$tmp/mesh.out" || fail "mesh s1"
header=$(LC_ALL=C sed -n '1,/^end_header/p' "$tmp/map.ply")
vertices=$(printf '%s\n' "$header" | awk '$1 == "element" && $2 == "vertex" {print $3}')
faces=$(printf '%s\n' "$header" | awk '$1 == "element" && $2 == "face" {print $3}')
echo "check: PLY with vertices and faces ($vertices, $faces), as the command said"
[ "$(printf '%s\n' "$header" | head -n1)" = "ply" ] || fail "the PLY does not start with 'ply'"
[ -n "$vertices" ] && [ "$vertices" -gt 0 ] && [ -n "$faces" ] && [ "$faces" -gt 0 ] ||
  fail "expected vertex and face counts > 0, got '$vertices', '$faces'"
grep -q "($vertices vertices, $faces triangles," "$tmp/mesh.out" || fail "printed counts differ"
"$SL" mesh s1 -o "$tmp/small.ply" --ascii-ply --decimate 4 --server "$server" >/dev/null ||
  fail "mesh --ascii-ply --decimate 4"
small_faces=$(LC_ALL=C awk '$1 == "element" && $2 == "face" {print $3; exit}' "$tmp/small.ply")
echo "check: --decimate 4 keeps fewer triangles ($small_faces < $faces), ASCII"
LC_ALL=C grep -q '^format ascii 1.0' "$tmp/small.ply" || fail "--ascii-ply wrote no ASCII PLY"
[ "$small_faces" -lt "$faces" ] || fail "--decimate 4 kept $small_faces of $faces triangles"
"$SL" mesh s1 -o "$tmp/none.ply" --bbox 100,100,100,101,101,101 --server "$server" >/dev/null ||
  fail "mesh --bbox far away"
none_faces=$(LC_ALL=C awk '$1 == "element" && $2 == "face" {print $3; exit}' "$tmp/none.ply")
[ "$none_faces" -eq 0 ] || fail "a box 100 m away holds $none_faces triangles"

echo "check: pose halfway between poses 5 and 6 is their midpoint, between their seqs"
read -r t5 x5 y5 z5 _ < <(awk '!/^#/ {n++} n == 5 {print; exit}' "$tmp/t.tum")
read -r t6 x6 y6 z6 _ < <(awk '!/^#/ {n++} n == 6 {print; exit}' "$tmp/t.tum")
seq5=$(awk -F, 'NR == 6 {print $1}' "$tmp/t.csv")
seq6=$(awk -F, 'NR == 7 {print $1}' "$tmp/t.csv")
mid=$(/usr/bin/python3 -c "
from decimal import Decimal as D
print(((D('$t5') + D('$t6')) / 2).quantize(D('1e-9')))")
"$SL" pose s1 --at "$mid" --server "$server" | tee "$tmp/pose.txt" || fail "pose s1 --at $mid"
grep -q "^between_seqs: $seq5 $seq6\$" "$tmp/pose.txt" || fail "expected between_seqs $seq5 $seq6"
awk -v x="$x5" -v X="$x6" -v y="$y5" -v Y="$y6" -v z="$z5" -v Z="$z6" '$1 == "position_m:" {
  d = ($2 - (x + X) / 2) ^ 2 + ($3 - (y + Y) / 2) ^ 2 + ($4 - (z + Z) / 2) ^ 2
  exit !(d < 1e-10)  # printed with 6 decimals: |error| <= 5e-7 m per axis
}' "$tmp/pose.txt" || fail "the pose at the midpoint time is not the midpoint"

echo "check: watch --count 3 prints the next 3 poses as the agent sends 10 more frames"
timeout 60 "$SL" watch s1 --count 3 --server "$server" >"$tmp/watch.txt" 2>"$tmp/watch.err" &
watch_pid=$!
pids+=("$watch_pid")
sleep 1  # let the subscription start; a late one still sees 3 of the 10 frames (2 s at 5 Hz)
timeout 120 "$AGENT" --server "$server" --session s1 --source sim --frames 30 --rate 5 \
  --spool "$tmp/spool" 2>"$tmp/agent2.err" || fail "second agent run: $(tail -n3 "$tmp/agent2.err")"
rc=0
wait "$watch_pid" || rc=$?
cat "$tmp/watch.txt"
[ "$rc" -eq 0 ] || fail "watch --count 3 exited $rc: $(cat "$tmp/watch.err")"
[ "$(wc -l <"$tmp/watch.txt")" -eq 4 ] || fail "expected a header and 3 pose lines"
awk 'NR > 1 && !($1 > 20 && NF == 11) {exit 1}' "$tmp/watch.txt" ||
  fail "expected 3 lines of 11 columns with seqs past 20"

for signal in INT TERM; do
  echo "check: SIG$signal (INT: Ctrl-C) stops watch cleanly: exit 0, nothing on stderr"
  "$SL" watch s1 --server "$server" >"$tmp/watch.txt" 2>"$tmp/watch.err" &
  watch_pid=$!
  pids+=("$watch_pid")
  sleep 1
  kill "-$signal" "$watch_pid"
  timeout 10 tail --pid="$watch_pid" -f /dev/null || fail "watch did not stop on SIG$signal"
  rc=0
  wait "$watch_pid" || rc=$?
  [ "$rc" -eq 0 ] && [ ! -s "$tmp/watch.err" ] ||
    fail "SIG$signal: exit $rc, stderr: $(cat "$tmp/watch.err")"
  [ "$(head -n1 "$tmp/watch.txt" | awk '{print $1}')" = "seq" ] || fail "watch printed no header"
done

echo "check: a server killed under watch ends it with one line and exit 1"
"$SL" watch s1 --server "$server" >/dev/null 2>"$tmp/watch.err" &
watch_pid=$!
pids+=("$watch_pid")
sleep 1
kill -9 "$server_pid"
rc=0
timeout 20 tail --pid="$watch_pid" -f /dev/null || fail "watch did not end after the server died"
wait "$watch_pid" || rc=$?
echo "       exit $rc: $(cat "$tmp/watch.err")"
[ "$rc" -eq 1 ] || fail "expected exit 1, got $rc"
[ "$(wc -l <"$tmp/watch.err")" -eq 1 ] && grep -q '^sightline watch: ' "$tmp/watch.err" ||
  fail "expected one 'sightline watch:' line"

echo "check: a restarted server has s1; sessions close s1 makes it closed, and it stays queryable"
: >"$tmp/server.out"
"$SERVER" --insecure-plaintext --no-auth --listen 127.0.0.1:0 --db "$tmp/db.sqlite" >"$tmp/server.out" 2>"$tmp/server.err" &
server_pid=$!
pids+=("$server_pid")
for _ in $(seq 100); do
  grep -q '^listening on ' "$tmp/server.out" && break
  sleep 0.1
done
server=$(sed -n 's/^listening on //p' "$tmp/server.out")
[ -n "$server" ] || fail "the restarted sightline-server did not print 'listening on'"
"$SL" sessions close s1 --server "$server" | tee "$tmp/close.txt" || fail "sessions close s1"
grep -q "'s1' is closed" "$tmp/close.txt" || fail "sessions close did not say s1 is closed"
"$SL" sessions list --server "$server" >"$tmp/list.txt" || fail "sessions list after close"
awk 'NR == 2 {exit !($1 == "s1" && $2 == "closed")}' "$tmp/list.txt" ||
  fail "expected s1 closed: $(sed -n 2p "$tmp/list.txt")"
"$SL" trajectory s1 -o "$tmp/after.tum" --server "$server" >/dev/null ||
  fail "trajectory of a closed session"
[ "$(grep -cv '^#' "$tmp/after.tum")" -ge 23 ] || fail "the closed session lost poses"

echo "PASS: cli errors (parts 1, 2 and 3)"
