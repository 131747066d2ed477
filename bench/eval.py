#!/usr/bin/python3
"""The evaluation suite (`./dev eval`): the default tracker and the paper's on every sequence the
project has, one table, and docs/results.md + docs/results.json generated from it.

Sequences: the real ones in ../shared/data (7-Scenes redkitchen 0-299, TUM fr1/desk, ICL-NUIM
office kt0; each skipped with a note when absent), each also at every 2nd frame (twice the motion
per frame), and simulated ones written by `sightline
simulate` (the DP200 robot run, sideways steps and a corridor at 64x64; a Kinect-class camera's
robot run at 640x480). Each run is single-threaded (`--threads 1`) and pinned to CPU 0 where
taskset exists. Per run: frames, lost, ATE, RPE per 1 s, and each frame's registration time
(median, mean, p95, max: a median alone hides recovery spikes). ATE is also recomputed by the
reference evaluator (../shared/tools/evaluate_traj.py) and a disagreement above 1 % fails the run.

With --compare FILE (a results.json of an earlier run, by default the committed docs/results.json)
it prints each sequence's change and says whether the suite passes the rule a new default must
pass: no sequence worse by more than its noise (5 %, and at least 0.05 cm ATE) and the suite's
mean ATE better.

  bench/eval.py BUILD_DIR [--out-md docs/results.md] [--out-json docs/results.json]
                [--compare FILE | --no-compare] [--only NAME,...] [--methods default,paper]
                [--track-args "ARGS"]
"""
import argparse
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHARED = os.path.join(os.path.dirname(ROOT), "shared")
NOISE_RATIO = 0.05  # a sequence got worse only beyond this share of its ATE ...
NOISE_FLOOR_M = 0.0005  # ... and beyond 0.05 cm


def real_sequences():
    data = os.path.join(SHARED, "data")
    # name, folder, --sensor value (None: the folder's sensor.json)
    return [
        ("7scenes-redkitchen-300", os.path.join(data, "7scenes-redkitchen-300"), "7scenes"),
        ("tum-fr1-desk", os.path.join(data, "tum-fr1-desk"), None),
        ("icl-office-kt0", os.path.join(data, "icl-office-kt0"), None),
    ]


# name, simulate arguments
SIMULATED = [
    ("sim-dp200-robot-run", ["--scene", "room", "--trajectory", "robot-run"]),
    ("sim-dp200-sideways", ["--scene", "room", "--trajectory", "lateral", "--seed", "3"]),
    ("sim-dp200-corridor", ["--scene", "corridor", "--trajectory", "forward", "--seed", "3"]),
    ("sim-kinect-robot-run", ["--sensor", "kinect", "--scene", "room", "--trajectory", "robot-run"]),
]


def every_nth(name, folder, sensor, n, work):
    """`folder`'s frames, every n-th (n times the motion per frame): an index folder naming the
    shared PNGs by absolute path, with the same ground truth and camera files."""
    out = os.path.join(work, f"{name}-every-{n}")
    os.makedirs(out, exist_ok=True)
    k = 0
    with open(os.path.join(folder, "depth.txt")) as src, open(os.path.join(out, "depth.txt"), "w") as dst:
        for line in src:
            if line.startswith("#") or not line.strip():
                continue
            if k % n == 0:
                stamp, path = line.split()[:2]
                dst.write(f"{stamp} {os.path.join(folder, path)}\n")
            k += 1
    for extra in ("groundtruth.txt", "sensor.json", "camera-intrinsics.txt"):
        if os.path.exists(os.path.join(folder, extra)):
            shutil.copy(os.path.join(folder, extra), out)
    return (f"{name}-every-{n}", out, sensor)


def quantile(values, q):
    """Nearest rank, as `sightline track --stats-json` computes its own."""
    if not values:
        return float("nan")
    s = sorted(values)
    return s[min(len(s) - 1, int(q * (len(s) - 1) + 0.5))]


def reference_ate(groundtruth, estimate):
    tool = os.path.join(SHARED, "tools", "evaluate_traj.py")
    if not os.path.exists(tool):
        return None
    out = subprocess.run(["/usr/bin/python3", tool, groundtruth, estimate, "--json"],
                         capture_output=True, text=True, check=True).stdout
    return json.loads(out)["ate_rmse_m"]


