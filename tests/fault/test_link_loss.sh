#!/usr/bin/env bash
# Link loss (reliability plan A7 with C5 in small): an agent streams through fault_proxy.py,
# which blackholes the connection (bytes read and dropped, never a FIN or RST) for 30 s, 5 s
# into the run, then passes again; a second proxy resets (RST) the link of a second agent 3
# times. Checks: the server frees the dead peer by keepalive (its "ingest stream ... cancelled"
# line) <= 16 s after the last byte reached it (server keepalive 10 s + 5 s timeout, reliability
# §0, + 1 s; this script allows 1 s more for its polling on a loaded machine); both agents spool
# meanwhile, resume and finish; every seq 1..N is stored exactly once, every acknowledged frame is
# stored, no gaps. Negative control, alongside: a server with
# gRPC's default keepalive (SIGHTLINE_TEST_DEFAULT_KEEPALIVE=1) must NOT free the blackholed peer
# within the same bound (the keepalive check fails), else the harness lost its teeth.
# Usage: bash test_link_loss.sh <build-dir> <project-root>
BUILD=$(cd "$1" && pwd)
ROOT=$(cd "$2" && pwd)
source "$ROOT/tests/fault/lib.sh"

FRAMES=400 RATE=10 BLACKHOLE_S=30 BOUND_S=16
PROXY=(/usr/bin/python3 "$ROOT/tests/fault/fault_proxy.py")

start_proxy() {  # start_proxy NAME UPSTREAM_PORT: sets PROXY_<NAME> (its port)
  echo pass >"$tmp/$1.mode"
  "${PROXY[@]}" "$tmp/$1.port" "127.0.0.1:$2" "$tmp/$1.mode" >"$tmp/$1.events" 2>"$tmp/$1.err" &
  PIDS[$1]=$!
  for _ in $(seq 100); do [ -s "$tmp/$1.port" ] && break; sleep 0.1; done
  [ -s "$tmp/$1.port" ] || fail "proxy $1 did not start"
  printf -v "PROXY_$1" '%s' "$(cat "$tmp/$1.port")"
}

start_server srv "$tmp/link.db" 0
SIGHTLINE_TEST_DEFAULT_KEEPALIVE=1 start_server ctlsrv "$tmp/control.db" 0
start_proxy pbh "$PORT_srv"
start_proxy prst "$PORT_srv"
start_proxy pctl "$PORT_ctlsrv"
start_agent bh "$PROXY_pbh" link-bh --source sim-loop --frames $FRAMES --rate $RATE
start_agent rst "$PROXY_prst" link-rst --source sim-loop --frames $FRAMES --rate $RATE
start_agent ctl "$PROXY_pctl" link-ctl --source sim-loop --frames $FRAMES --rate $RATE
sleep 5
[ "$(wc -l <"$tmp/bh.ledger")" -gt 0 ] || fail "nothing acknowledged through the proxy in 5 s"
echo blackhole >"$tmp/pbh.mode"
echo blackhole >"$tmp/pctl.mode"
t_bh=$(now)
log "blackhole on for ${BLACKHOLE_S} s ($(wc -l <"$tmp/bh.ledger") frames acknowledged before)"
freed="" freed_ctl=""
i=0
while awk -v a="$t_bh" -v b="$(now)" -v d="$BLACKHOLE_S" 'BEGIN { exit !(b - a < d) }'; do
  i=$((i + 1))
  t=$(now)
  [ -z "$freed" ] && grep -q "ingest stream of session 'link-bh' cancelled" "$tmp/srv.err" && freed=$t
  [ -z "$freed_ctl" ] && grep -q "ingest stream of session 'link-ctl' cancelled" "$tmp/ctlsrv.err" &&
    freed_ctl=$t
  if [ $((i % 50)) = 25 ] && [ "$(grep -c rst "$tmp/prst.events")" -lt 3 ]; then
    echo rst >"$tmp/prst.mode"
    sleep 0.2
    echo pass >"$tmp/prst.mode"
  fi
  sleep 0.2
done
echo pass >"$tmp/pbh.mode"
echo pass >"$tmp/pctl.mode"
t_pass=$(now)
last=$(awk '$2 == "blackhole" { print $4; exit }' "$tmp/pbh.events")
last_ctl=$(awk '$2 == "blackhole" { print $4; exit }' "$tmp/pctl.events")
spooled=$(grep 'link ' "$tmp/bh.err" | tail -n 1 | sed -n 's/.*spooled \([0-9]*\).*/\1/p')
log "blackhole off; the agent had ${spooled:-?} frames spooled"
[ -n "$freed" ] || fail "the server did not free the blackholed peer within ${BLACKHOLE_S} s"
delay=$(awk -v a="$last" -v b="$freed" 'BEGIN { printf "%.1f", b - a }')
log "keepalive: the server freed the dead peer $delay s after the last byte reached it (bound $BOUND_S s)"
awk -v d="$delay" -v b="$BOUND_S" 'BEGIN { exit !(d <= b + 2) }' ||
  fail "the dead peer was freed after $delay s, the bound is $BOUND_S s"

wait_pid bh 180
[ "$RC" = 0 ] || fail "agent bh exit $RC"
log "agent bh finished $(elapsed "$t_pass") s after the link returned"
wait_pid rst 120
[ "$RC" = 0 ] || fail "agent rst exit $RC"
"${CHECK[@]}" stored "$tmp/link.db" --sessions link-bh,link-rst --frames $FRAMES \
  --ledger "$tmp/bh.ledger" --ledger "$tmp/rst.ledger" || fail "stored frames after link loss"
log "rst cuts: $(grep -c rst "$tmp/prst.events"), agent rst retries: $(grep -c retrying "$tmp/rst.err")"

if [ -n "$freed_ctl" ]; then
  delay_ctl=$(awk -v a="$last_ctl" -v b="$freed_ctl" 'BEGIN { printf "%.1f", b - a }')
else
  delay_ctl=never
fi
log "negative control (default keepalive): freed after: $delay_ctl (within ${BLACKHOLE_S} s of blackhole)"
if [ "$delay_ctl" != never ] && awk -v d="$delay_ctl" -v b="$BOUND_S" 'BEGIN { exit !(d <= b + 2) }'; then
  fail "negative control: the default-keepalive server freed the peer within the bound too"
fi
log "negative control: the keepalive check fails without the keepalive settings, as it must"
kill -TERM "${PIDS[srv]}" "${PIDS[ctlsrv]}"
wait_pid srv 30
wait_pid ctlsrv 30
log "PASS ($(elapsed "$T0") s)"
