#!/usr/bin/env python3
"""Runs BehaviorTree.CPP v4 XML trees in the real BehaviorTree.CPP (PyPI `behaviortreepy` 0.1.4, which ships
the C++ library) with scripted leaves, and prints what happened, for tests/btcpp.rs to compare with this
project's executor.

Input: a JSON case, or a JSON array of cases, from the file named by the first argument or from standard
input. A case is an object:
    xml         the tree; every leaf carries a unique `name` and no port attributes (leaves registered
                here declare no ports, and BT.CPP refuses attributes that are not declared ports)
    actions     custom action IDs, registered as stateful actions so that a script may answer RUNNING
    conditions  custom condition IDs, registered as simple conditions
    scripts     leaf instance name -> results ("SUCCESS", "FAILURE", "RUNNING"), one consumed per call
    default     the result once a leaf's script is used up ("FAILURE" unless given)
    max_ticks   give up after this many ticks (1000 unless given)

Output: for each case, one JSON object (an array of them for an array of cases):
    {"status": "SUCCESS" | "FAILURE" | "RUNNING", "ticks": n, "calls": [instance names in call order],
     "halts": [instance names of running actions that BT.CPP halted]}
or {"error": "..."} when BT.CPP refuses the tree or a script is invalid (exit status 1).
Exit status 2 means behaviortreepy is not installed.
"""

import json
import sys

try:
    import behaviortreepy as bt
except ImportError as e:  # reported to the Rust test, which fails with this message
    print(json.dumps({"error": f"behaviortreepy is not installed ({e}); "
                      "install it with: python3 -m pip install behaviortreepy==0.1.4"}))
    sys.exit(2)


STATUS = {
    "SUCCESS": bt.NodeStatus.SUCCESS,
    "FAILURE": bt.NodeStatus.FAILURE,
    "RUNNING": bt.NodeStatus.RUNNING,
}


def run_case(case):
    scripts = {name: list(results) for name, results in case.get("scripts", {}).items()}
    default = case.get("default", "FAILURE")
    calls, halts = [], []

    def next_result(node, allow_running):
        name = node.name()
        calls.append(name)
        queue = scripts.get(name)
        result = queue.pop(0) if queue else default
        if result not in STATUS or (result == "RUNNING" and not allow_running):
            raise ValueError(f"invalid scripted result {result!r} for {name}")
        return STATUS[result]

    factory = bt.BehaviorTreeFactory()
    for action in case.get("actions", []):
        factory.register_simple_stateful_action(
            action,
            lambda node: next_result(node, True),
            lambda node: next_result(node, True),
            lambda node: halts.append(node.name()),
        )
    for condition in case.get("conditions", []):
        factory.register_simple_condition(condition, lambda node: next_result(node, False))

    try:
        tree = factory.create_tree_from_text(case["xml"])
    except Exception as e:  # BT.CPP's RuntimeError / LogicError
        return {"error": f"BehaviorTree.CPP refused the tree: {e}"}

    max_ticks = int(case.get("max_ticks", 1000))
    ticks = 0
    status = bt.NodeStatus.RUNNING
    try:
        while ticks < max_ticks:
            status = tree.tick_once()
            ticks += 1
            if status != bt.NodeStatus.RUNNING:
                break
            tree.sleep(1)
    except Exception as e:
        return {"error": f"BehaviorTree.CPP failed while ticking: {e}", "calls": calls}
    return {"status": status.name, "ticks": ticks, "calls": calls, "halts": halts}


def main():
    raw = open(sys.argv[1], encoding="utf-8").read() if len(sys.argv) > 1 else sys.stdin.read()
    data = json.loads(raw)
    if isinstance(data, list):
        results = [run_case(case) for case in data]
        print(json.dumps(results))
    else:
        results = [run_case(data)]
        print(json.dumps(results[0]))
    sys.exit(1 if any("error" in r for r in results) else 0)


if __name__ == "__main__":
    main()