def run_one(sl, pin, name, folder, sensor, method, extra, work):
    out = os.path.join(work, f"{name}.{method}.tum")
    stats = out + ".json"
    cmd = pin + [sl, "track", folder, "--method", method, "--threads", "1", "-o", out,
                 "--stats-json", stats] + (["--sensor", sensor] if sensor else []) + extra
    started = time.monotonic()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall_s = time.monotonic() - started
    if proc.returncode != 0:
        raise SystemExit(f"eval: {name} ({method}) failed:\n  {' '.join(cmd)}\n{proc.stderr}")
    s = json.load(open(stats))
    ms = [f["ms"] for f in s["per_frame"]]
    row = {
        "sequence": name, "method": method, "frames": s["frames"], "lost": s["lost"],
        "untracked": s["frames"] - s["tracked"],
        "ate_m": s.get("ate_rmse_m"), "rpe_m_per_s": s.get("rpe_trans_rmse_m_per_s"),
        "ms_median": quantile(ms, 0.5), "ms_mean": sum(ms) / len(ms) if ms else float("nan"),
        "ms_p95": quantile(ms, 0.95), "ms_max": max(ms) if ms else float("nan"),
        "wall_s": wall_s,
    }
    gt = os.path.join(folder, "groundtruth.txt")
    if row["ate_m"] is not None and os.path.exists(gt):
        ref = reference_ate(gt, out)
        if ref is not None and abs(ref - row["ate_m"]) > 0.01 * max(ref, 1e-6):
            raise SystemExit(f"eval: {name} ({method}): ATE {row['ate_m']:.6f} m disagrees with "
                             f"the reference evaluator's {ref:.6f} m")
    return row


def cm(v):
    return "—" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{100 * v:.2f}"


def table(rows):
    lines = ["| sequence | method | frames | lost | untracked | ATE cm | RPE cm/s | "
             "ms median / mean / p95 / max |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(
            f"| {r['sequence']} | {r['method']} | {r['frames']} | {r['lost']} | {r['untracked']} | "
            f"{cm(r['ate_m'])} | {cm(r['rpe_m_per_s'])} | {r['ms_median']:.1f} / {r['ms_mean']:.1f}"
            f" / {r['ms_p95']:.1f} / {r['ms_max']:.1f} |")
    return "\n".join(lines)


def summary(rows, method):
    """Mean, median, p95 and max of ATE over the sequences (cm) for `method`."""
    ates = [r["ate_m"] for r in rows if r["method"] == method and r["ate_m"] is not None]
    if not ates:
        return ""
    return (f"{method}: ATE over {len(ates)} sequences: mean {cm(sum(ates) / len(ates))}, median "
            f"{cm(quantile(ates, 0.5))}, p95 {cm(quantile(ates, 0.95))}, max {cm(max(ates))} cm; "
            f"lost frames {sum(r['lost'] for r in rows if r['method'] == method)}")


