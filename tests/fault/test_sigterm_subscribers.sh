#!/usr/bin/env bash
# SIGTERM during ingest (reliability plan C2/A13) and slow and stuck subscribers (A11).
# Part 1: one session of 1000 frames streams at full speed while three live subscribers watch it:
#   normal (reads everything), slow (one pose per 0.2 s) and stuck (never reads, BDP probing off
#   so the 64 KiB window fills). The server (--subscriber-stall-ms 3000) must cancel the stuck
#   one (DEADLINE_EXCEEDED) while the normal one stays open and sees the newest pose and the slow
#   one stays open and keeps receiving.
# Part 2: two agents (600 frames each, 20 Hz) stream while the server gets SIGTERM 3 times:
#   each stop must exit 0 within --shutdown-grace-ms 2000 (+1.5 s), say "stopped cleanly" and
#   leave no -wal content; after the restarts every seq is stored exactly once and every
#   acknowledged frame is stored.
# Usage: bash test_sigterm_subscribers.sh <build-dir> <project-root>
BUILD=$(cd "$1" && pwd)
ROOT=$(cd "$2" && pwd)
source "$ROOT/tests/fault/lib.sh"
PY=/usr/bin/python3
export PYTHONPATH=$ROOT/clients/python
export XDG_CACHE_HOME=$tmp/cache
"$PY" -m sightline.stubs "$tmp/stubs" --proto-root "$ROOT/proto" >/dev/null 2>"$tmp/stubs.err" ||
  fail "generating the Python stubs"
export SIGHTLINE_STUBS=$tmp/stubs
SUB=(env -u PYTHONPATH "$PY" "$ROOT/tests/fault/subscriber.py")  # the stubs only, not the client package
GRACE_MS=2000

start_server srv "$tmp/s.db" 0 --shutdown-grace-ms $GRACE_MS --subscriber-stall-ms 3000
PORT=$PORT_srv
log "part 1: subscribers (normal, slow, stuck) on a session of 1000 frames"
# The session must exist before Subscribe: a first agent run creates it with one frame.
start_agent sub "$PORT" subs --source sim-loop --frames 1
wait_pid sub 60
[ "$RC" = 0 ] || fail "creating the session"
for mode in normal slow stuck; do
  "${SUB[@]}" $mode "127.0.0.1:$PORT" subs "$tmp/sub-$mode.result" 25 2>"$tmp/sub-$mode.err" &
  PIDS[sub-$mode]=$!
done
sleep 1
start_agent sub "$PORT" subs --source sim-loop --frames 1000
wait_pid sub 120
[ "$RC" = 0 ] || fail "the ingest agent of part 1 exited $RC"
for mode in normal slow stuck; do
  wait_pid sub-$mode 60
  [ -s "$tmp/sub-$mode.result" ] || fail "subscriber $mode wrote no result"
  log "subscriber $mode: $(cat "$tmp/sub-$mode.result")"
done
read -r _ n_stuck _ last_stuck _ status_stuck <"$tmp/sub-stuck.result"
read -r _ n_normal _ last_normal _ status_normal <"$tmp/sub-normal.result"
read -r _ n_slow _ last_slow _ status_slow <"$tmp/sub-slow.result"
[ "$status_stuck" = DEADLINE_EXCEEDED ] || [ "$status_stuck" = CANCELLED ] ||
  fail "the stuck subscriber was not cancelled (status $status_stuck)"
[ "$n_stuck" -lt 1000 ] || fail "the stuck subscriber got all $n_stuck poses: it was never stuck"
[ "$status_normal" = open ] && [ "$last_normal" = 1000 ] ||
  fail "the normal subscriber: status $status_normal, last seq $last_normal (want open, 1000)"
# The slow one is not cancelled and keeps getting poses. It does not see the newest pose: it reads
# through what its 64 KiB window buffered (about 500 poses) before the server's coalescing
# applies, so its staleness is window / read rate (docs/reliability-tests.md, "Not covered yet").
[ "$status_slow" = open ] && [ "$n_slow" -ge 50 ] ||
  fail "the slow subscriber: status $status_slow after $n_slow poses (want open, >= 50)"

log "part 2: SIGTERM x3 during ingest of 2 x 600 frames"
start_agent t1 "$PORT" term1 --source sim-loop --frames 600 --rate 20
start_agent t2 "$PORT" term2 --source sim-loop --frames 600 --rate 20
for k in 1 2 3; do
  sleep "$(uniform 3 6)"
  alive t1 || alive t2 || fail "the agents finished after $((k - 1)) SIGTERMs (ingest too short)"
  t=$(now)
  kill -TERM "${PIDS[srv]}"
  wait_pid srv 30
  took=$(elapsed "$t")
  [ "$RC" = 0 ] || fail "SIGTERM $k: the server exited $RC"
  awk -v d="$took" -v g=$GRACE_MS 'BEGIN { exit !(d <= g / 1000 + 1.5) }' ||
    fail "SIGTERM $k: the stop took $took s (grace $((GRACE_MS / 1000)) s)"
  [ "$(tail -n 1 "$tmp/srv.err")" = "sightline-server: stopped cleanly" ] ||
    fail "SIGTERM $k: no 'stopped cleanly'"
  wal=$(stat -c %s "$tmp/s.db-wal" 2>/dev/null || echo 0)
  [ "$wal" = 0 ] || fail "SIGTERM $k: the -wal file holds $wal bytes after a clean stop"
  log "SIGTERM $k: exit 0 in $took s, wal $wal bytes, $(cat "$tmp"/t*.ledger 2>/dev/null | wc -l) frames acknowledged"
  sleep "$(uniform 0.2 1)"
  start_server srv "$tmp/s.db" "$PORT" --shutdown-grace-ms $GRACE_MS --subscriber-stall-ms 3000
done
wait_pid t1 120
[ "$RC" = 0 ] || fail "agent t1 exit $RC"
wait_pid t2 120
[ "$RC" = 0 ] || fail "agent t2 exit $RC"
kill -TERM "${PIDS[srv]}"
wait_pid srv 30
"${CHECK[@]}" stored "$tmp/s.db" --sessions term1,term2 --frames 600 \
  --ledger "$tmp/t1.ledger" --ledger "$tmp/t2.ledger" || fail "stored frames after 3 SIGTERMs"
log "PASS ($(elapsed "$T0") s)"
