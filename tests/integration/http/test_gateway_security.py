"""The HTTP gateway's authentication and tenant rules (run by test_http_security.sh).

Tenants a and b each own one session (map-a, map-b) made by their own agents. Every request
carries its own token; the expected answers are those of docs/security.md, the same as gRPC.
"""
import http.client
import json
import os
import re
import socket
import ssl
import subprocess
import time
import unittest
import urllib.error
import urllib.request

BASE = os.environ["SIGHTLINE_HTTPS"]
PORT = int(os.environ["SIGHTLINE_HTTP_PORT"])
CA = os.environ["SIGHTLINE_CA"]
TOKENS = os.environ["SIGHTLINE_TOKENS"]
SERVER = os.environ["SIGHTLINE_SERVER"]
DB = os.environ["SIGHTLINE_DB"]
TLS = ssl.create_default_context(cafile=CA)


def token(name):
    with open(os.path.join(TOKENS, name + ".token")) as f:
        return f.read().strip()


def call(path, tok=None, method="GET", body=None, headers=None):
    """(status, headers, parsed JSON or raw bytes)."""
    h = dict(headers or {})
    if tok:
        h["Authorization"] = "Bearer " + tok
    data = json.dumps(body).encode() if body is not None else None
    if data:
        h["Content-Type"] = "application/json"
    request = urllib.request.Request(BASE + path, data=data, headers=h, method=method)
    try:
        with urllib.request.urlopen(request, context=TLS, timeout=20) as r:
            status, hdrs, raw = r.status, r.headers, r.read()
    except urllib.error.HTTPError as e:
        status, hdrs, raw = e.code, e.headers, e.read()
    if hdrs.get("Content-Type") == "application/json":
        return status, hdrs, json.loads(raw)
    return status, hdrs, raw


SESSION_PATHS = ["/api/v1/sessions/{}", "/api/v1/sessions/{}/stats",
                 "/api/v1/sessions/{}/trajectory", "/api/v1/sessions/{}/pose?t=1",
                 "/api/v1/sessions/{}/mesh.ply", "/api/v1/sessions/{}/events"]


# What only a metrics token or an admin of tenant "default" sees: every tenant's load.
SERVER_WIDE = ["sightline_server_sessions", "sightline_pose_subscribers", "sightline_database_bytes",
               "sightline_database_commits_total", "sightline_http_requests_total"]


