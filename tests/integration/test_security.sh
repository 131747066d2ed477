#!/usr/bin/env bash
# Security from the command line (docs/security.md): the server refuses plaintext off loopback
# and missing TLS files with one clear line; `tokens create|list|revoke`; the agent, the CLI and
# the Python client reach a mutual-TLS server with certificates from deploy/make-dev-certs.sh and
# tokens from files, and fail cleanly without them; no token shows in any output or log.
# tests/integration/test_security.cpp has the per-call, scope-matrix and revocation tests.
set -euo pipefail
SL=$1
ROOT=$2
BUILD=$(cd "$(dirname "$SL")/../.." && pwd)
SERVER=$BUILD/server/sightline-server
AGENT=$BUILD/robot_agent/sightline-agent
tmp=$(mktemp -d)
server_pid=""
cleanup() {
  [ -n "$server_pid" ] && kill "$server_pid" 2>/dev/null && wait "$server_pid" 2>/dev/null
  rm -rf "$tmp"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*" >&2
  exit 1
}
for f in "$SERVER" "$AGENT"; do [ -x "$f" ] || fail "$f is not built"; done

# expect_refusal WHAT EXIT MESSAGE CMD...: CMD exits EXIT with MESSAGE in its one stderr line.
expect_refusal() {
  local what=$1 want=$2 message=$3
  shift 3
  local rc=0
  "$@" >"$tmp/out.txt" 2>"$tmp/err.txt" </dev/null || rc=$?
  echo "check: $what -> exit $rc: $(head -n1 "$tmp/err.txt")"
  [ "$rc" -eq "$want" ] || fail "$what: expected exit $want, got $rc: $(cat "$tmp/err.txt")"
  grep -qF -- "$message" "$tmp/err.txt" || fail "$what: expected '$message' in: $(cat "$tmp/err.txt")"
}

echo "== certificates"
bash "$ROOT/deploy/make-dev-certs.sh" "$tmp/pki" tenant-a/robot-1 tenant-a/viewer tenant-b/robot-1
for f in ca.pem server.pem server.key client-tenant-a-robot-1.pem client-tenant-a-robot-1.key; do
  [ -s "$tmp/pki/$f" ] || fail "make-dev-certs.sh made no $f"
done
[ "$(stat -c %a "$tmp/pki/server.key")" = 600 ] || fail "server.key is not private (0600)"
openssl verify -CAfile "$tmp/pki/ca.pem" "$tmp/pki/server.pem" >/dev/null || fail "server cert"
openssl x509 -in "$tmp/pki/server.pem" -noout -ext subjectAltName | grep -q 'DNS:localhost, IP Address:127.0.0.1' ||
  fail "server SAN"
openssl x509 -in "$tmp/pki/client-tenant-a-robot-1.pem" -noout -ext subjectAltName |
  grep -q 'URI:spiffe://tenant-a/robot-1' || fail "client SAN"
expect_refusal "make-dev-certs.sh bad client name" 2 "is not TENANT/NAME" \
  bash "$ROOT/deploy/make-dev-certs.sh" "$tmp/pki2" "no-slash"

echo "== the server refuses unsafe or incomplete transport settings"
DB=$tmp/server.db
expect_refusal "no TLS flags" 2 "--tls-cert FILE and --tls-key FILE are required" \
  "$SERVER" --db "$DB" --listen 127.0.0.1:0
expect_refusal "plaintext off loopback" 2 \
  "--insecure-plaintext is allowed only on a loopback address" \
  "$SERVER" --db "$DB" --listen 0.0.0.0:0 --insecure-plaintext
expect_refusal "plaintext on a LAN address" 2 "not '10.1.2.3'" \
  "$SERVER" --db "$DB" --listen 10.1.2.3:0 --insecure-plaintext
expect_refusal "--no-auth with TLS" 2 "--no-auth is allowed only together with --insecure-plaintext" \
  "$SERVER" --db "$DB" --listen 127.0.0.1:0 --tls-cert "$tmp/pki/server.pem" \
  --tls-key "$tmp/pki/server.key" --no-auth
expect_refusal "missing key file" 2 "--tls-key: cannot read '$tmp/nope.key'" \
  "$SERVER" --db "$DB" --listen 127.0.0.1:0 --tls-cert "$tmp/pki/server.pem" --tls-key "$tmp/nope.key"
expect_refusal "a key that is no key" 2 "holds no PEM private key" \
  "$SERVER" --db "$DB" --listen 127.0.0.1:0 --tls-cert "$tmp/pki/server.pem" \
  --tls-key "$tmp/pki/server.pem"
