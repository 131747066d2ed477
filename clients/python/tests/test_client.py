"""The Python client against a real sightline-server (run by tests/integration/test_python_client.sh).

Environment: SIGHTLINE_ADDR (server with session s1: 40 frames from the agent's sim source),
SIGHTLINE_CLI (the sightline binary, to compare with), SIGHTLINE_AGENT (to stream session s2
live), SIGHTLINE_TEST_TMP (scratch folder), SIGHTLINE_STUBS (the generated stubs).
"""

import os
import socket
import subprocess
import threading
import time
import unittest

import numpy as np

import sightline

ADDR = os.environ.get("SIGHTLINE_ADDR", "")
CLI = os.environ.get("SIGHTLINE_CLI", "")
AGENT = os.environ.get("SIGHTLINE_AGENT", "")
TMP = os.environ.get("SIGHTLINE_TEST_TMP", "")
UNKNOWN = "no-such-session"


def read_ply(path):
    """vertices, normals, triangles of a binary little-endian PLY as `sightline mesh` writes it."""
    with open(path, "rb") as f:
        data = f.read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode("ascii").splitlines()
    assert header[1] == "format binary_little_endian 1.0", header[1]
    counts = {l.split()[1]: int(l.split()[2]) for l in header if l.startswith("element ")}
    props = [l.split()[-1] for l in header if l.startswith("property float")]
    assert props == ["x", "y", "z", "nx", "ny", "nz"], props
    face_line = next(l for l in header if l.startswith("property list"))
    index_type = {"int": "<i4", "uint": "<u4", "int32": "<i4", "uint32": "<u4"}[face_line.split()[3]]
    v = np.frombuffer(data, dtype="<f4", count=6 * counts["vertex"], offset=end).reshape(-1, 6)
    f = np.frombuffer(data, dtype=[("n", "u1"), ("i", index_type, (3,))], count=counts["face"],
                      offset=end + v.nbytes)
    assert (f["n"] == 3).all()
    return v[:, :3], v[:, 3:], f["i"].astype(np.uint32)


def cli(*args):
    result = subprocess.run([CLI, *args, "--server", ADDR], capture_output=True, text=True,
                            timeout=60)
    if result.returncode != 0:
        raise AssertionError(f"sightline {' '.join(args)}: exit {result.returncode}: "
                             f"{result.stderr}")
    return result.stdout


class ClientTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        if not (ADDR and CLI and AGENT and TMP):
            raise RuntimeError("set SIGHTLINE_ADDR, SIGHTLINE_CLI, SIGHTLINE_AGENT and "
                               "SIGHTLINE_TEST_TMP (tests/integration/test_python_client.sh does)")
        cls.client = sightline.Client(ADDR, deadline_s=10)

    @classmethod
    def tearDownClass(cls):
        cls.client.close()

    def check_mesh(self, mesh):
        vertices, normals, triangles = mesh
        self.assertEqual(vertices.dtype, np.float32)
        self.assertEqual(normals.dtype, np.float32)
        self.assertEqual(triangles.dtype, np.uint32)
        self.assertEqual(vertices.ndim, 2)
        self.assertEqual(vertices.shape[1], 3)
        self.assertEqual(normals.shape, vertices.shape)
        self.assertEqual(triangles.shape[1], 3)
        self.assertGreater(len(triangles), 0)
        self.assertLess(int(triangles.max()), len(vertices))
        self.assertTrue(np.isfinite(vertices).all())
        np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-3)
        # no degenerate index triples
        self.assertTrue((triangles[:, 0] != triangles[:, 1]).all())

    def assert_mesh_equal(self, a, b):
        for x, y, what in zip(a, b, ("vertices", "normals", "triangles")):
            self.assertEqual(x.shape, y.shape, what)
            np.testing.assert_array_equal(x, y, err_msg=what)

    def start_agent(self, session, *flags):
        """sightline-agent streaming the sim source into `session`, in the background."""
        with open(os.path.join(TMP, f"agent-{session}.err"), "wb") as err:
            return subprocess.Popen(
                [AGENT, "--server", ADDR, "--session", session, "--source", "sim", *flags,
                 "--spool", os.path.join(TMP, f"spool-{session}")],
                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=err)

    def wait_for_session(self, name, agent):
        deadline = time.monotonic() + 30
        while name not in [s.name for s in self.client.list_sessions()]:
            self.assertIsNone(agent.poll(), f"the agent exited before creating {name}")
            self.assertLess(time.monotonic(), deadline, f"{name} did not appear within 30 s")
            time.sleep(0.05)

    # Sessions

    def test_list_sessions_has_s1_with_40_registered_frames(self):
        sessions = {s.name: s for s in self.client.list_sessions()}
        self.assertIn("s1", sessions)
        s1 = sessions["s1"]
        self.assertEqual(s1.stats.frames_received, 40)
        self.assertEqual(s1.stats.frames_registered, 40)
        self.assertEqual(s1.state, "open")
        self.assertTrue(s1.id)
        names = [s.name for s in self.client.list_sessions()]
        self.assertEqual(names, sorted(names))

    def test_session_and_stats(self):
        s1 = self.client.session("s1")
        self.assertEqual(s1.name, "s1")
        self.assertEqual(s1.proto.sensor.camera.width, 64)
        self.assertEqual(self.client.stats("s1"), s1.stats)

    # Trajectory

    def test_trajectory_shape_times_and_health(self):
        traj = self.client.trajectory("s1")
        self.assertEqual(traj.shape, (40,))
        self.assertEqual(traj.dtype, sightline.TRAJECTORY_DTYPE)
        self.assertEqual(sightline.to_tum(traj).shape, (40, 8))
        self.assertTrue((np.diff(traj["t_s"]) > 0).all())
        self.assertTrue((np.diff(traj["capture_time_ns"]) > 0).all())
        np.testing.assert_array_equal(traj["seq"], np.arange(1, 41))
        self.assertEqual(len(set(traj["epoch"])), 1)
        stats = self.client.stats("s1")
        self.assertEqual(int(traj["tracked"].sum()), stats.frames_registered)
        self.assertEqual(int(traj["keyframe"].sum()), stats.keyframes)
        self.assertTrue((traj["inliers"][1:] > 0).all())
        self.assertTrue((traj["icp_ms"] > 0).all())
        np.testing.assert_allclose(np.linalg.norm(sightline.to_tum(traj)[:, 4:8], axis=1), 1,
                                   atol=1e-9)
        self.assertAlmostEqual(sightline.path_length(traj), stats.path_length_m, places=6)

    def test_trajectory_equals_cli_tum(self):
        ours = sightline.to_tum(self.client.trajectory("s1"))
        text = cli("trajectory", "s1", "--format", "tum", "-o", "-")
        theirs = np.loadtxt(text.splitlines(), comments="#", ndmin=2)
        self.assertEqual(theirs.shape, (40, 8))
        np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-9)

    def test_trajectory_time_window(self):
        traj = self.client.trajectory("s1")
        part = self.client.trajectory("s1", start=traj["t_s"][10], end=traj["t_s"][20])
        np.testing.assert_array_equal(part, traj[10:21])
        tail = self.client.trajectory("s1", start=traj["t_s"][35])
        np.testing.assert_array_equal(tail["seq"], np.arange(36, 41))

    def test_trajectory_with_information(self):
        traj = self.client.trajectory("s1", information=True)
        self.assertEqual(traj["information"].shape, (40, 6, 6))
        info = traj["information"][traj["tracked"] & (traj["seq"] > 1)]
        self.assertGreater(len(info), 0)
        self.assertTrue(np.isfinite(info).all())
        np.testing.assert_allclose(info, np.transpose(info, (0, 2, 1)), rtol=1e-9, atol=1e-9)
        self.assertTrue((np.diagonal(info, axis1=1, axis2=2) > 0).all())
        plain = self.client.trajectory("s1")
        for name in sightline.TRAJECTORY_DTYPE.names:
            np.testing.assert_array_equal(traj[name], plain[name])

    # Pose at t

    def test_pose_at_between_two_frames(self):
        traj = self.client.trajectory("s1")
        for i in (5, 17, 30):
            a, b = traj[i], traj[i + 1]
            t = (a["t_s"] + b["t_s"]) / 2
            pose = self.client.pose_at("s1", t)
            self.assertEqual((pose.before_seq, pose.after_seq), (int(a["seq"]), int(b["seq"])))
            pa = np.array([a["tx"], a["ty"], a["tz"]])
            pb = np.array([b["tx"], b["ty"], b["tz"]])
            lo, hi = np.minimum(pa, pb), np.maximum(pa, pb)
            self.assertTrue(((pose.position >= lo - 1e-12) & (pose.position <= hi + 1e-12)).all(),
                            f"{pose.position} not between {pa} and {pb}")
            np.testing.assert_allclose(pose.position, (pa + pb) / 2, atol=1e-6)
            qa = np.array([a["qx"], a["qy"], a["qz"], a["qw"]])
            qb = np.array([b["qx"], b["qy"], b["qz"], b["qw"]])
            self.assertAlmostEqual(float(np.linalg.norm(pose.quaternion)), 1.0, places=9)
            # slerp half-way: as close to each end as to the other
            self.assertAlmostEqual(abs(pose.quaternion @ qa), abs(pose.quaternion @ qb), places=9)
            self.assertGreaterEqual(abs(pose.quaternion @ qa), abs(qa @ qb) - 1e-12)
            self.assertIn(pose.seq, (int(a["seq"]), int(b["seq"])))
            self.assertEqual(pose.capture_time_ns, int(round(t * 1e9)))
            T = pose.matrix()
            np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-9)

    def test_pose_at_outside_the_poses(self):
        last = self.client.trajectory("s1")["t_s"][-1]
        with self.assertRaises(sightline.OutOfRange) as cm:
            self.client.pose_at("s1", last + 100)
        self.assertIn("after the newest pose", cm.exception.details)

    # Mesh

    def test_mesh_non_empty_valid_and_as_the_cli_writes_it(self):
        mesh = self.client.mesh("s1")  # the fused surface
        self.check_mesh(mesh)
        cli("mesh", "s1", "-o", os.path.join(TMP, "cli.ply"))
        self.assert_mesh_equal(mesh, read_ply(os.path.join(TMP, "cli.ply")))
        keyframes = self.client.mesh("s1", kind="keyframes")
        self.check_mesh(keyframes)
        self.assertEqual(len(keyframes.triangles), self.client.stats("s1").mesh_triangles)
        cli("mesh", "s1", "--kind", "keyframes", "-o", os.path.join(TMP, "cli-k.ply"))
        self.assert_mesh_equal(keyframes, read_ply(os.path.join(TMP, "cli-k.ply")))
        with self.assertRaises(ValueError):
            self.client.mesh("s1", kind="other")

    def test_mesh_merged_from_many_chunks(self):
        # a chunk per stored piece (a piece is never split): the merge must give the same mesh
        self.assertGreater(self.client.stats("s1").mesh_pieces, 1)
        whole = self.client.mesh("s1")
        chunked = self.client.mesh("s1", max_chunk_triangles=1)
        self.assert_mesh_equal(chunked, whole)

    def test_mesh_decimated(self):
        full = self.client.mesh("s1")
        mesh = self.client.mesh("s1", decimate=4)
        self.check_mesh(mesh)
        self.assertLess(len(mesh.triangles), len(full.triangles))
        cli("mesh", "s1", "--decimate", "4", "-o", os.path.join(TMP, "cli4.ply"))
        self.assert_mesh_equal(mesh, read_ply(os.path.join(TMP, "cli4.ply")))

    def test_mesh_in_a_box(self):
        full = self.client.mesh("s1")
        lo, hi = full.vertices.min(axis=0), full.vertices.max(axis=0)
        box = (lo + (hi - lo) * 0.25, lo + (hi - lo) * 0.75)
        mesh = self.client.mesh("s1", bbox=box)
        self.check_mesh(mesh)
        self.assertLess(len(mesh.triangles), len(full.triangles))
        b = np.asarray(box, dtype=np.float32)
        self.assertTrue(((mesh.vertices >= b[0]) & (mesh.vertices <= b[1])).all())
        # a box far from the map: the server's single empty chunk
        empty = self.client.mesh("s1", bbox=((100, 100, 100), (101, 101, 101)))
        self.assertEqual([a.shape for a in empty], [(0, 3), (0, 3), (0, 3)])
        self.assertEqual([a.dtype for a in empty], [np.float32, np.float32, np.uint32])
        with self.assertRaises(sightline.InvalidArgument) as cm:
            self.client.mesh("s1", bbox=(hi, lo))
        self.assertIn("box", cm.exception.details)

    def test_write_ply_reads_back(self):
        mesh = self.client.mesh("s1", decimate=8)
        path = os.path.join(TMP, "ours.ply")
        sightline.write_ply(path, mesh)
        self.assert_mesh_equal(read_ply(path), mesh)

    # Errors

    def test_not_found_raises_the_clients_exception(self):
        calls = {
            "Sessions.Get": lambda: self.client.session(UNKNOWN),
            "Maps.GetStats": lambda: self.client.stats(UNKNOWN),
            "Maps.GetTrajectory": lambda: self.client.trajectory(UNKNOWN),
            "Maps.GetPoseAt": lambda: self.client.pose_at(UNKNOWN, 1.0),
            "Maps.GetMesh": lambda: self.client.mesh(UNKNOWN),
            "Poses.Subscribe": lambda: next(self.client.subscribe(UNKNOWN, timeout_s=10)),
        }
        for rpc, call in calls.items():
            with self.subTest(rpc=rpc):
                with self.assertRaises(sightline.NotFound) as cm:
                    call()
                e = cm.exception
                self.assertIsInstance(e, LookupError)
                self.assertEqual(e.code.name, "NOT_FOUND")
                self.assertEqual(e.rpc, rpc)
                self.assertEqual(e.details, f"no session named '{UNKNOWN}'")
                self.assertIn(f"no session named '{UNKNOWN}'", str(e))

    def test_unavailable_when_nothing_listens(self):
        with socket.socket() as s:  # a port that was free a moment ago
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        with sightline.Client(f"127.0.0.1:{port}", deadline_s=5) as client:
            start = time.monotonic()
            with self.assertRaises(sightline.Unavailable) as cm:
                client.list_sessions()
            self.assertLess(time.monotonic() - start, 5)
        self.assertIsInstance(cm.exception, ConnectionError)
        self.assertIn(f"127.0.0.1:{port}", str(cm.exception))

    def test_deadline_exceeded_waiting_for_poses(self):
        # s1 is open and idle: no pose comes, and the subscription's deadline runs out
        start = time.monotonic()
        with self.assertRaises(sightline.DeadlineExceeded) as cm:
            for _ in self.client.subscribe("s1", timeout_s=0.5):
                self.fail("s1 has no new poses")
        self.assertIsInstance(cm.exception, TimeoutError)
        self.assertEqual(cm.exception.code.name, "DEADLINE_EXCEEDED")
        self.assertLess(time.monotonic() - start, 5)

    # Live poses

    def test_subscribe_receives_live_poses_while_an_agent_streams(self):
        agent = self.start_agent("s2", "--frames", "60", "--rate", "10")
        try:
            self.wait_for_session("s2", agent)
            # ten at once: more than the server serves on one connection (8)
            subscriptions = [self.client.subscribe("s2", timeout_s=20) for _ in range(10)]
            try:
                received = []
                for pose in subscriptions[0]:
                    received.append(pose)
                    if len(received) == 3:
                        break
                others = [next(s) for s in subscriptions[1:]]
                self.assertIn("s2", [s.name for s in self.client.list_sessions()])
            finally:
                for s in subscriptions:
                    s.close()
            self.assertEqual(len(received), 3)
            self.assertIsNone(agent.poll(), "the agent finished before the live poses were read")
            self.assertEqual(agent.wait(timeout=60), 0)
        finally:
            if agent.poll() is None:
                agent.kill()
                agent.wait()
        seqs = [p.seq for p in received]
        self.assertEqual(seqs, sorted(set(seqs)))
        self.assertTrue(all(np.diff([p.capture_time_ns for p in received]) > 0))
        self.assertEqual(len({p.epoch for p in received}), 1)
        # the live poses are the ones the server stored
        traj = self.client.trajectory("s2")
        self.assertEqual(len(traj), 60)
        for pose in received + others:
            row = traj[traj["seq"] == pose.seq]
            self.assertEqual(len(row), 1)
            np.testing.assert_array_equal(
                pose.position, [row["tx"][0], row["ty"][0], row["tz"][0]])
            self.assertEqual(pose.capture_time_ns, int(row["capture_time_ns"][0]))
            self.assertEqual(pose.health.inliers, int(row["inliers"][0]))
            self.assertIsNone(pose.information)

    def test_closing_the_session_ends_the_subscription(self):
        agent = self.start_agent("s3", "--frames", "150", "--rate", "20")
        try:
            self.wait_for_session("s3", agent)
            with self.client.subscribe("s3", timeout_s=20) as poses:
                first = next(poses)  # the subscription is live on the server
                self.client.close_session("s3")
                start = time.monotonic()
                rest = list(poses)  # the poses committed before the close, then the end
                self.assertLess(time.monotonic() - start, 10)
            self.assertTrue(all(p.seq > first.seq for p in rest))
        finally:
            agent.kill()
            agent.wait()
        self.assertEqual(self.client.session("s3").state, "closed")
        with self.assertRaises(sightline.FailedPrecondition) as cm:
            next(self.client.subscribe("s3", timeout_s=10))
        self.assertIn("closed", cm.exception.details)

    def test_subscription_close_stops_iteration(self):
        poses = self.client.subscribe("s1", timeout_s=30)
        threading.Timer(0.3, poses.close).start()
        start = time.monotonic()
        self.assertEqual(list(poses), [])
        self.assertLess(time.monotonic() - start, 10)


if __name__ == "__main__":
    unittest.main(verbosity=2)
