#!/usr/bin/env bash
# The deployment files: systemd-analyze verify passes both units (the agent's template as
# sightline-agent@robot1.service) without a warning about them; sightline-server starts from the
# example config and stops cleanly on SIGTERM; the agent unit's ExecStart, expanded with the
# example EnvironmentFile, is a command line the agent accepts and runs to the end.
# Usage: bash test_systemd_units.sh <path-to-sightline> <project-root>
set -euo pipefail
SL=$1
ROOT=$2
BUILD=$(cd "$(dirname "$SL")/../.." && pwd)
SERVER=$BUILD/server/sightline-server
AGENT=$BUILD/robot_agent/sightline-agent
UNITS=$ROOT/deploy/systemd
CONFIG=$ROOT/deploy/config
tmp=$(mktemp -d)
server_pid=""
cleanup() {
  if [ -n "$server_pid" ]; then kill "$server_pid" 2>/dev/null || true; fi
  rm -rf "$tmp"
}
trap cleanup EXIT

fail() { echo "FAIL: $*" >&2; exit 1; }

command -v systemd-analyze >/dev/null ||
  fail "systemd-analyze not found: install Debian's systemd package (apt-get install systemd)"
for f in "$SERVER" "$AGENT"; do [ -x "$f" ] || fail "$f is not built"; done
for f in "$UNITS/sightline-server.service" "$UNITS/sightline-agent@.service" \
  "$CONFIG/sightline-server.conf" "$CONFIG/sightline-agent@.env"; do
  [ -f "$f" ] || fail "missing $f"
done

echo "== systemd-analyze verify (ExecStart pointed at the built binaries)"
mkdir "$tmp/units"
sed "s#/usr/local/bin/sightline-server#$SERVER#g" "$UNITS/sightline-server.service" \
  >"$tmp/units/sightline-server.service"
sed "s#/usr/local/bin/sightline-agent#$AGENT#g" "$UNITS/sightline-agent@.service" \
  >"$tmp/units/sightline-agent@.service"
for unit in sightline-server.service sightline-agent@.service; do
  grep -q "^ExecStart=$BUILD/" "$tmp/units/$unit" || fail "$unit: ExecStart not rewritten"
done
rc=0
(cd "$tmp/units" && systemd-analyze verify "$tmp/units/sightline-server.service" \
  "$tmp/units/sightline-agent@robot1.service") >"$tmp/verify.out" 2>&1 || rc=$?
# The host's own units may draw warnings too: only lines about ours count.
grep -E 'sightline-(server|agent@)' "$tmp/verify.out" >"$tmp/ours.out" || true
echo "       exit $rc, $(wc -l <"$tmp/verify.out") lines, $(wc -l <"$tmp/ours.out") about our units"
if [ -s "$tmp/ours.out" ]; then
  cat "$tmp/ours.out" >&2
  fail "systemd-analyze verify complained about our units"
fi
[ "$rc" -eq 0 ] || { cat "$tmp/verify.out" >&2; fail "systemd-analyze verify exited $rc"; }

echo "check: the units keep the settings the deployment relies on"
server_unit=$UNITS/sightline-server.service
agent_unit=$UNITS/sightline-agent@.service
for setting in 'Restart=on-failure' 'StateDirectory=sightline' 'KillSignal=SIGTERM' \
  'NoNewPrivileges=yes' 'ProtectSystem=strict' 'ProtectHome=yes' 'PrivateTmp=yes' \
  'ExecStart=/usr/local/bin/sightline-server --config /etc/sightline/sightline-server.conf --tls-key ${CREDENTIALS_DIRECTORY}/server.key' \
  'LoadCredential=server.key:/etc/sightline/tls/server.key'; do
  grep -qx "$setting" "$server_unit" || fail "sightline-server.service lacks '$setting'"
done
for setting in 'Restart=on-failure' 'StateDirectory=sightline-agent/%i' 'KillSignal=SIGTERM' \
  'NoNewPrivileges=yes' 'ProtectSystem=strict' 'ProtectHome=yes' 'PrivateTmp=yes' \
  'DeviceAllow=char-usb_device rw' 'SupplementaryGroups=plugdev' \
  'RestrictAddressFamilies=AF_UNIX AF_INET AF_INET6 AF_NETLINK'; do
  grep -qx "$setting" "$agent_unit" || fail "sightline-agent@.service lacks '$setting'"
done
# TimeoutStopSec must outlast the server's shutdown grace (the config's shutdown-grace-ms).
stop_s=$(sed -n 's/^TimeoutStopSec=\([0-9]*\)s\{0,1\}$/\1/p' "$server_unit")
grace_ms=$(sed -n 's/^shutdown-grace-ms *= *\([0-9]*\).*/\1/p' "$CONFIG/sightline-server.conf")
echo "       TimeoutStopSec ${stop_s:-?} s, shutdown-grace-ms ${grace_ms:-?}"
[ -n "$stop_s" ] && [ -n "$grace_ms" ] && [ $((stop_s * 1000)) -gt "$grace_ms" ] ||
  fail "TimeoutStopSec (${stop_s:-unset} s) must exceed shutdown-grace-ms (${grace_ms:-unset})"

