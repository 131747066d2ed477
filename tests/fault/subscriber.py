#!/usr/bin/env python3
"""A live pose subscriber for the fault tests (docs/reliability-tests.md).

  subscriber.py MODE ADDRESS SESSION OUT_FILE [SECONDS]
    normal  reads every pose as it comes
    slow    reads one pose every 0.2 s
    stuck   subscribes and never reads for SECONDS, then drains what is buffered
Writes "poses N last_seq S status CODE" to OUT_FILE when the stream ends (or after SECONDS for
normal/slow: then status is "open"). Stubs: $SIGHTLINE_STUBS (python -m sightline.stubs).
The channel has BDP probing off, so a reader that stops lets the 64 KiB window fill quickly.
"""
import os
import sys
import threading
import time

sys.path.insert(0, os.environ["SIGHTLINE_STUBS"])
import grpc  # noqa: E402
from sightline.v1 import poses_pb2, poses_pb2_grpc  # noqa: E402


def main():
    mode, address, session, out = sys.argv[1:5]
    seconds = float(sys.argv[5]) if len(sys.argv) > 5 else 60
    channel = grpc.insecure_channel(address, options=[("grpc.http2.bdp_probe", 0)])
    stub = poses_pb2_grpc.PosesStub(channel)
    call = stub.Subscribe(poses_pb2.SubscribeRequest(session=session))
    state = {"n": 0, "last": 0, "status": "open"}

    def reader():
        try:
            for pose in call:
                state["n"] += 1
                state["last"] = pose.seq
                if mode == "slow":
                    time.sleep(0.2)
            state["status"] = "OK"
        except grpc.RpcError as e:
            state["status"] = e.code().name

    if mode == "stuck":
        time.sleep(seconds)
        reader()
    else:
        t = threading.Thread(target=reader, daemon=True)
        t.start()
        t.join(seconds)
    with open(out + ".tmp", "w") as f:
        f.write("poses %d last_seq %d status %s\n" % (state["n"], state["last"], state["status"]))
    os.rename(out + ".tmp", out)
    os._exit(0)


if __name__ == "__main__":
    main()
