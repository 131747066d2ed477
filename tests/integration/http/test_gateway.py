"""The HTTP gateway against a real server fed by a real agent (run by test_http_gateway.sh).

Everything is checked against an independent answer: JSON against the CLI's gRPC output, PLY
against `sightline mesh`, /metrics through prometheus_client's own parser, live events against
the order the agent sends its frames.
"""
import json
import os
import struct
import subprocess
import time
import unittest
import urllib.error
import urllib.request

from prometheus_client.parser import text_string_to_metric_families

HTTP = os.environ["SIGHTLINE_HTTP"]
GRPC = os.environ["SIGHTLINE_GRPC"]
CLI = os.environ["SIGHTLINE_CLI"]
AGENT_PID = int(os.environ["SIGHTLINE_AGENT_PID"])
DB = os.environ["SIGHTLINE_DB"]
WEB_ROOT = os.environ["SIGHTLINE_WEB_ROOT"]
TMP = os.environ["SIGHTLINE_TMP"]
FRAMES = 60


def get(path, timeout=30):
    """(status, headers, body bytes) of GET path, errors included."""
    try:
        with urllib.request.urlopen(HTTP + path, timeout=timeout) as r:
            return r.status, r.headers, r.read()
    except urllib.error.HTTPError as e:
        return e.code, e.headers, e.read()


def get_json(path):
    status, headers, body = get(path)
    return status, headers.get("Content-Type"), json.loads(body)


def agent_running():
    try:
        os.kill(AGENT_PID, 0)
    except ProcessLookupError:
        return False
    # A zombie (exited, not yet reaped by the shell) counts as finished.
    with open(f"/proc/{AGENT_PID}/stat") as f:
        return f.read().split(")")[-1].split()[0] != "Z"


def cli(*args):
    return subprocess.run([CLI, *args, "--server", GRPC], check=True, capture_output=True,
                          text=True).stdout


def ply_counts(data):
    """(vertices, faces, format) from a PLY header."""
    header = data[: data.index(b"end_header\n")].decode()
    counts = {}
    fmt = None
    for line in header.splitlines():
        words = line.split()
        if words[:1] == ["element"]:
            counts[words[1]] = int(words[2])
        if words[:1] == ["format"]:
            fmt = words[1]
    return counts.get("vertex", 0), counts.get("face", 0), fmt


def wait_finished(timeout=120):
    end = time.time() + timeout
    while agent_running() and time.time() < end:
        time.sleep(0.2)
    # The agent exits once every frame is acknowledged, i.e. committed.
    status, _, session = get_json("/api/v1/sessions/live")
    return session


class T1LiveEvents(unittest.TestCase):
    """First, while the agent is still streaming."""

    def test_events_arrive_in_order_while_the_agent_streams(self):
        end = time.time() + 30
        while time.time() < end:
            status, _, body = get_json("/api/v1/sessions")
            if any(s["name"] == "live" for s in body["sessions"]):
                break
            time.sleep(0.1)
        else:
            self.fail("the session never appeared in /api/v1/sessions")
        self.assertTrue(agent_running(), "the agent finished before the events could be watched")
        poses, stats = [], 0
        with urllib.request.urlopen(HTTP + "/api/v1/sessions/live/events", timeout=30) as r:
            self.assertEqual(r.headers.get("Content-Type"), "text/event-stream")
            event = None
            for raw in r:
                line = raw.decode().rstrip("\n")
                if line.startswith("event: "):
                    event = line[7:]
                elif line.startswith("data: ") and event == "pose":
                    poses.append(json.loads(line[6:]))
                elif line.startswith("data: ") and event == "stats":
                    stats += 1
                    self.assertIn("frames_received", json.loads(line[6:]))
                if len(poses) >= 5 and stats >= 1:
                    break
        seqs = [p["seq"] for p in poses]
        self.assertEqual(seqs, sorted(set(seqs)), "live poses out of order or repeated")
        for p in poses:
            self.assertEqual(len(p["position"]), 3)
            self.assertAlmostEqual(sum(q * q for q in p["quaternion"]), 1.0, places=9)
            self.assertIn("inlier_ratio", p["health"])
            if p["seq"] > 1:  # the first frame is the reference: nothing was registered
                self.assertGreater(p["health"]["samples"], 0)