class GatewaySecurity(unittest.TestCase):
    def test_plain_http_is_not_served(self):
        conn = http.client.HTTPConnection("127.0.0.1", PORT, timeout=5)
        with self.assertRaises(Exception):
            conn.request("GET", "/api/v1/sessions")
            response = conn.getresponse()
            if response.status:
                raise AssertionError(f"plain HTTP answered {response.status}")

    def test_no_or_bad_token_is_unauthenticated(self):
        for tok in [None, "garbage", "slt_" + "0" * 64, token("viewer-a") + "x"]:
            for path in ["/api/v1/sessions", "/metrics"] + [p.format("map-a") for p in SESSION_PATHS]:
                status, headers, body = call(path, tok)
                self.assertEqual(status, 401, (path, tok and tok[:6]))
                self.assertEqual(body["code"], "UNAUTHENTICATED")
                self.assertTrue(headers["WWW-Authenticate"].startswith("Bearer"))
        # What needs no token: the viewer's files and the health check.
        self.assertEqual(call("/")[0], 200)
        self.assertEqual(call("/healthz")[0], 200)

    def test_a_tenant_sees_only_its_own(self):
        cross = 0
        for viewer, own, other in [("viewer-a", "map-a", "map-b"), ("viewer-b", "map-b", "map-a")]:
            tok = token(viewer)
            status, _, body = call("/api/v1/sessions", tok)
            self.assertEqual(status, 200)
            self.assertEqual([s["name"] for s in body["sessions"]], [own])
            for path in SESSION_PATHS:
                if "events" in path:
                    continue  # an open stream; checked below with the 404 only
                status, _, _ = call(path.format(own), tok)
                self.assertIn(status, (200, 416), path)  # 416: t=1 is before the first pose
                status, _, theirs = call(path.format(other), tok)
                status_missing, _, missing = call(path.format("no-such-map"), tok)
                cross += 1
                self.assertEqual((status, status_missing), (404, 404), path)
                # No existence oracle: the answer for another tenant's session is the answer
                # for a session that does not exist, name aside.
                self.assertEqual(theirs["error"].replace(other, "X"),
                                 missing["error"].replace("no-such-map", "X"))
                self.assertEqual(theirs["code"], missing["code"])
            status, _, _ = call(f"/api/v1/sessions/{other}/events", tok)
            self.assertEqual(status, 404)
            _, _, metrics = call("/metrics", tok)
            text = metrics.decode()
            self.assertIn(f'session="{own}"', text)
            self.assertNotIn(f'session="{other}"', text)
            for series in SERVER_WIDE:
                self.assertNotIn(series, text, viewer)
        print(f"\n  cross-tenant requests refused: {cross + 2} of {cross + 2}")

    def test_scopes(self):
        tok = token("robot-a")  # ingest only
        status, _, body = call("/api/v1/sessions", tok)
        self.assertEqual((status, body["code"]), (403, "PERMISSION_DENIED"))
        status, _, body = call("/api/v1/sessions/map-a/trajectory", tok)
        self.assertEqual((status, body["code"]), (403, "PERMISSION_DENIED"))
        status, _, body = call("/api/v1/sessions", token("admin-a"))
        self.assertEqual(status, 200)
        self.assertEqual([s["name"] for s in body["sessions"]], ["map-a"])

    def test_server_wide_metrics_need_the_metrics_scope(self):
        status, _, body = call("/metrics", token("admin-a"))
        self.assertEqual(status, 200)
        for series in SERVER_WIDE:
            self.assertNotIn(series, body.decode())
        status, _, body = call("/metrics", token("scraper"))
        self.assertEqual(status, 200)
        text = body.decode()
        for series in SERVER_WIDE:
            self.assertIn(series, text)
        counts = [float(line.split()[-1]) for line in text.splitlines()
                  if line.startswith("sightline_server_sessions{")]
        self.assertEqual(sum(counts), 2)  # map-a and map-b, of two tenants
        self.assertNotIn('session="', text)  # it reads no session
        status, _, body = call("/api/v1/sessions", token("scraper"))
        self.assertEqual((status, body["code"]), (403, "PERMISSION_DENIED"))

    def test_per_request_tokens_on_one_connection(self):
        conn = http.client.HTTPSConnection("localhost", PORT, context=TLS, timeout=10)
        toks = {"a": token("viewer-a"), "b": token("viewer-b")}
        leaks = 0
        for i in range(200):
            tenant = "ab"[i % 2]
            conn.request("GET", "/api/v1/sessions", headers={"Authorization": "Bearer " + toks[tenant]})
            r = conn.getresponse()
            names = [s["name"] for s in json.loads(r.read())["sessions"]]
            leaks += names != [f"map-{tenant}"]
        conn.close()
        self.assertEqual(leaks, 0)

    def test_cookie_sign_in(self):
        status, _, body = call("/api/v1/login", method="POST", body={"token": "garbage"})
        self.assertEqual(status, 401)
        status, headers, body = call("/api/v1/login", method="POST", body={"token": token("viewer-b")})
        self.assertEqual(status, 200)
        self.assertEqual(body["tenant"], "b")
        cookie = headers["Set-Cookie"]
        for attribute in ["HttpOnly", "Secure", "SameSite=Strict"]:
            self.assertIn(attribute, cookie)
        pair = cookie.split(";")[0]
        status, _, body = call("/api/v1/sessions", headers={"Cookie": "theme=dark; " + pair})
        self.assertEqual([s["name"] for s in body["sessions"]], ["map-b"])
        status, _, _ = call("/api/v1/sessions/map-a", headers={"Cookie": pair})
        self.assertEqual(status, 404)

    def test_sign_in_attempts_are_rate_limited(self):
        # Named to run after test_cookie_sign_in (unittest sorts by name); the bucket holds 20
        # attempts per address and refills at 2 per second.
        answers = [call("/api/v1/login", method="POST", body={"token": "garbage"}) for _ in range(30)]
        statuses = [status for status, _, _ in answers]
        self.assertIn(401, statuses)
        limited = [(h, b) for status, h, b in answers if status == 429]
        self.assertTrue(limited, statuses)
        self.assertEqual(limited[0][0]["Retry-After"], "1")
        self.assertEqual(limited[0][1]["code"], "RESOURCE_EXHAUSTED")
        time.sleep(1.5)  # some attempts come back
        status, _, _ = call("/api/v1/login", method="POST", body={"token": token("viewer-b")})
        self.assertEqual(status, 200)

    def test_tls12_takes_only_aead_suites(self):
        host = "localhost"
        def handshake(ciphers):
            context = ssl.create_default_context(cafile=CA)
            context.maximum_version = ssl.TLSVersion.TLSv1_2
            context.set_ciphers(ciphers)
            with socket.create_connection((host, PORT), timeout=10) as raw:
                with context.wrap_socket(raw, server_hostname=host) as tls:
                    return tls.cipher()[0]
        self.assertIn("GCM", handshake("ECDHE+AESGCM"))
        for legacy in ["ECDHE+AES+SHA1:@SECLEVEL=0", "AES128-SHA:AES256-SHA:@SECLEVEL=0",
                       "ECDHE+AES+SHA256:!AESGCM:@SECLEVEL=0"]:
            with self.assertRaises(ssl.SSLError, msg=legacy):
                handshake(legacy)

    def test_a_time_beyond_int64_nanoseconds_is_refused(self):
        for t in ["1e300", "-1e300", "9.3e9"]:
            status, _, body = call("/api/v1/sessions/map-a/pose?t=" + t, token("viewer-a"))
            self.assertEqual(status, 400, t)
            self.assertEqual(body["code"], "INVALID_ARGUMENT")

    def test_revoked_token_ends_a_live_stream(self):
        tok = token("viewer-a2")
        request = urllib.request.Request(BASE + "/api/v1/sessions/map-a/events",
                                         headers={"Authorization": "Bearer " + tok})
        listing = subprocess.run([SERVER, "tokens", "list", "--db", DB], check=True,
                                 capture_output=True, text=True).stdout
        token_id = next(line.split()[0] for line in listing.splitlines()
                        if re.search(r"\sviewer-a2\s", line))
        with urllib.request.urlopen(request, context=TLS, timeout=30) as stream:
            self.assertEqual(stream.status, 200)
            stream.readline()
            subprocess.run([SERVER, "tokens", "revoke", "--db", DB, token_id], check=True,
                           capture_output=True)
            revoked_at = time.time()
            error = None
            for raw in stream:
                line = raw.decode().strip()
                if line == "event: revoked":
                    error = json.loads(stream.readline().decode()[6:])
                    break
            took = time.time() - revoked_at
        self.assertIsNotNone(error, "the stream ended without a revoked event")
        self.assertEqual(error["code"], "UNAUTHENTICATED")
        self.assertLess(took, 6.0)
        print(f"\n  revoked token: its event stream ended after {took:.1f} s")
        self.assertEqual(call("/api/v1/sessions", tok)[0], 401)


if __name__ == "__main__":
    unittest.main()
