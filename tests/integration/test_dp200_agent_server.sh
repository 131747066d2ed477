#!/usr/bin/env bash
# The agent's USB path end to end: an emulated DP200 (tests/integration/usb/dp200_emulator,
# umockdev) streams the simulated robot run through our USB protocol to `sightline-agent
# --source usb`, which sends it to a real sightline-server on loopback. The cable is pulled
# mid-session and plugged back in: the same session and spool go on, every frame is stored
# exactly once from one epoch, and the poses match those of the same frames sent by
# `--source sim` (the USB path only quantises the range to 1/65536 of c/2f). SIGTERM while the
# sensor is unplugged stops the agent at once, and its next run continues the session.
# Usage: bash test_dp200_agent_server.sh <path-to-sightline> <project-root>
set -euo pipefail
# The server here runs in the development mode (loopback plaintext, no tokens: docs/security.md);
# the agent and the CLI are told so. tests/integration/test_security.sh covers TLS and tokens.
export SIGHTLINE_INSECURE_PLAINTEXT=1
SL=$1
BUILD=$(cd "$(dirname "$SL")/../.." && pwd)
AGENT=$BUILD/robot_agent/sightline-agent
SERVER=$BUILD/server/sightline-server
EMULATOR=$BUILD/tests/integration/usb/dp200_emulator
tmp=$(mktemp -d)
server_pid=""
cleanup() {
  [ -n "$server_pid" ] && kill -9 "$server_pid" 2>/dev/null || true
  wait 2>/dev/null || true
  rm -rf "$tmp"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*" >&2
  for f in "$tmp"/*.err; do
    [ -f "$f" ] && { echo "--- $f" >&2; tail -n 30 "$f" >&2; }
  done
  exit 1
}
[ -x "$AGENT" ] || fail "no agent binary at $AGENT"
[ -x "$SERVER" ] || fail "no server binary at $SERVER"
[ -x "$EMULATOR" ] || fail "no emulator at $EMULATOR (build dp200_emulator)"
command -v umockdev-wrapper >/dev/null || fail "umockdev-wrapper missing (./dev installs umockdev)"
command -v sqlite3 >/dev/null || fail "sqlite3 is needed to read the database"

DB=$tmp/server.db
"$SERVER" --insecure-plaintext --no-auth --listen 127.0.0.1:0 --db "$DB" </dev/null >"$tmp/server.out" 2>"$tmp/server.err" &
server_pid=$!
for _ in $(seq 100); do
  grep -q '^listening on ' "$tmp/server.out" && break
  kill -0 "$server_pid" 2>/dev/null || fail "the server exited at start"
  sleep 0.1
done
ADDR=$(sed -n 's/^listening on //p' "$tmp/server.out")
[ -n "$ADDR" ] || fail "the server did not print 'listening on'"
echo "== server on $ADDR"

FRAMES=40
echo "== agent --source usb against the emulated DP200 (10 frames/s), unplugged after 15 frames"
echo "   for 1.5 s"
timeout 120 umockdev-wrapper "$EMULATOR" --fps 10 --unplug-after 15 --down-ms 1500 -- \
  "$AGENT" --server "$ADDR" --session usb-run --source usb --frames $FRAMES \
  --spool "$tmp/spool-usb" </dev/null >"$tmp/usb.out" 2>"$tmp/usb.err" ||
  fail "emulator + agent exited $?"
grep -q 'dp200_emulator: unplugging after' "$tmp/usb.err" || fail "the cable was never pulled"
grep -q 'device 1234:5678 disconnected' "$tmp/usb.err" || fail "the agent did not see the unplug"
grep -q 'device 1234:5678 reconnected' "$tmp/usb.err" || fail "the agent did not reconnect"
grep -q "finished: .*acked through $FRAMES" "$tmp/usb.err" || fail "no final summary with every frame acked"
echo "check: the unplug and the reconnect are in the agent's log"

poses() {  # session -> "count distinct min max epochs"
  sqlite3 "$DB" "select count(*), count(distinct p.seq), coalesce(min(p.seq), 0),
                        coalesce(max(p.seq), 0), count(distinct p.epoch)
                 from poses p join sessions s on p.session_id = s.id where s.name = '$1'" |
    tr '|' ' '
}
got=$(poses usb-run)
echo "check: session usb-run has poses for seq 1..$FRAMES exactly once (count distinct min max epochs: $got)"
[ "$got" = "$FRAMES $FRAMES 1 $FRAMES 1" ] || fail "expected '$FRAMES $FRAMES 1 $FRAMES 1', got '$got'"
sessions=$(sqlite3 "$DB" "select count(*) from sessions where name = 'usb-run'")
[ "$sessions" -eq 1 ] || fail "$sessions sessions named usb-run"
backwards=$(sqlite3 "$DB" "select count(*) from poses a join poses b on b.session_id = a.session_id
  and b.seq = a.seq + 1 join sessions s on a.session_id = s.id
  where s.name = 'usb-run' and b.capture_time_ns <= a.capture_time_ns")
echo "check: capture times increase across the replug ($backwards steps backwards)"
[ "$backwards" -eq 0 ] || fail "capture time went backwards $backwards times"

echo "== the same $FRAMES frames through --source sim, for reference"
"$AGENT" --server "$ADDR" --session sim-run --source sim --frames $FRAMES \
  --spool "$tmp/spool-sim" </dev/null >"$tmp/sim.out" 2>"$tmp/sim.err" || fail "sim agent exited $?"
worst=$(sqlite3 "$DB" "select max(abs(u.tx - s.tx) + abs(u.ty - s.ty) + abs(u.tz - s.tz))
  from poses u join sessions su on u.session_id = su.id and su.name = 'usb-run'
  join poses s on s.seq = u.seq join sessions ss on s.session_id = ss.id and ss.name = 'sim-run'")
tracked=$(sqlite3 "$DB" "select count(*) from poses p join sessions s on p.session_id = s.id
  where s.name = 'usb-run' and p.tracked = 1 and p.converged = 1")
echo "check: usb-run poses match sim-run's within 5 mm (worst L1 difference $worst m);"
echo "       $tracked of $FRAMES tracked and converged"
awk -v w="$worst" 'BEGIN { exit !(w != "" && w < 0.005) }' || fail "poses differ by $worst m"
[ "$tracked" -ge $((FRAMES - 2)) ] || fail "only $tracked frames tracked"
echo "== SIGTERM while the sensor is unplugged: the agent stops at once with exit 0; the next run"
echo "   continues the same session and numbering"
umockdev-wrapper "$EMULATOR" --fps 10 --unplug-after 10 --down-ms 30000 -- \
  "$AGENT" --server "$ADDR" --session usb-term --source usb --spool "$tmp/spool-term" \
  </dev/null >"$tmp/term.out" 2>"$tmp/term.err" &
emulator_pid=$!
for _ in $(seq 200); do
  grep -q 'device 1234:5678 disconnected' "$tmp/term.err" && break
  sleep 0.05
done
grep -q 'device 1234:5678 disconnected' "$tmp/term.err" || fail "no unplug seen"
agent_pid=""
for stat in /proc/[0-9]*/stat; do  # the emulator's child (no procps needed)
  read -r pid comm _ ppid _ <"$stat" 2>/dev/null || continue
  [ "$ppid" = "$emulator_pid" ] && [ "$comm" = "(sightline-agent)" ] && agent_pid=$pid
done
[ -n "$agent_pid" ] || fail "no agent under the emulator"
start=$(date +%s%N)
kill -TERM "$agent_pid"
rc=0
wait "$emulator_pid" || rc=$?
took_ms=$((($(date +%s%N) - start) / 1000000))
echo "check: the agent exited $rc within $took_ms ms of SIGTERM while waiting for its sensor"
[ "$rc" -eq 0 ] || fail "exit $rc after SIGTERM"
[ "$took_ms" -lt 3000 ] || fail "took $took_ms ms to stop"
grep -q 'stopped by signal: captured 10 frames' "$tmp/term.err" || fail "no summary of 10 frames"
timeout 120 umockdev-wrapper "$EMULATOR" --fps 10 -- \
  "$AGENT" --server "$ADDR" --session usb-term --source usb --frames 20 \
  --spool "$tmp/spool-term" </dev/null >>"$tmp/term.out" 2>>"$tmp/term.err" ||
  fail "the second run exited $?"
got=$(poses usb-term)
echo "check: session usb-term has seq 1..20 exactly once from one epoch ($got)"
[ "$got" = "20 20 1 20 1" ] || fail "expected '20 20 1 20 1', got '$got'"

kill -TERM "$server_pid" && wait "$server_pid" || true
server_pid=""
echo "PASS"
