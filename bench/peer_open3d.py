#!/usr/bin/env python3
"""Peer comparison: Open3D's point-to-plane ICP on the benchmark's 640x480 pair.

Usage: peer_open3d.py DIR   (DIR holds scene.ply and model.ply from sightline_bench_export)
Times, single-threaded (OMP_NUM_THREADS=1 is set before Open3D loads), the median of 5 runs of:
normal estimation of the target (KD-tree hybrid search, 5 cm / 30 neighbours), one ICP iteration,
ten iterations that never stop early (their difference is the per-iteration cost) and an ICP
(max 30 iterations, relative 1e-6 stop) of model onto scene, all with
TransformationEstimationPointToPlane and a 10 cm correspondence distance (Sightline's
max_distance_m). The truth is the model 2 cm to the right: t = (0.02, 0, 0).
"""
import os
import statistics
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
import numpy as np  # noqa: E402
import open3d as o3d  # noqa: E402


def median_time_s(fn, repetitions=5):
    times = []
    result = None
    for _ in range(repetitions):
        start = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times), min(times), max(times), result


def main():
    if len(sys.argv) != 2:
        print("usage: peer_open3d.py DIR", file=sys.stderr)
        return 2
    directory = sys.argv[1]
    scene = o3d.io.read_point_cloud(os.path.join(directory, "scene.ply"))
    model = o3d.io.read_point_cloud(os.path.join(directory, "model.ply"))
    search = o3d.geometry.KDTreeSearchParamHybrid(radius=0.05, max_nn=30)

    def normals():
        cloud = o3d.geometry.PointCloud(scene)
        cloud.estimate_normals(search)
        cloud.orient_normals_towards_camera_location(np.zeros(3))
        return cloud

    t_normals = median_time_s(normals)
    target = t_normals[3]
    estimation = o3d.pipelines.registration.TransformationEstimationPointToPlane()

    def icp(iterations, relative=1e-6):
        criteria = o3d.pipelines.registration.ICPConvergenceCriteria(
            relative_fitness=relative, relative_rmse=relative, max_iteration=iterations)
        return o3d.pipelines.registration.registration_icp(
            model, target, 0.10, np.eye(4), estimation, criteria)

    t_one = median_time_s(lambda: icp(1))
    t_ten = median_time_s(lambda: icp(10, relative=0.0))  # never stops early
    t_full = median_time_s(lambda: icp(30))
    error_cm = 100 * np.linalg.norm(t_full[3].transformation[:3, 3] - np.array([0.02, 0, 0]))
    print(f"open3d {o3d.__version__}, points: model {len(model.points)}, scene {len(scene.points)}")
    print(f"{'step':34s} {'median ms':>10s} {'min ms':>8s} {'max ms':>8s}")
    for name, t in (("estimate_normals (target)", t_normals),
                    ("registration_icp, 1 iteration", t_one),
                    ("registration_icp, 10 iterations", t_ten),
                    ("registration_icp, max 30 iterations", t_full)):
        print(f"{name:34s} {1e3 * t[0]:10.2f} {1e3 * t[1]:8.2f} {1e3 * t[2]:8.2f}")
    print(f"marginal cost of one iteration, (T10 - T1) / 9: {1e3 * (t_ten[0] - t_one[0]) / 9:.2f} ms"
          " (the rest of a call is building the target's KD-tree)")
    print(f"converged ICP: fitness {t_full[3].fitness:.3f}, inlier rmse "
          f"{100 * t_full[3].inlier_rmse:.2f} cm, translation error {error_cm:.2f} cm")
    return 0


if __name__ == "__main__":
    sys.exit(main())
