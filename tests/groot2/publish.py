#!/usr/bin/env python3
"""Runs a tree of 40 nodes in the real BehaviorTree.CPP (PyPI `behaviortreepy` 0.1.4) with a Groot2Publisher
on a loopback port and a FileLogger, for tests/groot2.rs.

    publish.py PORT BTLOG TICKS [--wait] [--forever]

Builds the tree, sets four entries of the root blackboard (target="cup", count=3, speed=0.5, holding=true),
starts `Groot2Publisher(tree, PORT)` and `FileLogger(tree, BTLOG)`, prints `ready` on standard output, then
(with --wait) waits for a line on standard input, ticks the tree TICKS times every 20 ms (leaves answer from
a fixed pattern, so some fail, some succeed, some run for a tick; with --forever: until standard input
closes), halts it, prints `done`, keeps serving for 1.5 s and exits 0. Exit status 2 when behaviortreepy is
missing or built without Groot2.
"""

import sys
import threading
import time

try:
    import behaviortreepy as bt
except ImportError as e:
    print(f"behaviortreepy is not installed ({e}); python3 -m pip install behaviortreepy==0.1.4", flush=True)
    sys.exit(2)
if not getattr(bt, "GROOT2_AVAILABLE", False):
    print("this behaviortreepy has no Groot2Publisher", flush=True)
    sys.exit(2)

# 42 nodes: a main tree with a subtree instantiated twice, fallbacks, retries, inverters and a stateful
# action that stays RUNNING for one tick.
XML = """
<root BTCPP_format="4" main_tree_to_execute="MainTree">
  <BehaviorTree ID="MainTree">
    <Sequence name="main">
      <Fallback name="try0">
        <Sequence name="group0">
          <Check name="c0"/>
          <Work name="w0"/>
          <Inverter name="inv0"><Check name="c1"/></Inverter>
        </Sequence>
        <Work name="w1"/>
      </Fallback>
      <SubTree ID="Pick" name="pick_left"/>
      <ForceSuccess name="fs0">
        <Sequence name="group1">
          <Work name="w2"/>
          <Check name="c2"/>
          <Slow name="s0"/>
        </Sequence>
      </ForceSuccess>
      <SubTree ID="Pick" name="pick_right"/>
      <ForceSuccess name="fs1">
        <Fallback name="try1">
          <Check name="c3"/>
          <Check name="c4"/>
          <Sequence name="group2">
            <Work name="w3"/>
            <Work name="w4"/>
            <Inverter name="inv1"><Check name="c5"/></Inverter>
          </Sequence>
        </Fallback>
      </ForceSuccess>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="Pick">
    <ForceSuccess name="fs">
      <Sequence name="pick">
        <Fallback name="approach">
          <Check name="near"/>
          <Work name="drive"/>
        </Fallback>
        <RetryUntilSuccessful num_attempts="2" name="retry">
          <Check name="grasp"/>
        </RetryUntilSuccessful>
        <Work name="lift"/>
        <Slow name="carry"/>
      </Sequence>
    </ForceSuccess>
  </BehaviorTree>
</root>
"""


def main():
    port, log_path, ticks = int(sys.argv[1]), sys.argv[2], int(sys.argv[3])
    wait = "--wait" in sys.argv[4:]
    calls = {}

    def pattern(node, period):
        n = calls.get(node.name(), 0)
        calls[node.name()] = n + 1
        return n % period

    def check(node):
        return bt.NodeStatus.SUCCESS if pattern(node, 3) != 1 else bt.NodeStatus.FAILURE

    def work(node):
        return bt.NodeStatus.SUCCESS if pattern(node, 4) != 2 else bt.NodeStatus.FAILURE

    def slow_start(node):
        return bt.NodeStatus.RUNNING

    def slow_running(node):
        return bt.NodeStatus.SUCCESS

    factory = bt.BehaviorTreeFactory()
    factory.register_simple_condition("Check", check)
    factory.register_simple_action("Work", work)
    factory.register_simple_stateful_action("Slow", slow_start, slow_running, lambda node: None)
    tree = factory.create_tree_from_text(XML)
    bb = tree.root_blackboard()
    bb.set_string("target", "cup")
    bb.set_int("count", 3)
    bb.set_double("speed", 0.5)
    bb.set_bool("holding", True)
    publisher = bt.Groot2Publisher(tree, port)
    logger = bt.FileLogger(tree, log_path)
    print("ready", flush=True)
    if wait:
        sys.stdin.readline()
    if "--forever" in sys.argv[4:]:
        closed = threading.Event()
        threading.Thread(target=lambda: (sys.stdin.read(), closed.set()), daemon=True).start()
        while not closed.is_set():
            tree.tick_once()
            time.sleep(0.02)
    for _ in range(ticks):
        tree.tick_once()
        time.sleep(0.02)
    tree.halt_tree()
    print("done", flush=True)
    logger.flush()
    end = time.time() + 1.5
    while time.time() < end:
        time.sleep(0.05)
    del publisher


if __name__ == "__main__":
    main()
