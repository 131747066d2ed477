# Shared helpers of the fault scripts (docs/reliability-tests.md). Sourced, not run.
# Expects BUILD (the build directory) and ROOT (the project) set; makes $tmp and cleans it up.
set -euo pipefail
AGENT=$BUILD/robot_agent/sightline-agent
SERVER=$BUILD/server/sightline-server
CHECK=(/usr/bin/python3 "$ROOT/tests/fault/fault_check.py")
SOAK=${SIGHTLINE_SOAK:-0}
tmp=$(mktemp -d "${TMPDIR:-/tmp}/sightline-fault.XXXXXX")
declare -A PIDS=()  # name -> pid of every process a script started (only those are killed)
T0=$(date +%s.%N)

cleanup() {
  for name in "${!PIDS[@]}"; do kill -9 "${PIDS[$name]}" 2>/dev/null || true; done
  wait 2>/dev/null || true
  [ "${KEEP_TMP:-0}" = 1 ] && echo "kept $tmp" || rm -rf "$tmp"
}
trap cleanup EXIT

now() { date +%s.%N; }
elapsed() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.1f", b - a }'; }
uniform() { awk -v lo="$1" -v hi="$2" -v s="$RANDOM$RANDOM" 'BEGIN { srand(s); printf "%.3f", lo + (hi - lo) * rand() }'; }
log() { echo "[$(elapsed "$T0") s] $*"; }

fail() {
  echo "FAIL: $*" >&2
  for f in "$tmp"/*.err; do
    [ -f "$f" ] && { echo "--- $f" >&2; tail -n 15 "$f" >&2; }
  done
  exit 1
}

[ -x "$AGENT" ] || fail "no agent binary at $AGENT"
[ -x "$SERVER" ] || fail "no server binary at $SERVER"
command -v sqlite3 >/dev/null || fail "sqlite3 is needed"
# Development mode (loopback plaintext, no tokens: docs/security.md), as the integration tests,
# when the binaries have it (before the security work landed they spoke plaintext only).
SERVER_DEV=() AGENT_DEV=()
# (The help is read whole first: `--help | grep -q` under pipefail fails at random once the help
# is longer than one write, the binary then getting SIGPIPE when grep exits at the match.)
grep -q -- --insecure-plaintext <<<"$("$SERVER" --help 2>/dev/null)" && SERVER_DEV=(--insecure-plaintext --no-auth)
grep -q -- --insecure-plaintext <<<"$("$AGENT" --help 2>/dev/null)" && AGENT_DEV=(--insecure-plaintext)

# start_server NAME DB PORT [extra flags...]: starts sightline-server in the background as NAME
# (logs NAME.out / NAME.err); PORT 0 picks one. Sets PORT_<NAME> and PIDS[NAME].
start_server() {
  local name=$1 db=$2 port=$3
  shift 3
  : >"$tmp/$name.out"
  "$SERVER" "${SERVER_DEV[@]}" --listen "127.0.0.1:$port" --db "$db" "$@" </dev/null >"$tmp/$name.out" \
    2>>"$tmp/$name.err" &
  PIDS[$name]=$!
  local i
  for i in $(seq 300); do
    if grep -q '^listening on ' "$tmp/$name.out"; then
      printf -v "PORT_$name" '%s' "$(sed -n 's/^listening on .*:\([0-9]*\)$/\1/p' "$tmp/$name.out")"
      return 0
    fi
    kill -0 "${PIDS[$name]}" 2>/dev/null || fail "server $name exited at start"
    sleep 0.1
  done
  fail "server $name did not listen within 30 s"
}

# start_agent NAME PORT SESSION [extra flags...]: sightline-agent in the background, its own
# spool and ack ledger (NAME.ledger); logs NAME.err.
start_agent() {
  local name=$1 port=$2 session=$3
  shift 3
  "$AGENT" "${AGENT_DEV[@]}" --server "127.0.0.1:$port" --session "$session" --spool "$tmp/spool-$name" \
    --ack-ledger "$tmp/$name.ledger" "$@" </dev/null >>"$tmp/$name.out" 2>>"$tmp/$name.err" &
  PIDS[$name]=$!
}

# wait_pid NAME TIMEOUT_S: waits for PIDS[NAME] to exit; sets RC. Kills it (RC=124) on timeout.
wait_pid() {
  local name=$1 timeout=$2 pid=${PIDS[$1]} start
  start=$(now)
  while kill -0 "$pid" 2>/dev/null; do
    if awk -v a="$start" -v b="$(now)" -v t="$timeout" 'BEGIN { exit !(b - a > t) }'; then
      kill -9 "$pid" 2>/dev/null || true
      wait "$pid" 2>/dev/null || true
      unset "PIDS[$name]"
      RC=124
      return 0
    fi
    sleep 0.1
  done
  RC=0
  wait "$pid" 2>/dev/null || RC=$?
  unset "PIDS[$name]"
}

alive() { [ -n "${PIDS[$1]:-}" ] && kill -0 "${PIDS[$1]}" 2>/dev/null; }
