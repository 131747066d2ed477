"""What the client returns: sessions, poses and meshes as plain Python and NumPy values."""

from dataclasses import dataclass
from typing import NamedTuple, Optional

import numpy as np

# One row per pose of GetTrajectory. The first eight fields are the TUM columns.
TRAJECTORY_FIELDS = [
    ("t_s", "f8"),  # capture time, seconds (capture_time_ns / 1e9)
    ("tx", "f8"), ("ty", "f8"), ("tz", "f8"),  # position in the session's world frame, m
    ("qx", "f8"), ("qy", "f8"), ("qz", "f8"), ("qw", "f8"),  # world <- sensor, as stored
    ("seq", "u8"), ("epoch", "u8"), ("capture_time_ns", "i8"),
    # PoseHealth: how the frame registered
    ("tracked", "?"), ("converged", "?"), ("keyframe", "?"),
    ("iterations", "u4"), ("inliers", "u4"), ("rms_residual_m", "f8"),
    ("min_eigen_ratio", "f8"), ("degenerate", "?"), ("icp_ms", "f8"),
]
TRAJECTORY_DTYPE = np.dtype(TRAJECTORY_FIELDS)
# With information=True: the 6x6 information matrix, [v; w] order, per pose.
TRAJECTORY_DTYPE_WITH_INFORMATION = np.dtype(TRAJECTORY_FIELDS + [("information", "f8", (6, 6))])

TUM_COLUMNS = ("t_s", "tx", "ty", "tz", "qx", "qy", "qz", "qw")

_STATES = {0: "unspecified", 1: "open", 2: "closed"}


@dataclass(frozen=True)
class Stats:
    """SessionStats: the live statistics of a session."""
    frames_received: int
    frames_registered: int
    frames_failed: int
    frames_rejected: int
    frames_gapped: int
    duplicates: int
    keyframes: int
    mesh_pieces: int
    mesh_triangles: int
    icp_ms_median: float
    icp_ms_p95: float
    path_length_m: float
    queue_depth: int
    first_capture_time_ns: int
    last_capture_time_ns: int
    icp_iterations_total: int
    frames_refused_busy: int
    frames_lost: int  # first alignment failed the health check (since the server loaded it)
    frames_reanchored: int  # lost, and placed by no re-alignment: re-anchored

    @classmethod
    def from_proto(cls, m):
        return cls(**{name: getattr(m, name) for name in cls.__dataclass_fields__})


@dataclass(frozen=True)
class Session:
    """A session as the server reports it. ``proto`` is the full sightline.v1.Session (sensor,
    tracker, retention)."""
    name: str
    id: str
    state: str  # "open" | "closed"
    created_unix_ns: int
    updated_unix_ns: int
    stats: Stats
    proto: object

    @classmethod
    def from_proto(cls, m):
        return cls(name=m.name, id=m.id, state=_STATES.get(m.state, str(m.state)),
                   created_unix_ns=m.created_unix_ns, updated_unix_ns=m.updated_unix_ns,
                   stats=Stats.from_proto(m.stats), proto=m)


@dataclass(frozen=True)
class Health:
    """PoseHealth: how one frame registered."""
    tracked: bool
    converged: bool
    keyframe: bool
    iterations: int
    inliers: int
    rms_residual_m: float
    min_eigen_ratio: float
    degenerate: bool
    icp_ms: float

    @classmethod
    def from_proto(cls, m):
        return cls(**{name: getattr(m, name) for name in cls.__dataclass_fields__})


