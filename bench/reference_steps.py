#!/usr/bin/python3
"""Where a reference trajectory jumps, and the ATE on either side of each jump.

A reference produced by another tracker (7-Scenes' poses come from KinectFusion-style dense
tracking) can jump between two frames by more than any hand-held or wheeled motion does. A smooth
estimate then cannot match both sides at once: the rigid alignment of the ATE splits the
difference over the whole run. This lists the reference's steps larger than --factor times its
median step (and at least --min-jump-m), shows each estimate's step there, and prints each
estimate's ATE over the whole run and over each stretch between jumps (each aligned on its own).
The whole-run figure follows the TUM protocol as `sightline evaluate` does (poses associated by
timestamp within --max-dt-s, rigid alignment without scale, RMSE of the positions).

  /usr/bin/python3 bench/reference_steps.py GROUND_TRUTH.tum ESTIMATE.tum [ESTIMATE.tum ...]
"""
import argparse
import sys

import numpy as np


def read_positions(path):
    """TUM file -> (timestamps, Nx3 positions), sorted by time."""
    stamps, positions = [], []
    with open(path) as f:
        for number, line in enumerate(f, 1):
            fields = line.split()
            if not fields or fields[0].startswith("#"):
                continue
            if len(fields) != 8:
                sys.exit(f"{path}:{number}: expected 8 fields (t tx ty tz qx qy qz qw), got {len(fields)}")
            stamps.append(float(fields[0]))
            positions.append([float(x) for x in fields[1:4]])
    if len(stamps) < 3:
        sys.exit(f"{path}: fewer than 3 poses")
    order = np.argsort(stamps)
    return np.asarray(stamps)[order], np.asarray(positions)[order]


def associate(ref_t, est_t, max_dt_s):
    """Index pairs (reference, estimate) of the nearest estimate stamp within max_dt_s."""
    pairs = []
    for i, t in enumerate(ref_t):
        j = int(np.searchsorted(est_t, t))
        best = min((k for k in (j - 1, j) if 0 <= k < len(est_t)), key=lambda k: abs(est_t[k] - t))
        if abs(est_t[best] - t) <= max_dt_s:
            pairs.append((i, best))
    return pairs


def ate_rmse(reference, estimate):
    """RMSE of the positions after the least-squares rigid alignment of estimate onto reference."""
    mr, me = reference.mean(axis=0), estimate.mean(axis=0)
    u, _, vt = np.linalg.svd((reference - mr).T @ (estimate - me))
    d = np.eye(3)
    if np.linalg.det(u @ vt) < 0:
        d[2, 2] = -1
    rotation = u @ d @ vt
    residual = (reference - mr) - (estimate - me) @ rotation.T
    return float(np.sqrt((residual ** 2).sum(axis=1).mean()))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("ground_truth")
    parser.add_argument("estimates", nargs="+")
    parser.add_argument("--factor", type=float, default=4.0,
                        help="a jump is a reference step above this many median steps (default 4)")
    parser.add_argument("--min-jump-m", type=float, default=0.01,
                        help="and above this length, m (default 0.01)")
    parser.add_argument("--max-dt-s", type=float, default=0.02,
                        help="largest timestamp difference of an associated pair (default 0.02)")
    args = parser.parse_args()

    ref_t, ref_p = read_positions(args.ground_truth)
    steps = np.linalg.norm(np.diff(ref_p, axis=0), axis=1)
    median = float(np.median(steps))
    threshold = max(args.factor * median, args.min_jump_m)
    jumps = [int(k) + 1 for k in np.flatnonzero(steps > threshold)]  # first pose after the jump
    print(f"reference: {len(ref_t)} poses, median step {1000 * median:.1f} mm; "
          f"jumps (> {1000 * threshold:.1f} mm): {len(jumps)}")
    estimates = [(path,) + read_positions(path) for path in args.estimates]
    for k in jumps:
        line = (f"  jump into pose {k} (t = {ref_t[k]:.3f} s): {1000 * steps[k - 1]:.1f} mm; "
                "the estimates' steps there:")
        for path, est_t, est_p in estimates:
            pair = associate(ref_t[k - 1:k + 1], est_t, args.max_dt_s)
            if len(pair) == 2:
                line += f" {1000 * np.linalg.norm(est_p[pair[1][1]] - est_p[pair[0][1]]):.1f} mm"
            else:
                line += " (not associated)"
        print(line)

    bounds = [0] + jumps + [len(ref_t)]
    stretches = [(a, b) for a, b in zip(bounds, bounds[1:]) if b - a >= 3]
    header = "ATE cm: whole run" + "".join(f" | poses {a}-{b - 1}" for a, b in stretches)
    print(header)
    for path, est_t, est_p in estimates:
        pairs = associate(ref_t, est_t, args.max_dt_s)
        if len(pairs) < 3:
            sys.exit(f"{path}: fewer than 3 poses associate with the reference within {args.max_dt_s} s")
        ri = np.array([p[0] for p in pairs])
        ei = np.array([p[1] for p in pairs])
        cells = [ate_rmse(ref_p[ri], est_p[ei])]
        for a, b in stretches:
            inside = (ri >= a) & (ri < b)
            cells.append(ate_rmse(ref_p[ri[inside]], est_p[ei[inside]]) if inside.sum() >= 3 else float("nan"))
        print(f"  {path}: " + " | ".join(f"{100 * c:.2f}" for c in cells))


if __name__ == "__main__":
    main()