grep -q -- '--insecure-plaintext' <<<"$("$SERVER" --help)" || fail "--help does not list --insecure-plaintext"

echo "== tokens"
expect_refusal "tokens: unknown scope" 2 "unknown scope 'write'" \
  "$SERVER" tokens create --db "$DB" --tenant tenant-a --scope write
expect_refusal "tokens: no tenant" 2 "--tenant T is required" "$SERVER" tokens create --db "$DB" --scope read
expect_refusal "tokens: revoke unknown" 1 "no token with id 99" "$SERVER" tokens revoke --db "$DB" 99
(umask 077
 "$SERVER" tokens create --db "$DB" --tenant tenant-a --scope ingest --name robot-1 >"$tmp/robot.token"
 "$SERVER" tokens create --db "$DB" --tenant tenant-a --scope read --name viewer >"$tmp/viewer.token"
 "$SERVER" tokens create --db "$DB" --tenant tenant-b --scope read --name viewer >"$tmp/viewer-b.token") \
  2>"$tmp/tokens.err"
grep -q "^slt_[0-9a-f]\{64\}$" "$tmp/robot.token" || fail "tokens create printed no token"
"$SERVER" tokens list --db "$DB" >"$tmp/list.txt"
cat "$tmp/list.txt"
[ "$(grep -c tenant- "$tmp/list.txt")" -eq 3 ] || fail "tokens list shows $(grep -c tenant- "$tmp/list.txt") tokens"

echo "== a mutual-TLS server with tokens"
"$SERVER" --db "$DB" --listen 127.0.0.1:0 --tls-cert "$tmp/pki/server.pem" --tls-key "$tmp/pki/server.key" \
  --tls-client-ca "$tmp/pki/ca.pem" --shutdown-grace-ms 500 >"$tmp/server.out" 2>"$tmp/server.log" &
server_pid=$!
addr=""
for _ in $(seq 100); do
  addr=$(sed -n 's/^listening on //p' "$tmp/server.out")
  [ -n "$addr" ] && break
  sleep 0.1
done
[ -n "$addr" ] || fail "server did not start: $(cat "$tmp/server.log")"
grep -q "mutual TLS (client certificates required), bearer tokens required" "$tmp/server.log" ||
  fail "the server does not say how it is secured"