echo "== sightline-server --config (the example config, db in a temporary folder)"
# With the deployment's TLS: certificates from deploy/make-dev-certs.sh where the units expect
# them (here $tmp/creds, the credentials directory), and a token made by `tokens create`.
bash "$ROOT/deploy/make-dev-certs.sh" "$tmp/pki" default/robot1 >/dev/null
mkdir "$tmp/creds"
cp "$tmp/pki/ca.pem" "$tmp/creds/ca.pem"
cp "$tmp/pki/client-default-robot1.pem" "$tmp/creds/client.pem"
cp "$tmp/pki/client-default-robot1.key" "$tmp/creds/client.key"
cp "$tmp/pki/server.key" "$tmp/creds/server.key"
sed -e "s#^db *=.*#db = $tmp/server.db#" -e "s#/etc/sightline/tls/#$tmp/pki/#" \
  "$CONFIG/sightline-server.conf" >"$tmp/server.conf"
grep -q "^db = $tmp/server.db\$" "$tmp/server.conf" || fail "the example config has no db line"
grep -q "^tls-cert = $tmp/pki/server.pem\$" "$tmp/server.conf" || fail "no tls-cert line"
"$SERVER" tokens create --db "$tmp/server.db" --tenant default --scope ingest --name robot1 \
  >"$tmp/creds/token" 2>/dev/null || fail "tokens create"
"$SERVER" --config "$tmp/server.conf" --listen 127.0.0.1:0 --tls-key "$tmp/creds/server.key" \
  >"$tmp/server.out" 2>"$tmp/server.err" &
server_pid=$!
line=""
for _ in $(seq 200); do  # up to 20 s
  line=$(grep -m1 '^listening on ' "$tmp/server.out" || true)
  [ -z "$line" ] && kill -0 "$server_pid" 2>/dev/null || break
  sleep 0.1
done
case "$line" in
  "listening on 127.0.0.1:"*) addr=${line#listening on } ;;
  *)
    cat "$tmp/server.err" >&2
    fail "no 'listening on 127.0.0.1:PORT' line from sightline-server (got '$line')"
    ;;
esac
echo "       $line"

echo "== the agent unit's ExecStart, expanded as systemd would with the example EnvironmentFile"
# Environment= defaults, then the EnvironmentFile (which overrides them), then specifiers,
# "${VAR}" as one argument and "$VAR" split at whitespace (systemd.service, "Command lines").
# The test points the server at ours, the spool at a temporary folder, and caps the run.
sed -e "s#^SIGHTLINE_SERVER=.*#SIGHTLINE_SERVER=localhost:${addr##*:}#" -e 's#^SIGHTLINE_RATE=.*#SIGHTLINE_RATE=max#' \
  -e 's#^SIGHTLINE_FRAMES=.*#SIGHTLINE_FRAMES=--frames=5#' "$CONFIG/sightline-agent@.env" \
  >"$tmp/agent.env"
CREDENTIALS_DIRECTORY=$tmp/creds /usr/bin/python3 - "$tmp/units/sightline-agent@.service" "$tmp/agent.env" robot1 \
  >"$tmp/agent.args" <<'PY' || fail "cannot expand the agent unit's ExecStart"
import os, re, sys
unit, env_file, instance = sys.argv[1:]
env, exec_start = {"CREDENTIALS_DIRECTORY": os.environ["CREDENTIALS_DIRECTORY"]}, None
for line in open(unit):
    line = line.strip()
    if line.startswith("Environment="):
        key, _, value = line[len("Environment="):].partition("=")
        env[key] = value
    elif line.startswith("ExecStart="):
        exec_start = line[len("ExecStart="):]
for line in open(env_file):
    line = line.strip()
    if line and not line.startswith("#"):
        key, _, value = line.partition("=")
        env[key] = value
assert exec_start, "no ExecStart"
args = []
for word in exec_start.replace("%i", instance).split():
    braced = re.fullmatch(r"\$\{(\w+)\}", word)
    bare = re.fullmatch(r"\$(\w+)", word)
    if braced:
        args.append(env.get(braced.group(1), ""))
    elif bare:
        args.extend(env.get(bare.group(1), "").split())
    else:
        word = re.sub(r"\$\{(\w+)\}", lambda m: env.get(m.group(1), ""), word)
        assert "$" not in word, "unexpanded " + word
        args.append(word)
sys.stdout.write("\0".join(args))
PY
mapfile -d '' agent_args <"$tmp/agent.args"
echo "       ${agent_args[*]}"
[ "${agent_args[0]}" = "$AGENT" ] || fail "ExecStart does not run $AGENT"
spool_arg=""
for ((i = 1; i < ${#agent_args[@]}; ++i)); do
  if [ "${agent_args[i - 1]}" = "--spool" ]; then
    spool_arg=${agent_args[i]}
    agent_args[i]=$tmp/spool
  fi
done
[ "$spool_arg" = /var/lib/sightline-agent/robot1 ] ||
  fail "the agent's spool is '$spool_arg', expected /var/lib/sightline-agent/robot1"
rc=0
timeout 60 "${agent_args[@]}" 2>"$tmp/agent.err" || rc=$?
tail -n 1 "$tmp/agent.err"
[ "$rc" -eq 0 ] || { cat "$tmp/agent.err" >&2; fail "the agent exited $rc"; }
grep -q 'acked through 5,' "$tmp/agent.err" || fail "the agent did not get its 5 frames acked"

echo "check: SIGTERM stops the server with exit 0"
kill -TERM "$server_pid"
rc=0
wait "$server_pid" || rc=$?
server_pid=""
echo "       exit $rc: $(tail -n 1 "$tmp/server.err")"
[ "$rc" -eq 0 ] || { cat "$tmp/server.err" >&2; fail "sightline-server exited $rc on SIGTERM"; }
grep -q 'stopped cleanly' "$tmp/server.err" || fail "the server did not report a clean stop"

echo "PASS: systemd units"
