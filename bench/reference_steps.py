#!/usr/bin/python3
"""Where a reference trajectory jumps, and how much of an estimate's ATE the jumps account for.

A reference produced by another tracker (7-Scenes' poses come from KinectFusion-style dense
tracking) can jump between two frames by more than any hand-held or wheeled motion does. A smooth
estimate then cannot match both sides at once. This lists the reference's steps larger than
--factor times its median step (and at least --min-jump-m), shows each estimate's step there, and
prints each estimate's ATE:
  - over the whole run, against the reference as given;
  - over the whole run, against the reference with each jump's step replaced by the step before
    it (the jump taken out; the reference's own ATE against that is the cost of the jumps alone);
  - over each stretch between jumps, each aligned on its own. Two alignments fit better than one
    at any split, jump or not, so compare a stretch only with the same split of another estimate.
ATEs follow the TUM protocol as `sightline evaluate` does (poses associated by timestamp within
--max-dt-s, rigid alignment without scale, RMSE of the positions).

  /usr/bin/python3 bench/reference_steps.py GROUND_TRUTH.tum ESTIMATE.tum [ESTIMATE.tum ...]
"""
import argparse
import sys

import numpy as np


def quaternion_matrix(x, y, z, w):
    n = np.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def read_poses(path):
    """TUM file -> (timestamps, Nx4x4 poses), sorted by time."""
    stamps, poses = [], []
    with open(path) as f:
        for number, line in enumerate(f, 1):
            fields = line.split()
            if not fields or fields[0].startswith("#"):
                continue
            if len(fields) != 8:
                sys.exit(f"{path}:{number}: expected 8 fields (t tx ty tz qx qy qz qw), got {len(fields)}")
            values = [float(x) for x in fields]
            pose = np.eye(4)
            pose[:3, :3] = quaternion_matrix(*values[4:8])
            pose[:3, 3] = values[1:4]
            stamps.append(values[0])
            poses.append(pose)
    if len(stamps) < 3:
        sys.exit(f"{path}: fewer than 3 poses")
    order = np.argsort(stamps)
    return np.asarray(stamps)[order], np.asarray(poses)[order]


def without_jumps(poses, jumps):
    """The poses with the step into each jump's pose replaced by the step before it: every pose
    from the jump on moves rigidly with the one after the jump."""
    out = poses.copy()
    for k in jumps:
        if k < 2:
            continue
        step_before = np.linalg.inv(out[k - 2]) @ out[k - 1]
        correction = out[k - 1] @ step_before @ np.linalg.inv(out[k])
        out[k:] = correction @ out[k:]
    return out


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

    ref_t, ref_poses = read_poses(args.ground_truth)
    ref_p = ref_poses[:, :3, 3]
    steps = np.linalg.norm(np.diff(ref_p, axis=0), axis=1)
    median = float(np.median(steps))
    threshold = max(args.factor * median, args.min_jump_m)
    jumps = [int(k) + 1 for k in np.flatnonzero(steps > threshold)]  # first pose after the jump
    print(f"reference: {len(ref_t)} poses, median step {1000 * median:.1f} mm; "
          f"jumps (> {1000 * threshold:.1f} mm): {len(jumps)}")
    estimates = []
    for path in args.estimates:
        est_t, est_poses = read_poses(path)
        estimates.append((path, est_t, est_poses[:, :3, 3]))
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

    jump_free_p = without_jumps(ref_poses, jumps)[:, :3, 3]
    if jumps:
        print(f"the reference against itself with the jumps taken out: ATE "
              f"{100 * ate_rmse(ref_p, jump_free_p):.2f} cm (what the jumps alone cost)")
    bounds = [0] + jumps + [len(ref_t)]
    stretches = [(a, b) for a, b in zip(bounds, bounds[1:]) if b - a >= 3]
    header = ("ATE cm: whole run | whole run, jumps taken out of the reference" +
              "".join(f" | poses {a}-{b - 1}" for a, b in stretches))
    print(header)
    for path, est_t, est_p in estimates:
        pairs = associate(ref_t, est_t, args.max_dt_s)
        if len(pairs) < 3:
            sys.exit(f"{path}: fewer than 3 poses associate with the reference within {args.max_dt_s} s")
        ri = np.array([p[0] for p in pairs])
        ei = np.array([p[1] for p in pairs])
        cells = [ate_rmse(ref_p[ri], est_p[ei]), ate_rmse(jump_free_p[ri], est_p[ei])]
        for a, b in stretches:
            inside = (ri >= a) & (ri < b)
            cells.append(ate_rmse(ref_p[ri[inside]], est_p[ei[inside]]) if inside.sum() >= 3 else float("nan"))
        print(f"  {path}: " + " | ".join(f"{100 * c:.2f}" for c in cells))


if __name__ == "__main__":
    main()
