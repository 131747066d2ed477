#!/usr/bin/env python3
"""Checks of the fault tests (docs/reliability-tests.md), read straight from the server's SQLite
file and the agents' ack ledgers. Each command prints one line per finding and a summary, and
exits 1 when a check fails.

  stored DB --sessions A,B --frames N [--ledger FILE]...   exactly once + acked subset of stored
  poses DB REF_DB --ref-session R --sessions A,B           poses equal the reference run's
"""
import argparse
import sqlite3
import sys


def connect(path):
    db = sqlite3.connect("file:%s?mode=ro" % path, uri=True)
    return db


def cmd_stored(a):
    db = connect(a.db)
    problems = []
    integrity = db.execute("PRAGMA integrity_check").fetchone()[0]
    if integrity != "ok":
        problems.append("integrity_check: %s" % integrity)
    acked = {}
    for path in a.ledger:
        with open(path) as f:
            for line in f:
                session, epoch, seq = line.split()
                acked.setdefault(session, set()).add((int(epoch), int(seq)))
    total_acked = total_found = 0
    for name in a.sessions.split(","):
        row = db.execute("SELECT id FROM sessions WHERE name = ?", (name,)).fetchone()
        if not row:
            problems.append("session %s: not stored" % name)
            continue
        sid = row[0]
        rows = db.execute("SELECT epoch, seq FROM frames WHERE session_id = ? AND "
                          "status = 'registered'", (sid,)).fetchall()
        keys = set(rows)
        poses = db.execute("SELECT COUNT(*), COUNT(DISTINCT frame_id) FROM poses "
                           "WHERE session_id = ?", (sid,)).fetchone()
        gaps = db.execute("SELECT COUNT(*) FROM gaps WHERE session_id = ?", (sid,)).fetchone()[0]
        rejected = db.execute("SELECT COUNT(*) FROM frames WHERE session_id = ? AND "
                              "status = 'rejected'", (sid,)).fetchone()[0]
        seqs = sorted(s for _, s in keys)
        epochs = {e for e, _ in keys}
        mine = acked.get(name, set())
        missing = mine - keys
        total_acked += len(mine)
        total_found += len(mine & keys)
        print("session %s: %d frames stored (%d distinct keys, epochs %d), %d poses, %d gaps, "
              "%d rejected, %d acked in the ledger, %d of them missing"
              % (name, len(rows), len(keys), len(epochs), poses[0], gaps, rejected, len(mine),
                 len(missing)))
        if len(rows) != len(keys):
            problems.append("session %s: %d rows for %d keys (duplicates)"
                            % (name, len(rows), len(keys)))
        if seqs != list(range(1, a.frames + 1)) or len(epochs) != 1:
            problems.append("session %s: stored seqs are not exactly 1..%d of one epoch "
                            "(%d stored, min %s, max %s, epochs %d)"
                            % (name, a.frames, len(seqs), seqs[0] if seqs else "-",
                               seqs[-1] if seqs else "-", len(epochs)))
        if poses[0] != len(rows) or poses[1] != len(rows):
            problems.append("session %s: %d poses for %d frames" % (name, poses[0], len(rows)))
        if gaps:
            problems.append("session %s: %d gap records" % (name, gaps))
        if rejected:
            problems.append("session %s: %d rejected frames" % (name, rejected))
        if a.ledger and not mine:
            problems.append("session %s: the ledger holds no ack at all" % name)
        if missing:
            problems.append("session %s: %d acknowledged frames are not stored (e.g. %s)"
                            % (name, len(missing), sorted(missing)[:3]))
    print("summary: %d acknowledged frames in the ledgers, %d of them found stored; integrity %s"
          % (total_acked, total_found, integrity))
    return report(problems)


def cmd_poses(a):
    db = connect(a.db)
    db.execute("ATTACH DATABASE ? AS ref", ("file:%s?mode=ro" % a.ref_db,))
    problems = []
    cols = ["tx", "ty", "tz", "qw", "qx", "qy", "qz"]
    ref = db.execute("SELECT p.seq, %s FROM ref.poses p JOIN ref.sessions s ON s.id = p.session_id "
                     "WHERE s.name = ? AND p.seq <= ? ORDER BY p.seq"
                     % ", ".join("p." + c for c in cols), (a.ref_session, a.frames)).fetchall()
    ref_by_seq = {r[0]: r[1:] for r in ref}
    for name in a.sessions.split(","):
        got = db.execute("SELECT p.seq, %s FROM poses p JOIN sessions s ON s.id = p.session_id "
                         "WHERE s.name = ? ORDER BY p.seq" % ", ".join("p." + c for c in cols),
                         (name,)).fetchall()
        differing, max_diff = 0, 0.0
        for row in got:
            r = ref_by_seq.get(row[0])
            if r is None:
                differing += 1
                continue
            d = max(abs(x - y) for x, y in zip(row[1:], r))
            max_diff = max(max_diff, d)
            differing += 1 if tuple(row[1:]) != tuple(r) else 0
        print("session %s: %d poses against %d of the reference; %d differ (max |diff| %.3g)"
              % (name, len(got), len(ref), differing, max_diff))
        if len(got) != len(ref):
            problems.append("session %s: %d poses, the reference has %d" % (name, len(got), len(ref)))
        if differing:
            problems.append("session %s: %d poses differ from the uninterrupted run (max %.3g)"
                            % (name, differing, max_diff))
    return report(problems)


def report(problems):
    for p in problems:
        print("CHECK FAILED: " + p)
    print("checks: %s" % ("FAILED (%d)" % len(problems) if problems else "passed"))
    return 1 if problems else 0


def main():
    p = argparse.ArgumentParser()
    sub = p.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("stored")
    s.add_argument("db")
    s.add_argument("--sessions", required=True)
    s.add_argument("--frames", type=int, required=True)
    s.add_argument("--ledger", action="append", default=[])
    q = sub.add_parser("poses")
    q.add_argument("db")
    q.add_argument("ref_db")
    q.add_argument("--ref-session", required=True)
    q.add_argument("--sessions", required=True)
    q.add_argument("--frames", type=int, default=1 << 62, help="compare seqs 1..N only")
    a = p.parse_args()
    return cmd_stored(a) if a.cmd == "stored" else cmd_poses(a)


if __name__ == "__main__":
    sys.exit(main())
