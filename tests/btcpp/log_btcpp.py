#!/usr/bin/env python3
"""Ticks a BehaviorTree.CPP tree of 40 nodes in the real BehaviorTree.CPP (PyPI `behaviortreepy` 0.1.4) with
a `FileLogger` attached, and reports what BT.CPP itself saw, for tests/btlog.rs to compare with what
`bt-builder log` reads from the .btlog file.

Usage: log_btcpp.py OUT.btlog REPORT.json

The tree has two instances of one subtree (one named, one not, so both of BT.CPP's path rules show up), a
subtree inside a subtree, nodes with and without `name` attributes, a Fallback whose first children fail,
stateful actions that stay RUNNING for a few ticks, an Inverter, a RetryUntilSuccessful whose child fails
twice, and a node skipped by `_skipIf` (BT.CPP 4.8 returns SKIPPED for it without changing its status, so
its loggers record no transition for it).

While it ticks, a `StdCoutLogger` prints every transition BT.CPP's loggers are told about (name, previous and
new status) on standard output, in the same order the FileLogger gets them; the leaves record their own
uid, full path and name each time they run. REPORT.json holds:
    {"status": final status, "ticks": n, "leaf_calls": [[uid, full_path, name], ...]}
Exit status 2 means behaviortreepy is not installed.
"""

import json
import sys

try:
    import behaviortreepy as bt
except ImportError as e:
    print(f"behaviortreepy is not installed ({e}); install it with: python3 -m pip install behaviortreepy==0.1.4",
          file=sys.stderr)
    sys.exit(2)

XML = """
<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Sequence name="main_seq">
      <Fallback name="try0">
        <Check name="c_fail0"/>
        <Check name="c_fail1"/>
        <Sequence name="group0">
          <Work name="w_a"/>
          <Check name="c_ok0"/>
        </Sequence>
      </Fallback>
      <SubTree ID="Fetch" name="fetch_cup" _autoremap="true"/>
      <Inverter>
        <Check name="c_fail2"/>
      </Inverter>
      <RetryUntilSuccessful num_attempts="5">
        <Flaky name="flaky"/>
      </RetryUntilSuccessful>
      <Sequence>
        <Work name="w_b"/>
        <Work name="w_skip" _skipIf="true"/>
        <Check name="c_ok1"/>
      </Sequence>
      <SubTree ID="Fetch" _autoremap="true"/>
      <ForceSuccess>
        <Fallback>
          <Check name="c_fail3"/>
          <Work name="w_c"/>
        </Fallback>
      </ForceSuccess>
      <Check name="c_ok2"/>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="Fetch">
    <Sequence name="fetch_seq">
      <Work name="f_go"/>
      <Fallback name="f_grab">
        <Check name="f_fail"/>
        <SubTree ID="Grasp" name="grasp" _autoremap="true"/>
      </Fallback>
      <Check name="f_ok"/>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="Grasp">
    <Sequence>
      <Work name="g_open"/>
      <Check name="g_ok"/>
      <Work name="g_close"/>
    </Sequence>
  </BehaviorTree>
</root>
"""


def main():
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        sys.exit(1)
    log_path, report_path = sys.argv[1], sys.argv[2]
    leaf_calls = []
    running_left = {}
    flaky_calls = [0]

    def record(node):
        leaf_calls.append([node.uid(), node.full_path(), node.name()])

    def check(node):
        record(node)
        ok = "_ok" in node.name()
        return bt.NodeStatus.SUCCESS if ok else bt.NodeStatus.FAILURE

    def work_start(node):
        record(node)
        running_left[node.uid()] = 2  # RUNNING for two more ticks, then SUCCESS
        return bt.NodeStatus.RUNNING

    def work_running(node):
        record(node)
        running_left[node.uid()] -= 1
        return bt.NodeStatus.RUNNING if running_left[node.uid()] > 0 else bt.NodeStatus.SUCCESS

    def flaky(node):
        record(node)
        flaky_calls[0] += 1
        return bt.NodeStatus.SUCCESS if flaky_calls[0] >= 3 else bt.NodeStatus.FAILURE

    factory = bt.BehaviorTreeFactory()
    factory.register_simple_condition("Check", check)
    factory.register_simple_stateful_action("Work", work_start, work_running, lambda node: None)
    factory.register_simple_action("Flaky", flaky)
    tree = factory.create_tree_from_text(XML)

    file_logger = bt.FileLogger(tree, log_path)
    cout_logger = bt.StdCoutLogger(tree)
    ticks = 0
    status = bt.NodeStatus.RUNNING
    while ticks < 1000:
        status = tree.tick_once()
        ticks += 1
        if status != bt.NodeStatus.RUNNING:
            break
        tree.sleep(2)
    # The loggers write on destruction (the FileLogger's thread is joined and the file closed).
    del cout_logger
    del file_logger
    sys.stdout.flush()
    with open(report_path, "w", encoding="utf-8") as f:
        json.dump({"status": status.name, "ticks": ticks, "leaf_calls": leaf_calls}, f)


if __name__ == "__main__":
    main()