server=localhost:${addr##*:}
robot_tls=(--ca "$tmp/pki/ca.pem" --cert "$tmp/pki/client-tenant-a-robot-1.pem"
  --key "$tmp/pki/client-tenant-a-robot-1.key")
viewer_tls=(--ca "$tmp/pki/ca.pem" --cert "$tmp/pki/client-tenant-a-viewer.pem"
  --key "$tmp/pki/client-tenant-a-viewer.key")

echo "check: the agent streams over mutual TLS with its token file"
"$AGENT" --server "$server" --session run-a --source sim --frames 5 --spool "$tmp/spool" \
  "${robot_tls[@]}" --token-file "$tmp/robot.token" 2>"$tmp/agent.log" ||
  fail "agent over TLS: $(tail -n 3 "$tmp/agent.log")"
grep -q 'acked through 5,' "$tmp/agent.log" || fail "the agent did not get 5 frames acked"
expect_refusal "agent: a token on the command line is no flag" 2 "unknown flag --token" \
  "$AGENT" --server "$server" --session run-a --source sim --token "$(cat "$tmp/robot.token")"
expect_refusal "agent: without a token" 1 "Sessions.Create: 16 this server requires a token" \
  env -u SIGHTLINE_TOKEN "$AGENT" --server "$server" --session run-x --source sim --frames 1 \
  --spool "$tmp/spool-x" "${robot_tls[@]}"
expect_refusal "agent: a read token" 1 "does not allow creating sessions" \
  "$AGENT" --server "$server" --session run-y --source sim --frames 1 --spool "$tmp/spool-y" \
  "${robot_tls[@]}" --token-file "$tmp/viewer.token"
cat "$tmp/err.txt" >>"$tmp/agent.log"

echo "check: the CLI as a viewer"
"$SL" sessions list --server "$server" "${viewer_tls[@]}" --token-file "$tmp/viewer.token" |
  tee "$tmp/sessions.txt"
grep -q '^run-a ' "$tmp/sessions.txt" || fail "the viewer does not see run-a"
SIGHTLINE_CA=$tmp/pki/ca.pem SIGHTLINE_CERT=$tmp/pki/client-tenant-a-viewer.pem \
  SIGHTLINE_KEY=$tmp/pki/client-tenant-a-viewer.key SIGHTLINE_TOKEN=$(cat "$tmp/viewer.token") \
  "$SL" trajectory run-a --server "$server" -o "$tmp/run-a.tum" >/dev/null || fail "CLI from env"
[ "$(grep -vc '^#' "$tmp/run-a.tum")" -eq 5 ] || fail "the trajectory has not 5 poses"
expect_refusal "CLI: plaintext to a TLS server" 1 "cannot reach the server" \
  "$SL" sessions list --server "$server" --insecure-plaintext --token-file "$tmp/viewer.token"
expect_refusal "CLI: no client certificate" 1 "cannot reach the server" \
  "$SL" sessions list --server "$server" --ca "$tmp/pki/ca.pem" --token-file "$tmp/viewer.token"
expect_refusal "CLI: no token" 1 "UNAUTHENTICATED" \
  env -u SIGHTLINE_TOKEN "$SL" sessions list --server "$server" "${viewer_tls[@]}"
echo "slt_$(printf '0%.0s' $(seq 64))" >"$tmp/garbage.token"
expect_refusal "CLI: garbage token" 1 "UNAUTHENTICATED: the token is not valid" \
  "$SL" sessions list --server "$server" "${viewer_tls[@]}" --token-file "$tmp/garbage.token"
expect_refusal "CLI: tenant B's token over tenant A's certificate" 1 "PERMISSION_DENIED" \
  "$SL" sessions list --server "$server" "${viewer_tls[@]}" --token-file "$tmp/viewer-b.token"
expect_refusal "CLI: missing token file" 2 "--token-file: cannot read '$tmp/none'" \
  "$SL" sessions list --server "$server" "${viewer_tls[@]}" --token-file "$tmp/none"
expect_refusal "CLI: --cert without --key" 2 "--cert and --key go together" \
  "$SL" sessions list --server "$server" --cert "$tmp/pki/client-tenant-a-viewer.pem"

echo "check: the Python client over mutual TLS"
PYTHONPATH=$ROOT/clients/python /usr/bin/python3 - "$server" "$tmp" <<'PY'
import sys
import sightline
server, tmp = sys.argv[1:]
with sightline.Client(server, ca=f"{tmp}/pki/ca.pem", cert=f"{tmp}/pki/client-tenant-a-viewer.pem",
                      key=f"{tmp}/pki/client-tenant-a-viewer.key",
                      token_file=f"{tmp}/viewer.token") as client:
    names = [s.name for s in client.list_sessions()]
    assert names == ["run-a"], names
try:
    with sightline.Client(server, ca=f"{tmp}/pki/ca.pem",
                          cert=f"{tmp}/pki/client-tenant-a-viewer.pem",
                          key=f"{tmp}/pki/client-tenant-a-viewer.key",
                          token_file=f"{tmp}/garbage.token") as client:
        client.list_sessions()
    raise SystemExit("a garbage token was accepted")
except sightline.errors.SightlineError as e:
    assert "UNAUTHENTICATED" in str(e), e
print("python client: 1 session over mutual TLS; a garbage token refused")
PY

echo "check: revoking the viewer's token takes effect on the running server"
"$SERVER" tokens revoke --db "$DB" 2 >/dev/null
sleep 1.5
expect_refusal "CLI: revoked token" 1 "UNAUTHENTICATED: token 2 was revoked" \
  "$SL" sessions list --server "$server" "${viewer_tls[@]}" --token-file "$tmp/viewer.token"

echo "check: no token and no private key in any output or log"
kill -TERM "$server_pid" && wait "$server_pid" && server_pid=""
hits=0
for log in "$tmp"/server.log "$tmp"/agent.log "$tmp"/tokens.err "$tmp"/list.txt "$tmp"/sessions.txt; do
  for token in "$tmp"/*.token; do
    secret=$(cat "$token")
    grep -qF -- "${secret:0:16}" "$log" && { echo "  token $(basename "$token") in $log"; hits=$((hits + 1)); }
  done
  grep -q "PRIVATE KEY" "$log" && { echo "  a private key in $log"; hits=$((hits + 1)); }
done
echo "       $hits hits"
[ "$hits" -eq 0 ] || fail "secrets in the logs"
# Control: the same search finds a secret where one was written.
cp "$tmp/robot.token" "$tmp/control.log"
grep -qF -- "$(head -c 16 "$tmp/robot.token")" "$tmp/control.log" || fail "the log search is blind"
echo "PASS: security from the command line"
