#!/usr/bin/env python3
"""Peer run on a whole dataset: Open3D frame-to-frame point-to-plane ICP, as a KinectFusion-less
Open3D user would track a depth sequence, written as a TUM trajectory for `sightline evaluate`.

Usage: peer_open3d_sequence.py DATASET_DIR OUT.tum [--points DIR] [--voxel M]
                                [--normal-radius M] [--max-frames N]
DATASET_DIR is a TUM-layout folder with groundtruth.txt. Without --points its depth.txt names
16-bit PNG depth in millimetres with the 7-Scenes intrinsics (fx = fy = 585, cx = 320, cy = 240,
0 and 65535 invalid), which Open3D reads itself. With --points DIR the frames are the points
`sightline_bench_points DATASET_DIR DIR` wrote: range-corrected as `sightline track` corrects
them, for sensors Open3D cannot read (the simulated DP200's radial ranges). Each frame: depth ->
point cloud, voxel down-sampling (default 2 cm, which Open3D's own pipelines use to stay
interactive), normals (hybrid search, default 5 cm / 30 neighbours), ICP of the new frame onto the
previous one from the previous relative motion's identity (the paper's start), point-to-plane,
10 cm correspondence distance, 30 iterations at most. The trajectory starts at ground truth's
first pose, as `sightline track` does. Single-threaded (OMP_NUM_THREADS=1). Prints ms/frame
(median, p95; loading excluded).
"""
import argparse
import os
import statistics
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
import numpy as np  # noqa: E402
import open3d as o3d  # noqa: E402


# 7-Scenes' depth camera (width, height, fx, fy, cx, cy) and its millimetre PNGs, read here for
# both Open3D peers.
SEVEN_SCENES_CAMERA = (640, 480, 585.0, 585.0, 320.0, 240.0)


def read_7scenes_depth(path):
    """A 7-Scenes depth PNG as uint16 millimetres, 0 where invalid (the files use 0 and 65535)."""
    raw = np.asarray(o3d.io.read_image(path), dtype=np.uint16)
    return np.ascontiguousarray(np.where(raw == 65535, 0, raw).astype(np.uint16))


def read_list(path):
    rows = []
    with open(path) as f:
        for line in f:
            line = line.strip()
            if line and not line.startswith("#"):
                rows.append(line.split())
    return rows


def quat_to_matrix(t, q):
    x, y, z, w = q
    m = np.eye(4)
    m[:3, :3] = o3d.geometry.get_rotation_matrix_from_quaternion([w, x, y, z])
    m[:3, 3] = t
    return m


def matrix_to_tum(stamp, m):
    r = m[:3, :3]
    # Rotation matrix -> quaternion (x, y, z, w), w >= 0.
    w = np.sqrt(max(0.0, 1 + r[0, 0] + r[1, 1] + r[2, 2])) / 2
    x = np.copysign(np.sqrt(max(0.0, 1 + r[0, 0] - r[1, 1] - r[2, 2])) / 2, r[2, 1] - r[1, 2])
    y = np.copysign(np.sqrt(max(0.0, 1 - r[0, 0] + r[1, 1] - r[2, 2])) / 2, r[0, 2] - r[2, 0])
    z = np.copysign(np.sqrt(max(0.0, 1 - r[0, 0] - r[1, 1] + r[2, 2])) / 2, r[1, 0] - r[0, 1])
    t = m[:3, 3]
    return f"{stamp:.9f} {t[0]:.9f} {t[1]:.9f} {t[2]:.9f} {x:.9f} {y:.9f} {z:.9f} {w:.9f}"


def main():
    p = argparse.ArgumentParser()
    p.add_argument("dataset")
    p.add_argument("out")
    p.add_argument("--points", help="frames as written by sightline_bench_points")
    p.add_argument("--voxel", type=float, default=0.02)
    p.add_argument("--normal-radius", type=float, default=0.05)
    p.add_argument("--max-frames", type=int, default=0)
    args = p.parse_args()

    if args.points:
        frames = read_list(os.path.join(args.points, "points.txt"))
    else:
        frames = read_list(os.path.join(args.dataset, "depth.txt"))
    if args.max_frames > 0:
        frames = frames[: args.max_frames]
    gt = read_list(os.path.join(args.dataset, "groundtruth.txt"))
    first = gt[0]
    T_world = quat_to_matrix([float(v) for v in first[1:4]], [float(v) for v in first[4:8]])
    intrinsic = o3d.camera.PinholeCameraIntrinsic(*SEVEN_SCENES_CAMERA)
    search = o3d.geometry.KDTreeSearchParamHybrid(radius=args.normal_radius, max_nn=30)
    method = o3d.pipelines.registration.TransformationEstimationPointToPlane()
    criteria = o3d.pipelines.registration.ICPConvergenceCriteria(max_iteration=30)

    lines, times, previous = [], [], None
    for stamp, path in frames:
        if args.points:
            xyz = np.fromfile(os.path.join(args.points, path), dtype="<f4").reshape(-1, 3)
            xyz = xyz[np.isfinite(xyz).all(axis=1)]  # invalid pixels are NaN
            start = time.perf_counter()
            cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(xyz.astype(np.float64)))
        else:
            depth = o3d.geometry.Image(read_7scenes_depth(os.path.join(args.dataset, path)))
            start = time.perf_counter()
            cloud = o3d.geometry.PointCloud.create_from_depth_image(
                depth, intrinsic, depth_scale=1000.0, depth_trunc=5.0)
        cloud = cloud.voxel_down_sample(args.voxel)
        cloud.estimate_normals(search)
        cloud.orient_normals_towards_camera_location(np.zeros(3))
        if previous is not None:
            result = o3d.pipelines.registration.registration_icp(
                cloud, previous, 0.10, np.eye(4), method, criteria)
            T_world = T_world @ result.transformation
        times.append(1000 * (time.perf_counter() - start))
        previous = cloud
        lines.append(matrix_to_tum(float(stamp), T_world))
    with open(args.out, "w") as f:
        f.write("# Open3D point-to-plane ICP, frame to frame\n" + "\n".join(lines) + "\n")
    times.sort()
    p95 = times[min(len(times) - 1, int(0.95 * (len(times) - 1) + 0.5))]
    print(f"open3d {o3d.__version__}: {len(lines)} frames, voxel {args.voxel} m, "
          f"{statistics.median(times):.1f} ms/frame median, {statistics.mean(times):.1f} mean, "
          f"{p95:.1f} p95, {times[-1]:.1f} max -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
