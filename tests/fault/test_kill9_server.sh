#!/usr/bin/env bash
# kill -9 the server during ingest (reliability plan C1). 5 sightline-agent processes (--source
# sim-loop, 1000 frames of 64x64 each at 15 Hz, every 50th frame written twice to exercise dedupe) stream
# into one server, which is killed with SIGKILL 20 times at U(0.5, 1.5) s and restarted after
# U(0, 0.5) s. Afterwards, for every session: seqs 1..1000 stored exactly once, one pose each,
# every frame in the agent's ack ledger stored, no gap records, integrity_check ok, and every
# pose bit-identical to an uninterrupted reference run (which runs alongside on its own server).
# Negative control: the same with the server's dedupe switched off (SIGHTLINE_TEST_NO_DEDUPE=1,
# 1 session x 300 frames, every 10th frame doubled, no kills): the checks must FAIL.
# SIGHTLINE_SOAK=1: 50 kills, 5 x 3000 frames.
# Usage: bash test_kill9_server.sh <build-dir> <project-root>
BUILD=$(cd "$1" && pwd)
ROOT=$(cd "$2" && pwd)
source "$ROOT/tests/fault/lib.sh"

SESSIONS=5 FRAMES=1000 KILLS=20 RATE=15
[ "$SOAK" = 1 ] && FRAMES=3000 KILLS=50
names=$(seq -s, -f 'k%g' 1 $SESSIONS)

log "reference: one uninterrupted session of $FRAMES frames on its own server"
start_server refsrv "$tmp/ref.db" 0
start_agent ref "$PORT_refsrv" ref --source sim-loop --frames "$FRAMES"

log "kill -9 run: $SESSIONS agents x $FRAMES frames at $RATE Hz, $KILLS kills"
start_server srv "$tmp/kill.db" 0
PORT=$PORT_srv
for i in $(seq $SESSIONS); do
  SIGHTLINE_TEST_DUPLICATE_EVERY=50 start_agent "k$i" "$PORT" "k$i" --source sim-loop \
    --frames "$FRAMES" --rate "$RATE"
done
kills=0
t_kills=$(now)
while [ $kills -lt $KILLS ]; do
  sleep "$(uniform 0.5 1.5)"
  running=0
  for i in $(seq $SESSIONS); do alive "k$i" && running=$((running + 1)); done
  [ $running -gt 0 ] || fail "the agents finished after only $kills kills (ingest too short)"
  kill -9 "${PIDS[srv]}"
  wait "${PIDS[srv]}" 2>/dev/null || true
  kills=$((kills + 1))
  acked=$(cat "$tmp"/k*.ledger 2>/dev/null | wc -l)
  echo "kill $kills: $running agents streaming, $acked frames acknowledged so far" >>"$tmp/kills.log"
  sleep "$(uniform 0 0.5)"
  start_server srv "$tmp/kill.db" "$PORT"
done
log "$KILLS kills done in $(elapsed "$t_kills") s; $(tail -n 1 "$tmp/kills.log")"
for i in $(seq $SESSIONS); do
  wait_pid "k$i" 300
  [ "$RC" = 0 ] || fail "agent k$i exited $RC"
done
wait_pid ref 300
[ "$RC" = 0 ] || fail "the reference agent exited $RC"
log "all agents finished; stopping the servers (SIGTERM)"
kill -TERM "${PIDS[srv]}" "${PIDS[refsrv]}"
wait_pid srv 30
[ "$RC" = 0 ] || fail "server exit $RC after SIGTERM"
wait_pid refsrv 30

ledgers=()
for i in $(seq $SESSIONS); do ledgers+=(--ledger "$tmp/k$i.ledger"); done
"${CHECK[@]}" stored "$tmp/kill.db" --sessions "$names" --frames "$FRAMES" "${ledgers[@]}" ||
  fail "exactly-once checks after $KILLS kills"
"${CHECK[@]}" stored "$tmp/ref.db" --sessions ref --frames "$FRAMES" --ledger "$tmp/ref.ledger" ||
  fail "the reference run"
"${CHECK[@]}" poses "$tmp/kill.db" "$tmp/ref.db" --ref-session ref --sessions "$names" ||
  fail "poses after $KILLS kills differ from the uninterrupted run"
dups=$(grep -c 'duplicate' "$tmp/srv.err" || true)
log "kill -9: $KILLS kills, $(cat "$tmp"/k*.ledger | sort -u | wc -l) distinct frames acknowledged"

log "negative control: dedupe off (SIGHTLINE_TEST_NO_DEDUPE=1), every 10th frame sent twice"
SIGHTLINE_TEST_NO_DEDUPE=1 start_server ctlsrv "$tmp/control.db" 0
SIGHTLINE_TEST_DUPLICATE_EVERY=10 start_agent ctl "$PORT_ctlsrv" ctl --source sim-loop --frames 300
wait_pid ctl 90
log "control agent exit $RC (124 = still not done after 90 s)"
kill -TERM "${PIDS[ctlsrv]}"
wait_pid ctlsrv 30
control_failed=0
"${CHECK[@]}" stored "$tmp/control.db" --sessions ctl --frames 300 --ledger "$tmp/ctl.ledger" ||
  control_failed=1
"${CHECK[@]}" poses "$tmp/control.db" "$tmp/ref.db" --ref-session ref --sessions ctl --frames 300 ||
  control_failed=1
[ $control_failed = 1 ] ||
  fail "negative control: with dedupe off the checks still passed (the harness lost its teeth)"
log "negative control: the checks failed without dedupe, as they must"
log "PASS ($(elapsed "$T0") s)"
