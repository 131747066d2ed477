#!/usr/bin/env python3
"""Peer run on a whole dataset: Open3D's own frame-to-model tracking (open3d.t.pipelines.slam,
its KinectFusion-style dense SLAM: a TSDF voxel-block map, each frame aligned by multi-scale
point-to-plane odometry to the map ray-cast at the previous pose, then fused), written as a TUM
trajectory for `sightline evaluate`. Depth only, as Sightline tracks: the map's colour is a
constant grey and is never used. The odometry is Open3D's own per-level step, called here
without the bilateral smoothing that Debian's CPU build of Open3D lacks (see align()).

Usage: peer_open3d_fusion.py DATASET_DIR OUT.tum [--voxel M] [--depth-max M] [--trunc-voxels N]
                              [--depth-diff M] [--huber M] [--block-count N] [--max-frames N]
DATASET_DIR is a TUM-layout folder with groundtruth.txt and a depth.txt naming 16-bit PNG depth
in millimetres with the 7-Scenes intrinsics (fx = fy = 585, cx = 320, cy = 240; 0 and 65535
invalid). The defaults are Open3D 0.16's reconstruction-system defaults: 3/512 m voxels, 16^3
voxel blocks, ranges to 3 m, truncation 8 voxels, pairs within 7 cm, Huber 5 cm, 6/3/1
iterations on three scales. The trajectory starts at ground truth's first pose, as `sightline track` does. On the CPU,
single-threaded (OMP_NUM_THREADS=1). Prints ms/frame (median, p95; loading excluded): odometry,
fusion and the ray-cast for the next frame.
"""
import argparse
import os
import statistics
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
import numpy as np  # noqa: E402
import open3d as o3d  # noqa: E402
import open3d.core as o3c  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from peer_open3d_sequence import (SEVEN_SCENES_CAMERA, matrix_to_tum, quat_to_matrix,  # noqa: E402
                                  read_7scenes_depth, read_list)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("dataset")
    p.add_argument("out")
    p.add_argument("--voxel", type=float, default=3.0 / 512)
    p.add_argument("--depth-max", type=float, default=3.0)
    p.add_argument("--trunc-voxels", type=float, default=8.0)
    p.add_argument("--depth-diff", type=float, default=0.07)
    p.add_argument("--huber", type=float, default=0.05)
    p.add_argument("--block-count", type=int, default=40000)
    p.add_argument("--max-frames", type=int, default=0)
    args = p.parse_args()

    for name in ("depth.txt", "groundtruth.txt"):
        if not os.path.isfile(os.path.join(args.dataset, name)):
            print(f"peer_open3d_fusion: {args.dataset} has no {name}", file=sys.stderr)
            return 1
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    frames = read_list(os.path.join(args.dataset, "depth.txt"))
    if args.max_frames > 0:
        frames = frames[: args.max_frames]
    if not frames:
        print(f"{args.dataset}/depth.txt lists no frames", file=sys.stderr)
        return 1
    gt = read_list(os.path.join(args.dataset, "groundtruth.txt"))
    first = gt[0]
    T_world_map = quat_to_matrix([float(v) for v in first[1:4]], [float(v) for v in first[4:8]])

    device = o3c.Device("CPU:0")
    width, height, fx, fy, cx, cy = SEVEN_SCENES_CAMERA
    K = o3c.Tensor([[fx, 0, cx], [0, fy, cy], [0, 0, 1]], o3c.float64)
    model = o3d.t.pipelines.slam.Model(args.voxel, 16, args.block_count,
                                       o3c.Tensor(np.eye(4)), device)
    frame = o3d.t.pipelines.slam.Frame(height, width, K, device)
    raycast = o3d.t.pipelines.slam.Frame(height, width, K, device)
    grey = o3d.t.geometry.Image(o3c.Tensor(np.full((height, width, 3), 128, np.uint8)))

    odometry = o3d.t.pipelines.odometry
    T_identity = o3c.Tensor(np.eye(4))

    def metres(depth_mm):  # invalid (0) and beyond depth_max: NaN, which the odometry skips
        d = depth_mm.astype(np.float32) / 1000.0
        d[~(d > 0) | (d > args.depth_max)] = np.nan
        return d

    def align(source_m, target_m, T):
        """Open3D's multi-scale point-to-plane odometry (6/3/1 iterations, coarse to fine) from
        its parts: rgbd_odometry_multi_scale and Model.track_frame_to_model smooth the depth
        with a bilateral filter first, which Debian's CPU build of Open3D does not implement.
        The coarser levels take every 2nd / 4th pixel."""
        for level, iterations in ((2, 6), (1, 3), (0, 1)):
            step = 1 << level
            K_level = K.numpy().copy()
            K_level[:2, :] /= step
            K_level = o3c.Tensor(K_level)
            src = o3d.t.geometry.Image(o3c.Tensor(np.ascontiguousarray(source_m[::step, ::step])))
            tgt = o3d.t.geometry.Image(o3c.Tensor(np.ascontiguousarray(target_m[::step, ::step])))
            src_v = src.create_vertex_map(K_level, np.nan)
            tgt_v = tgt.create_vertex_map(K_level, np.nan)
            tgt_n = tgt_v.create_normal_map(np.nan)
            for _ in range(iterations):
                r = odometry.compute_odometry_result_point_to_plane(
                    src_v.as_tensor(), tgt_v.as_tensor(), tgt_n.as_tensor(), K_level, T,
                    args.depth_diff, args.huber)
                T = r.transformation @ T
        return T

    T_map_sensor = o3c.Tensor(np.eye(4))
    lines, times, lost = [], [], 0
    for i, (stamp, path) in enumerate(frames):
        image_path = os.path.join(args.dataset, path)
        if not os.path.isfile(image_path):
            print(f"peer_open3d_fusion: frame {i}: no {image_path}", file=sys.stderr)
            return 1
        raw = read_7scenes_depth(image_path)
        start = time.perf_counter()
        frame.set_data_from_image("depth", o3d.t.geometry.Image(o3c.Tensor(raw)))
        frame.set_data_from_image("color", grey)
        if i > 0:
            target = metres(raycast.get_data_as_image("depth").as_tensor().numpy()[:, :, 0])
            try:
                T_map_sensor = T_map_sensor @ align(metres(raw), target, T_identity)
            except RuntimeError as e:  # too few pairs: the previous pose, as a user's loop would
                lost += 1
                print(f"peer_open3d_fusion: frame {i} not tracked: {e}", file=sys.stderr)
        model.update_frame_pose(i, T_map_sensor)
        model.integrate(frame, 1000.0, args.depth_max, args.trunc_voxels)
        model.synthesize_model_frame(raycast, 1000.0, 0.1, args.depth_max, args.trunc_voxels,
                                     False)
        times.append(1000 * (time.perf_counter() - start))
        lines.append(matrix_to_tum(float(stamp), T_world_map @ T_map_sensor.numpy()))
    with open(args.out, "w") as f:
        f.write("# Open3D dense SLAM (frame to model, point-to-plane odometry)\n" +
                "\n".join(lines) + "\n")
    times.sort()
    p95 = times[min(len(times) - 1, int(0.95 * (len(times) - 1) + 0.5))]
    print(f"open3d {o3d.__version__} fusion: {len(lines)} frames ({lost} not tracked), voxel "
          f"{args.voxel:.4f} m, {statistics.median(times):.1f} ms/frame median, {p95:.1f} p95 "
          f"-> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