class T2Queries(unittest.TestCase):
    """Then, once every frame is stored."""

    @classmethod
    def setUpClass(cls):
        cls.session = wait_finished()
        cls.assertFalse(cls, agent_running())

    def test_session_and_list(self):
        status, ctype, s = get_json("/api/v1/sessions/live")
        self.assertEqual((status, ctype), (200, "application/json"))
        self.assertEqual(s["name"], "live")
        self.assertEqual(s["state"], "open")
        self.assertEqual(s["stats"]["frames_received"], FRAMES)
        self.assertEqual(s["sensor"]["camera"]["width"], 64)
        _, _, listed = get_json("/api/v1/sessions")
        self.assertEqual([x["name"] for x in listed["sessions"]], ["live"])
        # The same statistics as gRPC Maps.GetStats, through the CLI.
        shown = cli("sessions", "show", "live")
        self.assertIn(f"{FRAMES}", shown)

    def test_trajectory_equals_grpc(self):
        status, _, t = get_json("/api/v1/sessions/live/trajectory")
        self.assertEqual(status, 200)
        poses = t["poses"]
        self.assertEqual([p["seq"] for p in poses], list(range(1, FRAMES + 1)))
        tum = [list(map(float, line.split())) for line in cli(
            "trajectory", "live", "--format", "tum", "-o", "-").splitlines() if line and line[0] != "#"]
        self.assertEqual(len(tum), FRAMES)
        for p, row in zip(poses, tum):
            self.assertAlmostEqual(p["t"], row[0], places=6)
            for a, b in zip(p["position"], row[1:4]):
                self.assertAlmostEqual(a, b, places=6)
            w, x, y, z = p["quaternion"]
            for a, b in zip((x, y, z, w), row[4:8]):
                self.assertAlmostEqual(abs(a), abs(b), places=6)
        # A time window.
        t0, t1 = poses[10]["capture_time_ns"], poses[19]["capture_time_ns"]
        _, _, w = get_json(f"/api/v1/sessions/live/trajectory?start_ns={t0}&end_ns={t1}")
        self.assertEqual([p["seq"] for p in w["poses"]], list(range(11, 21)))
        _, _, info = get_json("/api/v1/sessions/live/trajectory?information=1")
        self.assertEqual(len(info["poses"][1]["information"]), 36)

    def test_pose_at_time_interpolates(self):
        _, _, t = get_json("/api/v1/sessions/live/trajectory")
        a, b = t["poses"][20], t["poses"][21]
        mid = (a["capture_time_ns"] + b["capture_time_ns"]) // 2
        status, _, p = get_json(f"/api/v1/sessions/live/pose?t_ns={mid}")
        self.assertEqual(status, 200)
        self.assertEqual((p["before_seq"], p["after_seq"]), (a["seq"], b["seq"]))
        s = (mid - a["capture_time_ns"]) / (b["capture_time_ns"] - a["capture_time_ns"])
        for k in range(3):
            self.assertAlmostEqual(p["position"][k],
                                   (1 - s) * a["position"][k] + s * b["position"][k], places=9)
        status, _, p2 = get_json(f"/api/v1/sessions/live/pose?t={mid * 1e-9}")
        self.assertEqual(status, 200)
        self.assertAlmostEqual(p2["position"][0], p["position"][0], places=6)
        status, _, e = get_json(f"/api/v1/sessions/live/pose?t_ns={a['capture_time_ns'] - 10**12}")
        self.assertEqual((status, e["code"]), (416, "OUT_OF_RANGE"))
        self.assertIn("before the first", e["error"])

    def test_mesh_ply_equals_grpc(self):
        # The keyframe meshes are what stats.mesh_triangles counts; the default is the fused
        # surface, one sheet where they overlap.
        status, headers, ply = get("/api/v1/sessions/live/mesh.ply?kind=keyframes")
        self.assertEqual(status, 200)
        v, f, fmt = ply_counts(ply)
        self.assertEqual(fmt, "binary_little_endian")
        self.assertGreater(f, 1000)
        self.assertEqual(int(headers["X-Sightline-Triangles"]), f)
        _, _, s = get_json("/api/v1/sessions/live")
        self.assertEqual(s["stats"]["mesh_triangles"], f)
        _, _, fused = get("/api/v1/sessions/live/mesh.ply")
        self.assertGreater(ply_counts(fused)[1], 1000)
        self.assertNotEqual(ply_counts(fused)[1], f)
        status, _, e = get_json("/api/v1/sessions/live/mesh.ply?kind=other")
        self.assertEqual((status, e["code"]), (400, "INVALID_ARGUMENT"))
        # Binary body size: vertices (x y z nx ny nz float32) and faces (uchar + 3 int32).
        body = ply[ply.index(b"end_header\n") + len(b"end_header\n"):]
        self.assertEqual(len(body), v * 24 + f * 13)
        first_face = struct.unpack_from("<Biii", body, v * 24)
        self.assertEqual(first_face[0], 3)
        self.assertTrue(all(0 <= i < v for i in first_face[1:]))
        # Box and decimation agree with the gRPC Maps.GetMesh the CLI uses.
        box = "-0.5,-1,0,0.5,1,3"
        _, h2, cropped = get(f"/api/v1/sessions/live/mesh.ply?box={box}&decimate=2")
        out = os.path.join(TMP, "cli.ply")
        cli("mesh", "live", "--bbox", box, "--decimate", "2", "-o", out)
        with open(out, "rb") as fh:
            _, cli_faces, _ = ply_counts(fh.read())
        _, http_faces, _ = ply_counts(cropped)
        self.assertEqual(http_faces, cli_faces)
        self.assertLess(http_faces, f)
        _, _, ascii_ply = get("/api/v1/sessions/live/mesh.ply?format=ascii&decimate=8")
        self.assertEqual(ply_counts(ascii_ply)[2], "ascii")

    def test_metrics_parse_and_agree(self):
        status, headers, body = get("/metrics")
        self.assertEqual(status, 200)
        self.assertTrue(headers["Content-Type"].startswith("text/plain; version=0.0.4"))
        families = {f.name: f for f in text_string_to_metric_families(body.decode())}
        for name in ["sightline_sessions", "sightline_pose_subscribers", "sightline_database_bytes",
                     "sightline_database_commit_seconds", "sightline_session_frames_received",
                     "sightline_session_frames_registered", "sightline_session_frames_dropped",
                     "sightline_session_icp_milliseconds", "sightline_session_icp_iterations",
                     "sightline_session_last_inlier_ratio", "sightline_session_last_min_eigen_ratio",
                     "sightline_session_queue_depth"]:
            self.assertIn(name, families)

        def value(family, sample_name, **labels):
            for s in families[family].samples:
                if s.name == sample_name and all(s.labels.get(k) == v for k, v in labels.items()):
                    return s.value
            self.fail(f"no sample {sample_name} {labels}")

        _, _, s = get_json("/api/v1/sessions/live")
        st = s["stats"]
        self.assertEqual(value("sightline_session_frames_received",
                               "sightline_session_frames_received_total", session="live"), FRAMES)
        self.assertEqual(value("sightline_session_frames_registered",
                               "sightline_session_frames_registered_total", session="live"),
                         st["frames_registered"])
        self.assertEqual(value("sightline_session_icp_iterations",
                               "sightline_session_icp_iterations_total", session="live"),
                         st["icp_iterations_total"])
        self.assertGreater(st["icp_iterations_total"], FRAMES)
        ratio = value("sightline_session_last_inlier_ratio", "sightline_session_last_inlier_ratio",
                      session="live")
        self.assertTrue(0.3 < ratio <= 1.0, ratio)
        self.assertEqual(value("sightline_sessions", "sightline_sessions", state="open"), 1)
        commits = value("sightline_database_commit_seconds",
                        "sightline_database_commit_seconds_count")
        self.assertGreater(commits, 0)
        self.assertEqual(value("sightline_database_commit_seconds",
                               "sightline_database_commit_seconds_bucket", le="+Inf"), commits)
        size = os.path.getsize(DB) + (os.path.getsize(DB + "-wal") if os.path.exists(DB + "-wal") else 0)
        reported = value("sightline_database_bytes", "sightline_database_bytes")
        self.assertLess(abs(reported - size), 0.5 * size + 65536)

    def test_viewer_files_are_served(self):
        status, headers, page = get("/")
        self.assertEqual(status, 200)
        self.assertIn(b"Sightline viewer", page)
        status, headers, js = get("/viewer.js")
        self.assertEqual(status, 200)
        with open(os.path.join(WEB_ROOT, "viewer.js"), "rb") as fh:
            self.assertEqual(js, fh.read())

    def test_errors_are_json_with_codes(self):
        cases = [
            ("/api/v1/sessions/nope", 404, "NOT_FOUND"),
            ("/api/v1/sessions/nope/trajectory", 404, "NOT_FOUND"),
            ("/api/v1/sessions/nope/events", 404, "NOT_FOUND"),
            ("/api/v1/sessions/nope/mesh.ply", 404, "NOT_FOUND"),
            ("/api/v1/sessions/live/trajectory?start_ns=abc", 400, "INVALID_ARGUMENT"),
            ("/api/v1/sessions/live/pose", 400, "INVALID_ARGUMENT"),
            ("/api/v1/sessions/live/pose?t=nan", 400, "INVALID_ARGUMENT"),
            ("/api/v1/sessions/live/mesh.ply?box=1,2,3", 400, "INVALID_ARGUMENT"),
            ("/api/v1/sessions/live/mesh.ply?box=1,1,1,0,0,0", 400, "INVALID_ARGUMENT"),
            ("/api/v1/sessions/live/mesh.ply?decimate=-1", 400, "INVALID_ARGUMENT"),
            ("/api/v1/sessions/live/mesh.ply?format=obj", 400, "INVALID_ARGUMENT"),
        ]
        for path, want_status, want_code in cases:
            status, headers, body = get(path)
            self.assertEqual(status, want_status, path)
            self.assertEqual(headers.get("Content-Type"), "application/json", path)
            self.assertEqual(json.loads(body)["code"], want_code, path)
        # Nothing stored was touched by the bad requests.
        _, _, s = get_json("/api/v1/sessions/live")
        self.assertEqual(s["stats"]["frames_received"], FRAMES)


if __name__ == "__main__":
    unittest.main()
