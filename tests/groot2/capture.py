#!/usr/bin/env python3
"""Captures real Groot2 replies from BehaviorTree.CPP (PyPI behaviortreepy 0.1.4) with pyzmq, for the kept
fuzz corpus of the `groot2` target (app/fuzzing.rs):

    python3 tests/groot2/capture.py tests/groot2/replies && cp tests/groot2/replies/* fuzz/corpus/groot2/

Runs tests/groot2/publish.py's tree (42 nodes) with a Groot2Publisher on a free loopback port, ticks it and
asks FULLTREE, STATUS, TOGGLE_RECORDING start, GET_TRANSITIONS, BLACKBOARD, HOOK_INSERT, HOOKS_DUMP,
HOOK_REMOVE and REMOVE_ALL_HOOKS. Each reply is written as one file: its header frame, then its payload
frame (the fuzz entry's format), named by the SHA-1 of the bytes like the rest of the corpus. The FULLTREE
reply is cut to 1 KB, as the corpus keeps no longer inputs; so that a whole tree is in the corpus too, a
7-node tree's FULLTREE reply is also kept with its <TreeNodesModel> (BT.CPP's built-in models) left out.
"""

import hashlib
import importlib.util
import os
import random
import socket
import struct
import sys

import behaviortreepy as bt
import zmq

here = os.path.dirname(os.path.abspath(__file__))
spec = importlib.util.spec_from_file_location("publish", os.path.join(here, "publish.py"))
publish = importlib.util.module_from_spec(spec)
spec.loader.exec_module(publish)


def free_port():
    while True:
        s = socket.socket()
        s.bind(("127.0.0.1", 0))
        p = s.getsockname()[1]
        s.close()
        t = socket.socket()
        try:
            t.bind(("127.0.0.1", p + 1))
            return p
        except OSError:
            pass
        finally:
            t.close()


def main():
    out_dir = sys.argv[1]
    os.makedirs(out_dir, exist_ok=True)
    factory = bt.BehaviorTreeFactory()
    factory.register_simple_condition("Check", lambda n: bt.NodeStatus.SUCCESS)
    factory.register_simple_action("Work", lambda n: bt.NodeStatus.FAILURE)
    factory.register_simple_stateful_action(
        "Slow", lambda n: bt.NodeStatus.RUNNING, lambda n: bt.NodeStatus.SUCCESS, lambda n: None)
    tree = factory.create_tree_from_text(publish.XML)
    bb = tree.root_blackboard()
    bb.set_string("target", "cup")
    bb.set_int("count", 3)
    bb.set_double("speed", 0.5)
    bb.set_bool("holding", True)
    port = free_port()
    pub = bt.Groot2Publisher(tree, port)
    sock = zmq.Context().socket(zmq.REQ)
    sock.setsockopt(zmq.RCVTIMEO, 3000)
    sock.connect(f"tcp://127.0.0.1:{port}")

    def ask(kind, payload=None, limit=1024, strip_models=False):
        header = struct.pack("<BBI", 2, ord(kind), random.getrandbits(32))
        sock.send_multipart([header] if payload is None else [header, payload])
        data = b"".join(sock.recv_multipart())
        if strip_models:
            a, b = data.index(b"    <TreeNodesModel>"), data.index(b"</TreeNodesModel>\n")
            data = data[:a] + data[b + len(b"</TreeNodesModel>\n"):]
        data = data[:limit]
        name = hashlib.sha1(data).hexdigest()
        with open(os.path.join(out_dir, name), "wb") as f:
            f.write(data)
        print(kind, len(data), name)

    ask("T")
    ask("S")
    ask("r", b"start")
    for _ in range(3):
        tree.tick_once()
    ask("S")
    ask("t")
    ask("B", b"MainTree;pick_left;pick_right")
    ask("I", b'{"enabled":true,"uid":12,"mode":0,"once":false,"desired_status":"SKIPPED","position":0}')
    ask("D")
    ask("R", b'{"uid":12,"position":0}')
    ask("A")
    del pub
    sock.close()

    small = factory.create_tree_from_text("""
<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main"><Sequence name="seq"><Work name="a1"/><SubTree ID="Sub" name="subby"/>
    <Work name="a2"/></Sequence></BehaviorTree>
  <BehaviorTree ID="Sub"><Fallback><Check name="b1"/><Work name="a3"/></Fallback></BehaviorTree>
</root>""")
    port = free_port()
    pub = bt.Groot2Publisher(small, port)
    sock = zmq.Context().socket(zmq.REQ)
    sock.setsockopt(zmq.RCVTIMEO, 3000)
    sock.connect(f"tcp://127.0.0.1:{port}")
    ask("T", strip_models=True)
    ask("B", b"Main;subby")
    del pub


if __name__ == "__main__":
    main()
