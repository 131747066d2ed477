#!/usr/bin/env bash
# The HTTP gateway (docs/http.md) against real processes on loopback: sightline-server with
# --http on a fresh database, fed by a real sightline-agent streaming the simulated robot run at
# 15 Hz; tests/integration/http/test_gateway.py then checks, with Python's standard HTTP client,
# the JSON (against the CLI's gRPC answers), the PLY (against `sightline mesh`), the live
# server-sent events while the agent streams, /metrics (parsed by the Prometheus client's own
# parser), the viewer's files, the errors, and a SIGTERM with an event stream open.
# Usage: bash test_http_gateway.sh <path-to-sightline> <project-root>
set -euo pipefail
# The server here runs in the development mode (loopback plaintext, no tokens: docs/security.md).
export SIGHTLINE_INSECURE_PLAINTEXT=1
SL=$1
ROOT=$(cd "$2" && pwd)
BUILD=$(cd "$(dirname "$SL")/../.." && pwd)
AGENT=$BUILD/robot_agent/sightline-agent
SERVER=$BUILD/server/sightline-server
PY=/usr/bin/python3  # Debian's, with python3-prometheus-client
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
[ -x "$SERVER" ] || fail "no server binary at $SERVER"
[ -x "$AGENT" ] || fail "no agent binary at $AGENT"
"$PY" -c 'import prometheus_client' 2>/dev/null || fail "python3-prometheus-client is missing (./dev installs it)"

# Plain HTTP beyond loopback is refused, with a clear message, before anything is opened.
if "$SERVER" --insecure-plaintext --no-auth --listen 127.0.0.1:0 --http 0.0.0.0:0 \
  --db "$tmp/refused.db" >"$tmp/refused.out" 2>"$tmp/refused.err"; then
  fail "the server accepted plain HTTP on 0.0.0.0"
fi
grep -q "only on a loopback address" "$tmp/refused.err" || fail "no clear refusal: $(cat "$tmp/refused.err")"
[ ! -e "$tmp/refused.db" ] || fail "a refused start created the database"

"$SERVER" --insecure-plaintext --no-auth --listen 127.0.0.1:0 --http 127.0.0.1:0 \
  --web-root "$BUILD/web" --db "$tmp/server.db" </dev/null >"$tmp/server.out" 2>"$tmp/server.err" &
server_pid=$!
for _ in $(seq 100); do
  grep -q '^http on ' "$tmp/server.out" && break
  kill -0 "$server_pid" 2>/dev/null || fail "the server exited at start"
  sleep 0.1
done
GRPC=$(sed -n 's/^listening on //p' "$tmp/server.out")
HTTP=$(sed -n 's/^http on //p' "$tmp/server.out")
[ -n "$GRPC" ] && [ -n "$HTTP" ] || fail "the server did not print both addresses"
case "$HTTP" in *:0) fail "the server printed port 0 instead of the bound one" ;; esac

"$AGENT" --server "$GRPC" --session live --source sim --rate 15 --frames 60 \
  --spool "$tmp/spool" 2>"$tmp/agent.err" &
agent_pid=$!

SIGHTLINE_HTTP="http://$HTTP" SIGHTLINE_GRPC="$GRPC" SIGHTLINE_CLI="$SL" \
  SIGHTLINE_AGENT_PID="$agent_pid" SIGHTLINE_SERVER_PID="$server_pid" SIGHTLINE_DB="$tmp/server.db" \
  SIGHTLINE_WEB_ROOT="$BUILD/web" SIGHTLINE_TMP="$tmp" \
  "$PY" "$ROOT/tests/integration/http/test_gateway.py" -v 2>&1 | tee "$tmp/unittest.log" |
  grep -E '^(test_|Ran |OK|FAILED)' || true
grep -q '^OK' "$tmp/unittest.log" || { cat "$tmp/unittest.log" >&2; fail "tests/integration/http/test_gateway.py failed"; }
wait "$agent_pid" || fail "the agent failed"
agent_pid=""

# SIGTERM with an event stream open: the gateway ends the stream and the server exits 0.
"$PY" - "http://$HTTP/api/v1/sessions/live/events" >"$tmp/sse.out" 2>"$tmp/sse.err" <<'PYEOF' &
import sys, urllib.request
with urllib.request.urlopen(sys.argv[1], timeout=30) as r:
    for line in r:
        print(line.decode().rstrip(), flush=True)
PYEOF
sse_pid=$!
sleep 1.5
kill -TERM "$server_pid"
start=$(date +%s%N)
wait "$server_pid" || fail "the server did not exit 0 on SIGTERM with an event stream open"
server_pid=""
elapsed_ms=$((($(date +%s%N) - start) / 1000000))
wait "$sse_pid" || fail "the event stream did not end cleanly"
grep -q '^event: stats' "$tmp/sse.out" || fail "the event stream sent no statistics"
echo "SIGTERM with an open event stream: exit 0 after ${elapsed_ms} ms"
grep -q "stopped cleanly" "$tmp/server.err" || fail "no clean stop"
echo "PASS: HTTP gateway"