def compare(rows, previous):
    """Lines saying how `rows` differ from `previous` and whether the rule for a default holds."""
    before = {(r["sequence"], r["method"]): r for r in previous["rows"]}
    lines, worse, gains = [], [], []
    for r in rows:
        b = before.get((r["sequence"], r["method"]))
        if not b or r["ate_m"] is None or b["ate_m"] is None:
            continue
        delta = r["ate_m"] - b["ate_m"]
        lines.append(f"  {r['sequence']:24} {r['method']:8} ATE {cm(b['ate_m'])} -> {cm(r['ate_m'])} "
                     f"cm, lost {b['lost']} -> {r['lost']}")
        if r["method"] != "default":
            continue
        gains.append(delta)
        if delta > max(NOISE_RATIO * b["ate_m"], NOISE_FLOOR_M) or r["lost"] > b["lost"]:
            worse.append(r["sequence"])
    verdict = ("rule holds: no sequence worse beyond its noise, suite mean ATE better"
               if gains and not worse and sum(gains) < 0 else
               "rule fails: " + (f"worse on {', '.join(worse)}" if worse else
                                 "the suite's mean ATE is not better"))
    return lines + [verdict]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("build")
    ap.add_argument("--out-md")
    ap.add_argument("--out-json")
    ap.add_argument("--compare", default=os.path.join(ROOT, "docs", "results.json"))
    ap.add_argument("--no-compare", action="store_true")
    ap.add_argument("--only", help="comma-separated sequence names")
    ap.add_argument("--methods", default="default,paper")
    ap.add_argument("--track-args", default="", help="extra `sightline track` flags, e.g. for an experiment")
    args = ap.parse_args()
    sl = os.path.join(args.build, "clients", "cli", "sightline")
    if not os.access(sl, os.X_OK):
        raise SystemExit(f"eval: {sl} not built (./dev build)")
    pin = ["taskset", "-c", "0"] if shutil.which("taskset") else []
    only = set(args.only.split(",")) if args.only else None
    extra = args.track_args.split()
    work = tempfile.mkdtemp(prefix="sightline-eval-")
    sequences = []
    try:
        for name, folder, sensor in real_sequences():
            if only and name not in only and f"{name}-every-2" not in only:
                continue
            if not os.path.isdir(folder):
                print(f"eval: {folder} absent: {name} skipped", file=sys.stderr)
                continue
            sequences.append((name, folder, sensor))
        # Faster motion on the same real frames: every 2nd (15 Hz), a second sequence each.
        for name, folder, sensor in list(sequences):
            if not only or f"{name}-every-2" in only:
                sequences.append(every_nth(name, folder, sensor, 2, work))
        if only:
            sequences = [q for q in sequences if q[0] in only]
        for name, sim_args in SIMULATED:
            if only and name not in only:
                continue
            folder = os.path.join(work, name)
            subprocess.run([sl, "simulate", folder] + sim_args, check=True, capture_output=True)
            sequences.append((name, folder, None))
        rows = []
        for name, folder, sensor in sequences:
            for method in args.methods.split(","):
                row = run_one(sl, pin, name, folder, sensor, method, extra, work)
                print(f"eval: {name} {method}: {row['frames']} frames, {row['lost']} lost, ATE "
                      f"{cm(row['ate_m'])} cm, {row['ms_mean']:.1f} ms/frame mean "
                      f"({row['wall_s']:.0f} s)", file=sys.stderr, flush=True)
                rows.append(row)
    finally:
        shutil.rmtree(work, ignore_errors=True)

    commit = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"],
                            capture_output=True, text=True).stdout.strip() or "unknown"
    dirty = subprocess.run(["git", "-C", ROOT, "status", "--porcelain", "--untracked-files=no"],
                           capture_output=True, text=True).stdout.strip()
    cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")),
               platform.processor())
    machine = f"{os.cpu_count()} CPUs, {cpu}, {platform.system()} {platform.release()}"
    print(table(rows))
    for method in args.methods.split(","):
        print(summary(rows, method))
    if not args.no_compare and os.path.exists(args.compare):
        print(f"compared with {args.compare}:")
        print("\n".join(compare(rows, json.load(open(args.compare)))))
    if args.out_json:
        with open(args.out_json, "w") as f:
            json.dump({"commit": commit + ("+changes" if dirty else ""), "machine": machine,
                       "track_args": args.track_args, "rows": rows}, f, indent=1)
            f.write("\n")
    if args.out_md:
        with open(args.out_md, "w") as f:
            f.write("# Results\n\n")
            f.write("Generated by `./dev eval` (bench/eval.py); do not edit by hand. History and "
                    "experiments are in docs/benchmarks.md.\n\n")
            f.write(f"Commit {commit}{' with uncommitted changes' if dirty else ''}, {machine}; "
                    "one core (`--threads 1`, pinned), default flags"
                    f"{' plus ' + repr(args.track_args) if args.track_args else ''}.\n\n")
            f.write("Per frame: registration time (correction, filter, preparation and alignment; "
                    "loading excluded). *lost*: frames whose first alignment failed the health "
                    "check (each is re-aligned or re-anchored); *untracked*: frames left at the "
                    "motion prior's pose. ATE: RMSE after a rigid alignment (TUM protocol); RPE: "
                    "translation RMSE over 1 s.\n\n")
            f.write(table(rows) + "\n\n")
            for method in args.methods.split(","):
                f.write(summary(rows, method) + "\n\n")


if __name__ == "__main__":
    main()
