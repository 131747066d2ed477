"""The Sightline gRPC client: sessions, trajectories, poses, meshes and live poses."""

import os
import threading

import grpc
import numpy as np

from . import stubs
from .errors import ProtocolError, from_rpc_error
from .model import InterpolatedPose, Mesh, Pose, Session, Stats, trajectory_array

# Big meshes and long trajectories exceed gRPC's default 4 MiB per message (a full 65536-triangle
# chunk alone can). Keepalive as the agent's: the server accepts pings no closer than 5 s.
# A local subchannel pool gives each channel its own connection: gRPC would otherwise put every
# channel to the same address on one, and the server serves only 8 streams per connection at a
# time (more wait), so subscriptions would starve each other and the calls.
_CHANNEL_OPTIONS = [
    ("grpc.max_receive_message_length", 512 * 1024 * 1024),
    ("grpc.keepalive_time_ms", 10000),
    ("grpc.keepalive_timeout_ms", 5000),
    ("grpc.use_local_subchannel_pool", 1),
]


def _read(path, what):
    try:
        with open(path, "rb") as f:
            return f.read()
    except OSError as e:
        raise ValueError(f"{what}: cannot read {path!r}: {e.strerror}") from None


class _Security:
    """TLS material and the bearer token (docs/security.md), each from its argument or else the
    environment variable the CLI and the agent read: $SIGHTLINE_CA, $SIGHTLINE_CERT,
    $SIGHTLINE_KEY, $SIGHTLINE_TOKEN_FILE, $SIGHTLINE_TOKEN, $SIGHTLINE_INSECURE_PLAINTEXT=1."""

    def __init__(self, ca, cert, key, token_file, insecure_plaintext):
        env = os.environ.get
        self.plaintext = bool(insecure_plaintext) or env("SIGHTLINE_INSECURE_PLAINTEXT") == "1"
        ca = ca or env("SIGHTLINE_CA")
        cert = cert or env("SIGHTLINE_CERT")
        key = key or env("SIGHTLINE_KEY")
        token_file = token_file or env("SIGHTLINE_TOKEN_FILE")
        if bool(cert) != bool(key):
            raise ValueError("cert and key go together (a client certificate and its key)")
        self.ca = _read(ca, "ca") if ca and not self.plaintext else None
        self.cert = _read(cert, "cert") if cert and not self.plaintext else None
        self.key = _read(key, "key") if key and not self.plaintext else None
        if token_file:
            self.token = _read(token_file, "token_file").decode().strip()
        else:
            self.token = env("SIGHTLINE_TOKEN", "").strip()

    def metadata(self):
        return [("authorization", "Bearer " + self.token)] if self.token else None

    def channel(self, address):
        if self.plaintext:
            return grpc.insecure_channel(address, options=_CHANNEL_OPTIONS)
        credentials = grpc.ssl_channel_credentials(
            root_certificates=self.ca, private_key=self.key, certificate_chain=self.cert)
        return grpc.secure_channel(address, credentials, options=_CHANNEL_OPTIONS)


def _ns(t_s):
    return int(round(float(t_s) * 1e9))


