#!/usr/bin/env python3
"""Fetch a session's map from a sightline-server with the Python client.

Lists the sessions, fetches a trajectory as a NumPy array (path length and extent), fetches the
mesh and writes it as PLY (or prints its size), then watches a few live poses.

    PYTHONPATH=clients/python /usr/bin/python3 clients/python/examples/fetch_map.py \
        --server 127.0.0.1:50051 --session robot-run --ply map.ply
"""

import argparse
import os
import sys

import numpy as np

import sightline


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--server", default=os.environ.get("SIGHTLINE_SERVER", "127.0.0.1:50051"))
    parser.add_argument("--session", help="session name (default: the first listed)")
    parser.add_argument("--ply", help="write the mesh here (default: only print its size)")
    parser.add_argument("--decimate", type=int, default=0, help="about 1/N of the triangles")
    parser.add_argument("--watch", type=int, default=5, help="live poses to wait for")
    parser.add_argument("--watch-timeout", type=float, default=10, help="seconds to wait for them")
    args = parser.parse_args()

    with sightline.Client(args.server, deadline_s=30) as client:
        sessions = client.list_sessions()
        print(f"{len(sessions)} session(s) on {args.server}")
        for s in sessions:
            print(f"  {s.name:20s} {s.state:6s} {s.stats.frames_registered:6d} registered  "
                  f"{s.stats.path_length_m:8.3f} m")
        if not sessions:
            return 0
        name = args.session or sessions[0].name

        traj = client.trajectory(name)  # structured array: t_s, tx..qw, seq, health columns
        xyz = sightline.positions(traj)
        print(f"trajectory: {len(traj)} poses of '{name}', "
              f"{traj['t_s'][-1] - traj['t_s'][0] if len(traj) else 0:.2f} s, "
              f"path {sightline.path_length(traj):.3f} m")
        if len(traj):
            print(f"  extent (m): min {np.round(xyz.min(axis=0), 3)}  "
                  f"max {np.round(xyz.max(axis=0), 3)}")
            print(f"  tracked {int(traj['tracked'].sum())}/{len(traj)}, "
                  f"median ICP {np.median(traj['icp_ms']):.2f} ms, "
                  f"median inliers {int(np.median(traj['inliers']))}")

        vertices, normals, triangles = mesh = client.mesh(name, decimate=args.decimate)
        if args.ply:
            sightline.write_ply(args.ply, mesh)
            print(f"mesh: wrote {args.ply} ({len(vertices)} vertices, {len(triangles)} triangles)")
        else:
            print(f"mesh: {len(vertices)} vertices, {len(triangles)} triangles")

        print(f"watching '{name}' for {args.watch} live poses ({args.watch_timeout:g} s at most)")
        seen = 0
        try:
            with client.subscribe(name, timeout_s=args.watch_timeout) as poses:
                for pose in poses:
                    x, y, z = pose.position
                    print(f"  seq {pose.seq:6d}  t {pose.t_s:10.3f} s  "
                          f"({x:+.3f}, {y:+.3f}, {z:+.3f}) m  inliers {pose.health.inliers}")
                    seen += 1
                    if seen == args.watch:
                        break
        except sightline.DeadlineExceeded:
            print(f"  {seen} live pose(s) within {args.watch_timeout:g} s: is an agent streaming?")
        except sightline.FailedPrecondition as e:
            print(f"  no live poses: {e.details}")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except sightline.SightlineError as e:
        print(f"fetch_map: {e}", file=sys.stderr)
        sys.exit(1)