@dataclass(frozen=True)
class Pose:
    """One sensor pose, T_world_sensor."""
    seq: int
    epoch: int
    capture_time_ns: int
    t_s: float
    position: np.ndarray    # (3,) float64, m
    quaternion: np.ndarray  # (4,) float64, qx, qy, qz, qw (world <- sensor)
    health: Health
    information: Optional[np.ndarray]  # (6, 6) or None

    @classmethod
    def from_proto(cls, m):
        info = np.array(m.information, dtype=np.float64).reshape(6, 6) if m.information else None
        return cls(seq=m.seq, epoch=m.epoch, capture_time_ns=m.capture_time_ns,
                   t_s=m.capture_time_ns / 1e9,
                   position=np.array([m.tx, m.ty, m.tz], dtype=np.float64),
                   quaternion=np.array([m.qx, m.qy, m.qz, m.qw], dtype=np.float64),
                   health=Health.from_proto(m.health), information=info)

    def matrix(self):
        """The 4x4 homogeneous transform world <- sensor."""
        x, y, z, w = self.quaternion / np.linalg.norm(self.quaternion)
        T = np.eye(4)
        T[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
        T[:3, 3] = self.position
        return T


@dataclass(frozen=True)
class InterpolatedPose(Pose):
    """GetPoseAt's answer: the pose at a time between the stored poses ``before_seq`` and
    ``after_seq`` (health, seq and epoch are the nearer one's)."""
    before_seq: int = 0
    after_seq: int = 0


class Mesh(NamedTuple):
    """The map mesh, merged from the streamed chunks: ``vertices, normals, triangles = mesh``."""
    vertices: np.ndarray   # (V, 3) float32, world frame, m
    normals: np.ndarray    # (V, 3) float32, unit normals (NaN where the server sent none)
    triangles: np.ndarray  # (T, 3) uint32, indices into vertices


def trajectory_array(poses, information=False):
    """A structured array (TRAJECTORY_DTYPE) of sightline.v1.Pose messages."""
    dtype = TRAJECTORY_DTYPE_WITH_INFORMATION if information else TRAJECTORY_DTYPE
    out = np.zeros(len(poses), dtype=dtype)
    if not len(poses):
        return out
    rows = []
    for p in poses:
        h = p.health
        rows.append((p.capture_time_ns / 1e9, p.tx, p.ty, p.tz, p.qx, p.qy, p.qz, p.qw,
                     p.seq, p.epoch, p.capture_time_ns, h.tracked, h.converged, h.keyframe,
                     h.iterations, h.inliers, h.rms_residual_m, h.min_eigen_ratio,
                     h.degenerate, h.icp_ms))
    base = np.array(rows, dtype=TRAJECTORY_DTYPE)
    for name in TRAJECTORY_DTYPE.names:
        out[name] = base[name]
    if information:
        for i, p in enumerate(poses):
            if p.information:
                out["information"][i] = np.array(p.information, dtype=np.float64).reshape(6, 6)
            else:
                out["information"][i] = np.nan
    return out


def to_tum(trajectory):
    """The (N, 8) float64 array t_s, tx, ty, tz, qx, qy, qz, qw of a trajectory, with the
    quaternion's sign chosen so that qw >= 0 (as `sightline trajectory --format tum` writes)."""
    out = np.stack([trajectory[c].astype(np.float64) for c in TUM_COLUMNS], axis=1) \
        if len(trajectory) else np.zeros((0, 8))
    flip = out[:, 7] < 0
    out[flip, 4:8] *= -1
    return out


def positions(trajectory):
    """The (N, 3) positions of a trajectory, m."""
    return np.stack([trajectory["tx"], trajectory["ty"], trajectory["tz"]], axis=1) \
        if len(trajectory) else np.zeros((0, 3))


def path_length(trajectory):
    """The length of the path through the trajectory's positions, m."""
    p = positions(trajectory)
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) if len(p) > 1 else 0.0


def write_ply(path, mesh):
    """Writes a mesh as binary little-endian PLY (positions, normals, triangles)."""
    vertices, normals, triangles = mesh
    v = np.empty(len(vertices), dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"),
                                        ("nx", "<f4"), ("ny", "<f4"), ("nz", "<f4")])
    v["x"], v["y"], v["z"] = vertices.T
    v["nx"], v["ny"], v["nz"] = normals.T
    f = np.empty(len(triangles), dtype=[("n", "u1"), ("i", "<u4", (3,))])
    f["n"] = 3
    f["i"] = triangles
    header = ("ply\nformat binary_little_endian 1.0\ncomment sightline python client\n"
              f"element vertex {len(v)}\n"
              "property float x\nproperty float y\nproperty float z\n"
              "property float nx\nproperty float ny\nproperty float nz\n"
              f"element face {len(f)}\nproperty list uchar uint vertex_indices\nend_header\n")
    with open(path, "wb") as out:
        out.write(header.encode("ascii"))
        out.write(v.tobytes())
        out.write(f.tobytes())