class Client:
    """A connection to a sightline-server.

    ``deadline_s`` bounds every call (for ``mesh`` the whole stream), except ``subscribe``, which
    takes its own ``timeout_s``. Failures raise the exceptions of :mod:`sightline.errors`:
    ``NotFound``, ``Unavailable``, ``DeadlineExceeded``, ... with the server's message.
    """

    def __init__(self, address, deadline_s=5, ca=None, cert=None, key=None, token_file=None,
                 insecure_plaintext=False):
        """TLS by default: ``ca`` (PEM file) verifies the server, ``cert``/``key`` are a client
        certificate for mutual TLS, ``token_file`` holds the bearer token. Each falls back to
        its environment variable (see ``_Security``); ``insecure_plaintext`` only for a
        development server on loopback."""
        self.address = address
        self.deadline_s = deadline_s
        self._pb = stubs.load()
        self._security = _Security(ca, cert, key, token_file, insecure_plaintext)
        self._channel = self._security.channel(address)
        self._sessions = self._pb.sessions_pb2_grpc.SessionsStub(self._channel)
        self._maps = self._pb.maps_pb2_grpc.MapsStub(self._channel)

    def close(self):
        self._channel.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _call(self, rpc, method, request):
        try:
            return method(request, timeout=self.deadline_s, metadata=self._security.metadata())
        except grpc.RpcError as e:
            raise from_rpc_error(rpc, e, self.address) from None

    # Sessions

    def list_sessions(self):
        """Every session, ordered by name, as :class:`Session`."""
        r = self._call("Sessions.List", self._sessions.List, self._pb.sessions_pb2.ListSessionsRequest())
        return [Session.from_proto(s) for s in r.sessions]

    def session(self, name):
        """One session with its statistics; NotFound if there is none of that name."""
        r = self._call("Sessions.Get", self._sessions.Get,
                       self._pb.sessions_pb2.GetSessionRequest(name=name))
        return Session.from_proto(r)

    def stats(self, name):
        """The session's live statistics (:class:`Stats`)."""
        r = self._call("Maps.GetStats", self._maps.GetStats, self._pb.maps_pb2.StatsRequest(session=name))
        return Stats.from_proto(r)

    def close_session(self, name):
        """Stops the session accepting frames (its map stays queryable); returns it."""
        r = self._call("Sessions.Close", self._sessions.Close,
                       self._pb.sessions_pb2.CloseSessionRequest(name=name))
        return Session.from_proto(r)

    # Maps

    def trajectory(self, name, start=None, end=None, information=False):
        """The session's poses with start <= t <= end (seconds of capture time; None: from the
        first, to the newest), in registration order, as a structured NumPy array of
        :data:`sightline.TRAJECTORY_DTYPE`: t_s, tx, ty, tz, qx, qy, qz, qw, then seq, epoch,
        capture_time_ns and the health columns (tracked, converged, keyframe, iterations, inliers,
        rms_residual_m, min_eigen_ratio, degenerate, icp_ms). With ``information``, a (6, 6)
        ``information`` column too. :func:`sightline.to_tum` gives the plain (N, 8) array.

        The server reads an end time of 0 ns as "to the newest pose"."""
        request = self._pb.maps_pb2.TrajectoryRequest(
            session=name, start_time_ns=_ns(start) if start is not None else 0,
            end_time_ns=_ns(end) if end is not None else 0, with_information=information)
        r = self._call("Maps.GetTrajectory", self._maps.GetTrajectory, request)
        return trajectory_array(list(r.poses), information=information)

    def pose_at(self, name, t_s):
        """The pose at capture time ``t_s`` (seconds), interpolated between the stored poses
        around it (:class:`InterpolatedPose`); OutOfRange outside the session's poses."""
        r = self._call("Maps.GetPoseAt", self._maps.GetPoseAt,
                       self._pb.maps_pb2.PoseAtRequest(session=name, time_ns=_ns(t_s)))
        base = Pose.from_proto(r.pose)
        return InterpolatedPose(**base.__dict__, before_seq=r.before_seq, after_seq=r.after_seq)

    def mesh(self, name, bbox=None, decimate=0, max_chunk_triangles=0, kind=None):
        """The session's map mesh, merged from the streamed chunks: a :class:`Mesh`
        (vertices (V, 3) float32, normals (V, 3) float32, triangles (T, 3) uint32).

        ``kind``: ``"fused"`` (the surface of the session's TSDF map, the default for sessions
        that track against one), ``"keyframes"`` (each keyframe's range mesh at its pose, the
        default without a map), or None for the session's default.

        ``bbox``: ((min_x, min_y, min_z), (max_x, max_y, max_z)) in m, or six numbers in that
        order; only triangles whose three corners lie inside are kept. ``decimate``: 0 or 1 for
        full resolution, n for about 1/n of the triangles (at most 1000)."""
        pb = self._pb
        kinds = {None: pb.maps_pb2.MESH_KIND_UNSPECIFIED, "fused": pb.maps_pb2.MESH_KIND_FUSED,
                 "keyframes": pb.maps_pb2.MESH_KIND_KEYFRAMES}
        if kind not in kinds:
            raise ValueError(f"kind: expected 'fused', 'keyframes' or None, got {kind!r}")
        request = pb.maps_pb2.MeshRequest(session=name, decimate=int(decimate),
                                          max_chunk_triangles=int(max_chunk_triangles),
                                          kind=kinds[kind])
        if bbox is not None:
            b = np.asarray(bbox, dtype=np.float64).reshape(-1)
            if b.size != 6:
                raise ValueError("bbox: expected (min_x, min_y, min_z), (max_x, max_y, max_z)")
            request.box.CopyFrom(pb.types_pb2.Box(min_x=b[0], min_y=b[1], min_z=b[2],
                                                  max_x=b[3], max_y=b[4], max_z=b[5]))
        rpc = "Maps.GetMesh"
        vertices, normals, triangles = [], [], []
        base = 0
        expected = 0
        last = False
        try:
            for chunk in self._maps.GetMesh(request, timeout=self.deadline_s,
                                            metadata=self._security.metadata()):
                if last:
                    raise ProtocolError(rpc, "a chunk after the last one")
                if chunk.chunk_index != expected:
                    raise ProtocolError(rpc, f"chunk {chunk.chunk_index} arrived, "
                                             f"expected chunk {expected}")
                v = np.array(chunk.positions, dtype=np.float32)
                t = np.array(chunk.triangles, dtype=np.uint32)
                if v.size % 3 or t.size % 3:
                    raise ProtocolError(rpc, f"chunk {expected}: {v.size} coordinates and "
                                             f"{t.size} indices are not multiples of 3")
                v = v.reshape(-1, 3)
                t = t.reshape(-1, 3)
                if len(chunk.normals):
                    n = np.array(chunk.normals, dtype=np.float32)
                    if n.size != v.size:
                        raise ProtocolError(rpc, f"chunk {expected}: {n.size // 3} normals for "
                                                 f"{len(v)} vertices")
                    n = n.reshape(-1, 3)
                else:
                    n = np.full_like(v, np.nan)
                if t.size and int(t.max()) >= len(v):
                    raise ProtocolError(rpc, f"chunk {expected}: vertex index {int(t.max())} "
                                             f"past its {len(v)} vertices")
                vertices.append(v)
                normals.append(n)
                triangles.append(t + np.uint32(base))
                base += len(v)
                expected += 1
                last = chunk.last
        except grpc.RpcError as e:
            raise from_rpc_error(rpc, e, self.address) from None
        if not last:
            raise ProtocolError(rpc, f"the stream ended after {expected} chunks without the last")
        return Mesh(np.concatenate(vertices).reshape(-1, 3),
                    np.concatenate(normals).reshape(-1, 3),
                    np.concatenate(triangles).reshape(-1, 3).astype(np.uint32, copy=False))

    # Poses

    def subscribe(self, name, timeout_s=None):
        """The session's new poses, as the server commits them: an iterator of :class:`Pose`
        (use it in a ``for`` loop or ``with`` block). The subscription starts at once, and
        carries only poses committed from then on; a reader slower than the poses gets the
        newest, skipping older ones. It ends when the session is closed, when ``close()`` is
        called, or raises DeadlineExceeded once ``timeout_s`` (None: never) has passed.
        Each subscription has a connection of its own, so any number can be open at once."""
        return Subscription(self, name, timeout_s)


