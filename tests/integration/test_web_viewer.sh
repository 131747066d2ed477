#!/usr/bin/env bash
# The web viewer in a real browser: sightline-server --http on a fresh database, a real
# sightline-agent streaming the simulated robot run at 6 Hz over TLS with an ingest token, and clients/web/tests/viewer.test.mjs
# driving Debian's headless Chromium with playwright-core (from the npm registry, installed by the
# build into clients/web/node_modules), which signs in with a read token. Screenshots go to
# BUILD/test-artifacts/browser/.
# Usage: bash test_web_viewer.sh <path-to-sightline> <project-root>
set -euo pipefail
SL=$1
ROOT=$(cd "$2" && pwd)
BUILD=$(cd "$(dirname "$SL")/../.." && pwd)
AGENT=$BUILD/robot_agent/sightline-agent
SERVER=$BUILD/server/sightline-server
ARTIFACTS=$BUILD/test-artifacts/browser
tmp=$(mktemp -d)
server_pid=""
agent_pid=""
cleanup() {
  [ -n "$agent_pid" ] && kill -9 "$agent_pid" 2>/dev/null || true
  [ -n "$server_pid" ] && kill -TERM "$server_pid" 2>/dev/null || true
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
[ -f "$BUILD/web/index.html" ] || fail "the viewer is not built ($BUILD/web; needs node and npm)"
[ -x /usr/bin/chromium ] || fail "Debian's chromium is missing (./dev installs it)"
[ -d "$ROOT/clients/web/node_modules/playwright-core" ] || fail "playwright-core is missing (the build's npm ci)"

# As deployed: TLS (deploy/make-dev-certs.sh) and tokens; the browser signs in with a read token.
bash "$ROOT/deploy/make-dev-certs.sh" "$tmp/certs" >/dev/null 2>"$tmp/certs.err" || fail "certificates"
(umask 077
 "$SERVER" tokens create --db "$tmp/server.db" --tenant lab --scope ingest --name robot \
   >"$tmp/robot.token" 2>>"$tmp/tokens.err"
 "$SERVER" tokens create --db "$tmp/server.db" --tenant lab --scope read --name viewer \
   >"$tmp/viewer.token" 2>>"$tmp/tokens.err") || fail "tokens"
"$SERVER" --listen 127.0.0.1:0 --http 127.0.0.1:0 --db "$tmp/server.db" \
  --tls-cert "$tmp/certs/server.pem" --tls-key "$tmp/certs/server.key" \
  </dev/null >"$tmp/server.out" 2>"$tmp/server.err" &
server_pid=$!
for _ in $(seq 100); do
  grep -q '^http on ' "$tmp/server.out" && break
  kill -0 "$server_pid" 2>/dev/null || fail "the server exited at start"
  sleep 0.1
done
GRPC=$(sed -n 's/^listening on //p' "$tmp/server.out")
HTTP=$(sed -n 's/^http on //p' "$tmp/server.out")
[ -n "$HTTP" ] || fail "no 'http on' line"
# sim-loop: the robot run forth and back, so poses keep coming however long the browser takes.
"$AGENT" --server "$GRPC" --session robot-run --source sim-loop --frames 1200 --rate 6 --spool "$tmp/spool" \
  --ca "$tmp/certs/ca.pem" --token-file "$tmp/robot.token" 2>"$tmp/agent.err" &
agent_pid=$!
VIEWER_TOKEN=$(cat "$tmp/viewer.token") \
  node "$ROOT/clients/web/tests/viewer.test.mjs" "https://localhost:${HTTP##*:}" robot-run "$ARTIFACTS" ||
  fail "browser checks failed (screenshots in $ARTIFACTS)"
echo "PASS: web viewer (screenshots in $ARTIFACTS)"
