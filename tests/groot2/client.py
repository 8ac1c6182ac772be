#!/usr/bin/env python3
"""A minimal Groot2 client written from BehaviorTree.CPP's loggers/groot2_protocol.h alone (PyPI pyzmq, a REQ
socket), for tests/groot2.rs to check BT Builder's server without BT Builder's own client.

    client.py PORT SECONDS

Asks FULLTREE, STATUS, TOGGLE_RECORDING start, then polls GET_TRANSITIONS every 20 ms for SECONDS, then
STATUS, BLACKBOARD "Main", HOOKS_DUMP and three malformed requests, and prints one JSON object:
    {"xml", "tree_id", "status_before": [[uid, byte]...], "start_us", "transitions": [[us, uid, status]...],
     "status_after": [...], "blackboard": hex, "hooks": text, "bad_header": [frames], "unknown_type": [frames],
     "no_payload": [frames]}
Prints `recording` on standard error once recording is on. Exit status 1 on a reply that breaks the
protocol (the reason on standard error), 2 when pyzmq is missing.
"""

import json
import random
import struct
import sys
import time

try:
    import zmq
except ImportError as e:
    print(f"pyzmq is not installed ({e}); python3 -m pip install pyzmq", file=sys.stderr)
    sys.exit(2)

PROTOCOL = 2


class Broken(Exception):
    pass


def main():
    port, seconds = int(sys.argv[1]), float(sys.argv[2])
    ctx = zmq.Context()
    sock = ctx.socket(zmq.REQ)
    sock.setsockopt(zmq.RCVTIMEO, 3000)
    sock.setsockopt(zmq.LINGER, 0)
    sock.connect(f"tcp://127.0.0.1:{port}")
    tree_ids = set()

    def request(kind, payload=None, raw_header=None):
        uid = random.getrandbits(32)
        header = raw_header if raw_header is not None else struct.pack("<BBI", PROTOCOL, ord(kind), uid)
        sock.send_multipart([header] if payload is None else [header, payload])
        frames = sock.recv_multipart()
        if raw_header is not None:
            return frames
        if frames[0] == b"error":
            raise Broken(f"{kind}: error reply {frames!r}")
        if len(frames[0]) != 22:
            raise Broken(f"{kind}: reply header of {len(frames[0])} bytes")
        protocol, rtype, rid = struct.unpack("<BBI", frames[0][:6])
        if protocol != PROTOCOL or rtype != ord(kind) or rid != uid:
            raise Broken(f"{kind}: reply header {frames[0][:6].hex()} does not echo the request")
        tree_ids.add(frames[0][6:22].hex())
        return frames[1:]

    def statuses(payload):
        if len(payload) % 3:
            raise Broken(f"status payload of {len(payload)} bytes")
        return [list(struct.unpack("<HB", payload[i:i + 3])) for i in range(0, len(payload), 3)]

    out = {}
    (xml,) = request("T")
    out["xml"] = xml.decode("utf-8")
    (st,) = request("S")
    out["status_before"] = statuses(st)
    (start,) = request("r", b"start")
    out["start_us"] = int(start.decode())
    print("recording", file=sys.stderr, flush=True)
    transitions = []
    end = time.time() + seconds
    while time.time() < end:
        (payload,) = request("t")
        if len(payload) % 9:
            raise Broken(f"transitions payload of {len(payload)} bytes")
        for i in range(0, len(payload), 9):
            us = int.from_bytes(payload[i:i + 6], "little")
            uid, status = struct.unpack("<HB", payload[i + 6:i + 9])
            transitions.append([us, uid, status])
        time.sleep(0.02)
    out["transitions"] = transitions
    (st,) = request("S")
    out["status_after"] = statuses(st)
    (bb,) = request("B", b"Main")
    out["blackboard"] = bb.hex()
    (hooks,) = request("D")
    out["hooks"] = hooks.decode()
    out["bad_header"] = [f.decode("latin-1") for f in request(None, raw_header=b"\x02T\x00\x00\x00")]
    out["unknown_type"] = [f.decode("latin-1") for f in request(None, raw_header=struct.pack("<BBI", PROTOCOL, ord("Q"), 7))]
    out["no_payload"] = [f.decode("latin-1") for f in request(None, raw_header=struct.pack("<BBI", PROTOCOL, ord("r"), 8))]
    if len(tree_ids) != 1:
        raise Broken(f"the tree id changed: {sorted(tree_ids)}")
    out["tree_id"] = tree_ids.pop()
    print(json.dumps(out))


if __name__ == "__main__":
    try:
        main()
    except Broken as e:
        print(f"protocol broken: {e}", file=sys.stderr)
        sys.exit(1)
    except zmq.error.Again:
        print("no reply within 3 s", file=sys.stderr)
        sys.exit(1)
