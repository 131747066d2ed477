#!/usr/bin/env bash
# Agent and server as real processes on loopback: sightline-agent streams the simulated robot run
# into sightline-server, and every frame is stored exactly once even when the agent is killed -9
# mid-run, stopped by SIGTERM, or the server is killed -9 under it and restarted; a spool that
# overflows while the server is down reaches the server as one explicit gap.
# Usage: bash test_agent_server.sh <path-to-sightline> <project-root>
set -euo pipefail
# The server here runs in the development mode (loopback plaintext, no tokens: docs/security.md);
# the agent and the CLI are told so. tests/integration/test_security.sh covers TLS and tokens.
export SIGHTLINE_INSECURE_PLAINTEXT=1
SL=$1
BUILD=$(cd "$(dirname "$SL")/../.." && pwd)
AGENT=$BUILD/robot_agent/sightline-agent
SERVER=$BUILD/server/sightline-server
tmp=$(mktemp -d)
server_pid=""
agent_pid=""
cleanup() {
  [ -n "$agent_pid" ] && kill -9 "$agent_pid" 2>/dev/null || true
  [ -n "$server_pid" ] && kill -9 "$server_pid" 2>/dev/null || true
  wait 2>/dev/null || true
  rm -rf "$tmp"
}
trap cleanup EXIT

