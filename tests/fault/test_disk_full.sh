#!/usr/bin/env bash
# Disk full (reliability plan B5): the server's database lives on a small tmpfs in a mount
# namespace of its own (unshare -m; as root). A filler file takes most of it; two agents ingest
# until SQLite reports the disk full. Checks while full: the server logs the failed commit, the
# agents are told (UNAVAILABLE) and retry with their frames kept, the server stays up, nothing
# is acknowledged that is not stored. Then the filler is deleted: ingest resumes and finishes,
# every seq 1..N is stored exactly once, every acknowledged frame is stored, integrity ok.
# Needs `unshare -m` and `mount -t tmpfs` (root; a container without CAP_SYS_ADMIN refuses them,
# and then this test is skipped, exit 77, saying so).
# Usage: bash test_disk_full.sh <build-dir> <project-root>
BUILD=$(cd "$1" && pwd)
ROOT=$(cd "$2" && pwd)
source "$ROOT/tests/fault/lib.sh"

# Two sessions of 200 frames store ~22 MB each (frames, keyframe meshes, the fused surface), so
# the disk holds both once the filler goes; 8 MiB free at the start fills within a second.
FRAMES=200 DISK_MB=64 FILLER_MB=56
mkdir -p "$tmp/disk"
skip() {
  echo "SKIP: $*"
  exit 77
}
unshare -m true 2>"$tmp/unshare.err" ||
  skip "unshare -m refused ($(cat "$tmp/unshare.err")): this test needs a mount namespace (root)"

# Inside the namespace: mount, fill, run the server, free the space on request, and at the end
# check and copy the database out (the tmpfs is invisible outside).
cat >"$tmp/inside.sh" <<INSIDE
set -e
mount -t tmpfs -o size=${DISK_MB}m tmpfs "$tmp/disk" 2>"$tmp/mount.err" || { echo refused >"$tmp/mount.status"; exit 0; }
echo ok >"$tmp/mount.status"
dd if=/dev/zero of="$tmp/disk/filler" bs=1M count=$FILLER_MB 2>/dev/null
"$SERVER" ${SERVER_DEV[*]} --listen 127.0.0.1:0 --db "$tmp/disk/s.db" \
  --shutdown-grace-ms 1000 </dev/null >"$tmp/srv.out" 2>"$tmp/srv.err" &
echo \$! >"$tmp/srv.pid"
while [ ! -e "$tmp/free" ]; do sleep 0.1; done
ls -la "$tmp/disk" >"$tmp/disk-before-free.txt"
rm -f "$tmp/disk/filler"
touch "$tmp/freed"
sleep 3
df -k "$tmp/disk" >"$tmp/disk-after-free.txt"; ls -la "$tmp/disk" >>"$tmp/disk-after-free.txt"
wait \$! && echo 0 >"$tmp/srv.rc" || echo \$? >"$tmp/srv.rc"
sqlite3 "$tmp/disk/s.db" "PRAGMA integrity_check" >"$tmp/integrity.txt" 2>&1 || true
sqlite3 "$tmp/disk/s.db" ".backup '$tmp/copy.db'"
INSIDE
unshare -m bash "$tmp/inside.sh" &
PIDS[ns]=$!
for _ in $(seq 100); do [ -s "$tmp/mount.status" ] && break; sleep 0.1; done
[ "$(cat "$tmp/mount.status" 2>/dev/null)" = ok ] ||
  skip "mount -t tmpfs refused in the namespace ($(cat "$tmp/mount.err" 2>/dev/null))"
for _ in $(seq 300); do grep -q '^listening on ' "$tmp/srv.out" 2>/dev/null && break; sleep 0.1; done
PORT=$(sed -n 's/^listening on .*:\([0-9]*\)$/\1/p' "$tmp/srv.out")
[ -n "$PORT" ] || fail "the server did not start on the tmpfs"
PIDS[srv]=$(cat "$tmp/srv.pid")
log "server on a ${DISK_MB} MiB tmpfs with a ${FILLER_MB} MiB filler, port $PORT"

start_agent a1 "$PORT" full1 --source sim-loop --frames $FRAMES
start_agent a2 "$PORT" full2 --source sim-loop --frames $FRAMES
t_start=$(now)
for _ in $(seq 1200); do
  grep -q 'commit failed' "$tmp/srv.err" && break
  alive a1 || alive a2 || break
  sleep 0.1
done
grep -q 'commit failed' "$tmp/srv.err" || fail "the disk never filled up (the agents finished first)"
log "disk full after $(elapsed "$t_start") s: $(grep -m1 'commit failed' "$tmp/srv.err")"
acked_at_full=$(cat "$tmp"/a*.ledger | wc -l)
sleep 4  # the agents retry against the full disk
acked_later=$(cat "$tmp"/a*.ledger | wc -l)
kill -0 "${PIDS[srv]}" 2>/dev/null || fail "the server died on a full disk"
failures=$(grep -c 'commit failed' "$tmp/srv.err" || true)
told=$(grep -h 'retrying' "$tmp"/a*.err | grep -c ' 14 \| 8 ' || true)
log "while full: $failures failed commits logged, $told agent retries after UNAVAILABLE/RESOURCE_EXHAUSTED, acks $acked_at_full -> $acked_later"
[ "$told" -gt 0 ] || fail "the agents were not told UNAVAILABLE or RESOURCE_EXHAUSTED"
alive a1 && alive a2 || fail "an agent ended while the disk was full"

log "freeing ${FILLER_MB} MiB"
touch "$tmp/free"
t_free=$(now)
for _ in $(seq 50); do [ -e "$tmp/freed" ] && break; sleep 0.1; done
wait_pid a1 120
[ "$RC" = 0 ] || fail "agent a1 exit $RC after space returned"
wait_pid a2 120
[ "$RC" = 0 ] || fail "agent a2 exit $RC after space returned"
log "ingest finished $(elapsed "$t_free") s after the space returned"
kill -TERM "${PIDS[srv]}"
wait_pid ns 60
[ "$(cat "$tmp/srv.rc")" = 0 ] || fail "the server exited $(cat "$tmp/srv.rc") at SIGTERM"
[ "$(cat "$tmp/integrity.txt")" = ok ] || fail "integrity_check on the tmpfs: $(cat "$tmp/integrity.txt")"
"${CHECK[@]}" stored "$tmp/copy.db" --sessions full1,full2 --frames $FRAMES \
  --ledger "$tmp/a1.ledger" --ledger "$tmp/a2.ledger" || fail "stored frames after the disk-full episode"
log "PASS ($(elapsed "$T0") s)"
