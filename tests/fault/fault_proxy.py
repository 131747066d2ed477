#!/usr/bin/env python3
"""A TCP proxy for the link-loss tests (docs/reliability-tests.md).

  fault_proxy.py LISTEN_PORT_FILE UPSTREAM_HOST:PORT MODE_FILE

Listens on 127.0.0.1:0 (writes the port to LISTEN_PORT_FILE) and forwards to UPSTREAM. The mode
is read from MODE_FILE every 50 ms:
  pass       forward both ways
  blackhole  every open connection goes dead: bytes are read and discarded both ways, and no
             FIN or RST is ever sent (a robot in a radio dead zone); new connections are
             accepted and treated the same. They stay dead after the mode returns to pass.
  rst        every open connection is reset (SO_LINGER 0) on both sides; new ones too
Events go to stdout, one line each, with time.time() stamps: "blackhole T last_to_server T0".
"""
import os
import socket
import struct
import sys
import threading
import time

lock = threading.Lock()
conns = []  # [client, upstream, state] with state "pass" | "dead" | "closed"
last_to_server = 0.0
mode = "pass"


def say(text):
    print("%.3f %s" % (time.time(), text), flush=True)


def reset(sock):
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
        sock.close()
    except OSError:
        pass


def pump(conn, src, dst, to_server):
    global last_to_server
    while True:
        try:
            data = src.recv(65536)
        except OSError:
            data = b""
        with lock:
            state = conn[2]
        if data and state == "pass":
            try:
                dst.sendall(data)  # outside the lock: a slow reader must not stall the others
                if to_server:
                    last_to_server = time.time()
                continue
            except OSError:
                pass
        elif data:
            continue  # dead: discard, keep both sockets open
        with lock:
            if conn[2] == "pass":  # a real end: pass it on
                conn[2] = "closed"
                for s in (src, dst):
                    try:
                        s.shutdown(socket.SHUT_RDWR)
                    except OSError:
                        pass
            return


def accept_loop(listener, upstream):
    while True:
        client, _ = listener.accept()
        with lock:
            current = mode
        if current == "rst":
            reset(client)
            continue
        if current == "blackhole":
            conn = [client, None, "dead"]
            with lock:
                conns.append(conn)
            threading.Thread(target=pump, args=(conn, client, None, True), daemon=True).start()
            continue
        try:
            up = socket.create_connection(upstream)
        except OSError:
            reset(client)
            continue
        conn = [client, up, "pass"]
        with lock:
            conns.append(conn)
        threading.Thread(target=pump, args=(conn, client, up, True), daemon=True).start()
        threading.Thread(target=pump, args=(conn, up, client, False), daemon=True).start()


def main():
    global mode
    port_file, upstream_text, mode_file = sys.argv[1:4]
    host, port = upstream_text.rsplit(":", 1)
    listener = socket.socket()
    listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    listener.bind(("127.0.0.1", 0))
    listener.listen(64)
    with open(port_file + ".tmp", "w") as f:
        f.write(str(listener.getsockname()[1]))
    os.rename(port_file + ".tmp", port_file)
    threading.Thread(target=accept_loop, args=(listener, (host, int(port))), daemon=True).start()
    say("listening %d" % listener.getsockname()[1])
    while True:
        try:
            with open(mode_file) as f:
                wanted = f.read().strip() or "pass"
        except OSError:
            wanted = "pass"
        if wanted != mode:
            with lock:
                mode = wanted
                if mode == "blackhole":
                    for c in conns:
                        if c[2] == "pass":
                            c[2] = "dead"
                    say("blackhole last_to_server %.3f" % last_to_server)
                elif mode == "rst":
                    for c in conns:
                        if c[2] != "closed":
                            c[2] = "closed"
                            for s in c[:2]:
                                if s:
                                    reset(s)
                    say("rst")
                else:
                    say("pass")
        time.sleep(0.05)


if __name__ == "__main__":
    main()