class Subscription:
    """A live Poses.Subscribe stream on a connection of its own; iterate it for :class:`Pose`,
    ``close()`` to stop."""

    _RPC = "Poses.Subscribe"

    def __init__(self, client, name, timeout_s):
        self._address = client.address
        self.session = name
        self._closed = threading.Event()
        self._channel = client._security.channel(client.address)
        stub = client._pb.poses_pb2_grpc.PosesStub(self._channel)
        self._call = stub.Subscribe(client._pb.poses_pb2.SubscribeRequest(session=name),
                                    timeout=timeout_s, metadata=client._security.metadata())

    def __iter__(self):
        return self

    def __next__(self):
        if self._closed.is_set():
            raise StopIteration
        try:
            return Pose.from_proto(next(self._call))
        except StopIteration:  # the server ended the stream with OK: the session was closed
            self._end()
            raise
        except grpc.RpcError as e:
            if self._closed.is_set() and e.code() == grpc.StatusCode.CANCELLED:
                raise StopIteration from None  # our own close()
            self._end()
            raise from_rpc_error(self._RPC, e, self._address) from None

    def _end(self):
        self._closed.set()
        self._channel.close()

    def close(self):
        """Cancels the subscription and closes its connection; iterating it afterwards stops."""
        self._closed.set()
        self._call.cancel()
        self._channel.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass
