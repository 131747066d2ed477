#!/usr/bin/env bash
# The HTTP gateway under the security rules of docs/security.md, with real processes: HTTPS with
# certificates from deploy/make-dev-certs.sh, bearer tokens from `sightline-server tokens`, two
# tenants (a and b) each fed by a real agent over TLS with its ingest token; then
# tests/integration/http/test_gateway_security.py checks that the gateway decides tenant and
# scope per request exactly as gRPC does (401, 403, cross-tenant 404 identical to a missing
# session, per-request tokens on one keep-alive connection, the viewer's cookie sign-in, a
# revoked token ending a live event stream), and that no token reaches the server's log.
# Usage: bash test_http_security.sh <path-to-sightline> <project-root>
set -euo pipefail
SL=$1
ROOT=$(cd "$2" && pwd)
BUILD=$(cd "$(dirname "$SL")/../.." && pwd)
AGENT=$BUILD/robot_agent/sightline-agent
SERVER=$BUILD/server/sightline-server
PY=/usr/bin/python3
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
    [ -f "$f" ] && { echo "--- $f" >&2; tail -n 20 "$f" >&2; }
  done
  exit 1
}
bash "$ROOT/deploy/make-dev-certs.sh" "$tmp/certs" a/robot-a b/robot-b >/dev/null 2>"$tmp/certs.err" ||
  fail "make-dev-certs.sh failed"
DB=$tmp/server.db
token() {  # tenant scope name -> the secret, into $tmp/NAME.token
  (umask 077; "$SERVER" tokens create --db "$DB" --tenant "$1" --scope "$2" --name "$3" \
    >"$tmp/$3.token" 2>>"$tmp/tokens.err")
}
token a ingest robot-a
token b ingest robot-b
token a read viewer-a
token b read viewer-b
token a read viewer-a2
token a admin admin-a
token ops metrics scraper

"$SERVER" --listen 127.0.0.1:0 --http 127.0.0.1:0 --db "$DB" --tls-cert "$tmp/certs/server.pem" \
  --tls-key "$tmp/certs/server.key" </dev/null >"$tmp/server.out" 2>"$tmp/server.err" &
server_pid=$!
for _ in $(seq 100); do
  grep -q '^http on ' "$tmp/server.out" && break
  kill -0 "$server_pid" 2>/dev/null || fail "the server exited at start"
  sleep 0.1
done
GRPC=$(sed -n 's/^listening on //p' "$tmp/server.out")
HTTP=$(sed -n 's/^http on //p' "$tmp/server.out")
[ -n "$HTTP" ] || fail "no 'http on' line"
for t in a b; do
  "$AGENT" --server "$GRPC" --session "map-$t" --source sim --frames 20 --spool "$tmp/spool-$t" \
    --ca "$tmp/certs/ca.pem" --token-file "$tmp/robot-$t.token" 2>"$tmp/agent-$t.err" ||
    fail "agent of tenant $t failed"
done

SIGHTLINE_HTTPS="https://localhost:${HTTP##*:}" SIGHTLINE_CA="$tmp/certs/ca.pem" \
  SIGHTLINE_TOKENS="$tmp" SIGHTLINE_SERVER="$SERVER" SIGHTLINE_DB="$DB" \
  SIGHTLINE_HTTP_PORT="${HTTP##*:}" \
  "$PY" "$ROOT/tests/integration/http/test_gateway_security.py" -v 2>&1 |
  tee "$tmp/unittest.log" | grep -E '^(test_|Ran |OK|FAILED)' || true
grep -q '^OK' "$tmp/unittest.log" || { cat "$tmp/unittest.log" >&2; fail "test_gateway_security.py failed"; }

# No token secret ever reaches the server's log.
for f in "$tmp"/*.token; do
  secret=$(cat "$f")
  if grep -qF "$secret" "$tmp/server.err" "$tmp/server.out"; then fail "a token is in the server's log"; fi
  if grep -qF "${secret:0:16}" "$tmp/server.err"; then fail "a token prefix is in the server's log"; fi
done
echo "PASS: HTTP gateway security"
