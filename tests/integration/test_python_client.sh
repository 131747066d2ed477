#!/usr/bin/env bash
# The Python client (clients/python) against real processes on loopback: sightline-server on a
# fresh database, filled by sightline-agent (session s1, 40 simulated frames); the unittest file
# clients/python/tests/test_client.py then checks sessions, trajectories (against the CLI's TUM
# output), meshes (against the CLI's PLY), pose-at-t, errors and live poses (a second agent run
# streams session s2); and examples/fetch_map.py runs once. The stubs are generated here, into
# the temporary folder, with Debian's protoc and grpc_python_plugin. Installs nothing: ./dev does.
# Usage: bash test_python_client.sh <path-to-sightline> <project-root>
set -euo pipefail
# The server here runs in the development mode (loopback plaintext, no tokens: docs/security.md);
# the agent and the CLI are told so. tests/integration/test_security.sh covers TLS and tokens.
export SIGHTLINE_INSECURE_PLAINTEXT=1
SL=$1
ROOT=$(cd "$2" && pwd)
BUILD=$(cd "$(dirname "$SL")/../.." && pwd)
AGENT=$BUILD/robot_agent/sightline-agent
SERVER=$BUILD/server/sightline-server
PY=/usr/bin/python3  # Debian's, with python3-grpcio and python3-numpy
tmp=$(mktemp -d)
server_pid=""
cleanup() {
  [ -n "$server_pid" ] && kill -TERM "$server_pid" 2>/dev/null || true  # exits within its grace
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
[ -x "$PY" ] || fail "no $PY (Debian's python3)"
"$PY" -c 'import grpc, google.protobuf, numpy' 2>"$tmp/imports.err" ||
  fail "$PY lacks grpc, protobuf or numpy: apt-get install python3-grpcio python3-protobuf python3-numpy (./dev does)"

export PYTHONPATH=$ROOT/clients/python
export XDG_CACHE_HOME=$tmp/cache  # nothing written to the user's cache
echo "== stubs: protoc + grpc_python_plugin -> $tmp/stubs"
"$PY" -m sightline.stubs "$tmp/stubs" --proto-root "$ROOT/proto" >/dev/null 2>"$tmp/stubs.err" ||
  fail "generating the stubs"
export SIGHTLINE_STUBS=$tmp/stubs

"$SERVER" --insecure-plaintext --no-auth --listen 127.0.0.1:0 --db "$tmp/server.db" </dev/null >"$tmp/server.out" \
  2>"$tmp/server.err" &
server_pid=$!
ADDR=""
for _ in $(seq 100); do
  ADDR=$(sed -n 's/^listening on //p' "$tmp/server.out")
  [ -n "$ADDR" ] && break
  kill -0 "$server_pid" 2>/dev/null || fail "the server exited at start"
  sleep 0.1
done
[ -n "$ADDR" ] || fail "the server did not print 'listening on' within 10 s"
echo "== server on $ADDR"

echo "== agent: session s1, --source sim --frames 40"
"$AGENT" --server "$ADDR" --session s1 --source sim --frames 40 --spool "$tmp/spool-s1" \
  </dev/null >"$tmp/agent-s1.out" 2>"$tmp/agent-s1.err" || fail "agent exited $?"

echo "== clients/python/tests/test_client.py"
SIGHTLINE_ADDR=$ADDR SIGHTLINE_CLI=$SL SIGHTLINE_AGENT=$AGENT SIGHTLINE_TEST_TMP=$tmp \
  "$PY" "$ROOT/clients/python/tests/test_client.py" 2>&1 | tee "$tmp/unittest.log" ||
  fail "the Python client's tests failed"
grep -q '^OK$' "$tmp/unittest.log" || fail "unittest did not end with OK"
grep -Eq '^Ran [1-9][0-9]* tests? ' "$tmp/unittest.log" || fail "unittest ran no test"

echo "== examples/fetch_map.py, without SIGHTLINE_STUBS: the client generates them into its cache"
env -u SIGHTLINE_STUBS "$PY" "$ROOT/clients/python/examples/fetch_map.py" --server "$ADDR" \
  --session s1 --ply "$tmp/example.ply" --watch-timeout 1 >"$tmp/example.out" \
  2>"$tmp/example.err" || { cat "$tmp/example.out"; fail "fetch_map.py exited $?"; }
cat "$tmp/example.out"
cached=$(find "$tmp/cache/sightline/python-stubs" -path '*/sightline/v1/poses_pb2_grpc.py' | wc -l)
echo "check: stubs generated once into \$XDG_CACHE_HOME/sightline/python-stubs ($cached)"
[ "$cached" -eq 1 ] || fail "expected one generated stub set in the cache, found $cached"
grep -q '^trajectory: 40 poses' "$tmp/example.out" || fail "the example did not print 40 poses"
grep -q '^mesh: wrote .*example.ply' "$tmp/example.out" || fail "the example wrote no mesh"
triangles=$(sed -n 's/^element face //p' "$tmp/example.ply")
expected=$("$SL" mesh s1 --server "$ADDR" -o "$tmp/cli.ply" 2>&1 | sed -n 's/.* \([0-9]*\) triangles.*/\1/p')
echo "check: the example's PLY has the CLI's $expected triangles (got $triangles)"
[ -n "$triangles" ] && [ "$triangles" = "$expected" ] || fail "PLY triangles $triangles != $expected"

echo "PASS: python_client"