fail() {
  echo "FAIL: $*" >&2
  for f in "$tmp"/*.err; do
    [ -f "$f" ] && { echo "--- $f" >&2; tail -n 20 "$f" >&2; }
  done
  exit 1
}
[ -x "$AGENT" ] || fail "no agent binary at $AGENT (build sightline-agent)"
[ -x "$SERVER" ] || fail "no server binary at $SERVER (build sightline-server)"
command -v sqlite3 >/dev/null || fail "sqlite3 is needed to read the database"

DB=$tmp/server.db
PORT=0
# Starts the server on $PORT (0: any) and sets PORT to the one it listens on.
start_server() {
  : >"$tmp/server.out"
  "$SERVER" --insecure-plaintext --no-auth --listen "127.0.0.1:$PORT" --db "$DB" </dev/null >"$tmp/server.out" \
    2>>"$tmp/server.err" &
  server_pid=$!
  for _ in $(seq 100); do
    if grep -q '^listening on ' "$tmp/server.out"; then
      PORT=$(sed -n 's/^listening on .*:\([0-9]*\)$/\1/p' "$tmp/server.out")
      return 0
    fi
    kill -0 "$server_pid" 2>/dev/null || fail "the server exited at start"
    sleep 0.1
  done
  fail "the server did not print 'listening on' within 10 s"
}

# Poses stored for session $1: "count distinct min max epochs".
poses() {
  sqlite3 "$DB" "select count(*), count(distinct p.seq), coalesce(min(p.seq), 0),
                        coalesce(max(p.seq), 0), count(distinct p.epoch)
                 from poses p join sessions s on p.session_id = s.id where s.name = '$1'" |
    tr '|' ' '
}

# Expects session $1 to hold seqs 1..$2 exactly once, from one epoch.
expect_exactly_once() {
  local got
  got=$(poses "$1")
  echo "check: session $1 has poses for seq 1..$2 exactly once (count distinct min max epochs: $got)"
  [ "$got" = "$2 $2 1 $2 1" ] || fail "session $1: expected '$2 $2 1 $2 1', got '$got'"
}

agent() {  # agent SESSION EXTRA_FLAGS...: runs in the foreground, stderr to SESSION.err
  local session=$1
  shift
  "$AGENT" --server "127.0.0.1:$PORT" --session "$session" --source sim \
    --spool "$tmp/spool-$session" "$@" </dev/null >>"$tmp/$session.out" 2>>"$tmp/$session.err"
}
agent_bg() {  # the same in the background; agent_pid is the agent's own pid (not a subshell's)
  local session=$1
  shift
  "$AGENT" --server "127.0.0.1:$PORT" --session "$session" --source sim \
    --spool "$tmp/spool-$session" "$@" </dev/null >>"$tmp/$session.out" 2>>"$tmp/$session.err" &
  agent_pid=$!
}

start_server
echo "== server on 127.0.0.1:$PORT"

echo "== agent: --source sim --frames 40"
agent run1 --frames 40 || fail "agent exited $?"
expect_exactly_once run1 40
grep -q 'finished: .*acked through 40' "$tmp/run1.err" || fail "no final summary with 'acked through 40'"
"$SL" trajectory run1 -o "$tmp/run1.tum" --server "127.0.0.1:$PORT" >/dev/null ||
  fail "sightline trajectory run1"
lines=$(grep -cv '^#' "$tmp/run1.tum" || true)
echo "check: sightline trajectory lists 40 poses (got $lines)"
[ "$lines" -eq 40 ] || fail "trajectory has $lines poses"
segments=$(find "$tmp/spool-run1" -name 'seg-*' | wc -l)
echo "check: the spool is empty after the final ack ($segments segment files)"
[ "$segments" -eq 0 ] || fail "$segments segment files left"

echo "== agent: the same command again has nothing left to send"
agent run1 --frames 40 || fail "second run exited $?"
expect_exactly_once run1 40

echo "== agent killed -9 mid-run, then restarted"
agent_bg run2 --frames 40 --rate 20
for _ in $(seq 100); do  # until the server has stored some of it
  [ "$(poses run2 | cut -d' ' -f1)" -ge 8 ] && break
  sleep 0.05
done
{ kill -9 "$agent_pid" && wait "$agent_pid"; } 2>/dev/null || true
agent_pid=""
before=$(poses run2 | cut -d' ' -f1)
echo "       killed with $before of 40 stored"
[ "$before" -lt 40 ] || fail "the agent finished before it was killed; nothing was tested"
agent run2 --frames 40 --rate 20 || fail "restarted agent exited $?"
grep -q 'resuming the source at frame' "$tmp/run2.err" || fail "the restart did not resume"
expect_exactly_once run2 40

echo "== agent stopped by SIGTERM: exit 0 with the rest spooled, sent by the next run"
agent_bg run3 --frames 40 --rate 20
sleep 0.7
kill -TERM "$agent_pid"
rc=0
wait "$agent_pid" || rc=$?
agent_pid=""
echo "check: SIGTERM -> exit $rc"
[ "$rc" -eq 0 ] || fail "SIGTERM: exit $rc"
grep -q 'stopped by signal' "$tmp/run3.err" || fail "no 'stopped by signal' summary"
[ "$(poses run3 | cut -d' ' -f1)" -lt 40 ] || fail "run3 finished before SIGTERM"
agent run3 --frames 40 --rate 20 || fail "agent after SIGTERM exited $?"
expect_exactly_once run3 40

echo "== server killed -9 under a running agent, restarted on the same port"
agent_bg run4 --frames 60 --rate 20
sleep 1
{ kill -9 "$server_pid" && wait "$server_pid"; } 2>/dev/null || true
sleep 1
start_server
rc=0
wait "$agent_pid" || rc=$?
agent_pid=""
echo "check: the agent rode out the server restart (exit $rc)"
[ "$rc" -eq 0 ] || fail "agent exited $rc across the server restart"
grep -q 'retrying' "$tmp/run4.err" || fail "the agent never saw the link go down"
expect_exactly_once run4 60

echo "== spool full while the server is down: the oldest frames arrive as one explicit gap"
{ kill -9 "$server_pid" && wait "$server_pid"; } 2>/dev/null || true
agent_bg run5 --spool-max-mb 1  # 150 frames of ~25 KB each: three times the cap
for _ in $(seq 200); do
  grep -q 'link connecting | captured 150' "$tmp/run5.err" 2>/dev/null && break
  sleep 0.05
done
grep -q 'link connecting | captured 150' "$tmp/run5.err" ||
  fail "no status line 'link connecting | captured 150' while the server was down"
bytes=$(find "$tmp/spool-run5" -name 'seg-*' -printf '%s\n' | awk '{s += $1} END {print s + 0}')
echo "check: spool within its 1 MiB cap while offline ($bytes bytes)"
[ "$bytes" -le 1048576 ] || fail "spool holds $bytes bytes, above the cap"
start_server
rc=0
wait "$agent_pid" || rc=$?
agent_pid=""
[ "$rc" -eq 0 ] || fail "run5 exited $rc"
gap=$(sqlite3 "$DB" "select g.from_seq, g.to_seq, g.declared_by from gaps g
                     join sessions s on g.session_id = s.id where s.name = 'run5'" | tr '|' ' ')
stored=$(poses run5)
echo "check: one agent-declared gap 1..K and poses K+1..150 (gap: $gap; poses: $stored)"
read -r gap_from gap_to gap_by <<<"$gap"
[ "$gap_from" = 1 ] && [ "$gap_by" = agent ] && [ "$gap_to" -gt 1 ] && [ "$gap_to" -lt 150 ] ||
  fail "expected one gap 1..K declared by the agent, got '$gap'"
kept=$((150 - gap_to))
[ "$stored" = "$kept $kept $((gap_to + 1)) 150 1" ] ||
  fail "expected poses $((gap_to + 1))..150 once each, got '$stored'"
grep -q "dropped $gap_to" "$tmp/run5.err" || fail "the summary does not report $gap_to dropped"

echo "== agent --no-model: the session aligns to raw keyframes, without the map"
agent run6 --frames 40 --no-model || fail "agent --no-model exited $?"
expect_exactly_once run6 40
"$SL" sessions show run6 --server "127.0.0.1:$PORT" >"$tmp/run6.show" || fail "sessions show run6"
echo "check: the --no-model session's tracker has model: $(grep -E '^tracker\.model *:' "$tmp/run6.show")"
grep -Eq '^tracker\.model *: *false$' "$tmp/run6.show" || fail "run6: tracker.model is not false"
grep -Eq '^tracker\.model *: *true$' <("$SL" sessions show run1 --server "127.0.0.1:$PORT") ||
  fail "run1 (the default): tracker.model is not true"
failed=$(sed -n 's/^stats\.frames_failed *: *//p' "$tmp/run6.show")
echo "check: every --no-model frame registered (frames_failed: $failed)"
[ "$failed" = 0 ] || fail "run6: $failed frames failed"

echo "== agent --tracker-config: an offline run's file becomes the session's parameters"
"$SL" track --print-config --method paper >"$tmp/paper.json" || fail "track --print-config"
sed 's/"recovery_keyframes": [0-9]*/"recovery_keyframes": 2/' "$tmp/paper.json" >"$tmp/tuned.json"
agent run7 --frames 20 --tracker-config "$tmp/tuned.json" || fail "agent --tracker-config exited $?"
expect_exactly_once run7 20
"$SL" sessions show run7 --server "127.0.0.1:$PORT" >"$tmp/run7.show" || fail "sessions show run7"
grep -Eq '^tracker\.tuning\.recovery_keyframes *: *2$' "$tmp/run7.show" ||
  fail "run7: the stored tuning lacks recovery_keyframes 2"
grep -Eq '^tracker\.pyramid_levels *: *1$' "$tmp/run7.show" ||
  fail "run7: the stored parameters are not the paper's file's (pyramid_levels)"
echo "check: the session stores the file's parameters (recovery_keyframes 2, the paper's one level)"

# Runs the command, expecting exit 2 and exactly one non-empty line on stderr.
expect_usage_error() {
  local what=$1
  shift
  local rc=0
  "$@" >/dev/null 2>"$tmp/usage.txt" || rc=$?
  echo "check: $what -> exit $rc, stderr: $(head -n1 "$tmp/usage.txt")"
  [ "$rc" -eq 2 ] || fail "$what: exit $rc, expected 2"
  [ "$(wc -l <"$tmp/usage.txt")" -eq 1 ] || fail "$what: expected one line on stderr"
}
"$AGENT" --help >/dev/null || fail "sightline-agent --help"
expect_usage_error "no --server" "$AGENT" --session a --source sim
expect_usage_error "bad --source" "$AGENT" --server 127.0.0.1:1 --session a --source tape
expect_usage_error "bad --median" "$AGENT" --server 127.0.0.1:1 --session a --source sim \
  --median 3x2x1
expect_usage_error "bad --rate" "$AGENT" --server 127.0.0.1:1 --session a --source sim --rate 0
echo '{"tuning": {"recovery_keyframe": 2}}' >"$tmp/misspelt.json"
expect_usage_error "a misspelt --tracker-config" "$AGENT" --server 127.0.0.1:1 --session a \
  --source sim --tracker-config "$tmp/misspelt.json"
expect_usage_error "--model with --no-model" "$AGENT" --server 127.0.0.1:1 --session a --source sim \
  --model --no-model

echo "PASS: agent_server"
