"""Python client for sightline-server: sessions, trajectories as NumPy arrays, meshes and live
poses over gRPC (docs/python.md).

    import sightline
    with sightline.Client("127.0.0.1:50051") as c:
        traj = c.trajectory("robot-run")          # structured array, one row per pose
        vertices, normals, triangles = c.mesh("robot-run", decimate=4)
"""

from .client import Client, Subscription
from .errors import (DeadlineExceeded, FailedPrecondition, InvalidArgument, NotFound,
                     OutOfRange, ProtocolError, ResourceExhausted, SightlineError, Unavailable)
from .model import (TRAJECTORY_DTYPE, TRAJECTORY_DTYPE_WITH_INFORMATION, TUM_COLUMNS, Health,
                    InterpolatedPose, Mesh, Pose, Session, Stats, path_length, positions, to_tum,
                    write_ply)

__all__ = [
    "Client", "Subscription",
    "SightlineError", "NotFound", "Unavailable", "DeadlineExceeded", "InvalidArgument",
    "OutOfRange", "FailedPrecondition", "ResourceExhausted", "ProtocolError",
    "TRAJECTORY_DTYPE", "TRAJECTORY_DTYPE_WITH_INFORMATION", "TUM_COLUMNS",
    "Session", "Stats", "Pose", "InterpolatedPose", "Health", "Mesh",
    "to_tum", "positions", "path_length", "write_ply",
]
