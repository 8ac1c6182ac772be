#!/usr/bin/env python3
"""Loads a BehaviorTree.CPP v4 XML tree in the real BehaviorTree.CPP (PyPI `behaviortreepy` 0.1.4) and lets
its FileLogger write the tree (no tick), so tests/btlog.rs can compare BT.CPP's own uids and paths with the
layout `bt-builder run --btlog` writes.

Usage: btcpp_layout.py OUT.btlog < case.json, where case.json is
    {"xml": "...", "actions": [IDs], "conditions": [IDs]}
The leaves are registered without ports (so the XML must carry none). Exit status 2 means behaviortreepy is
not installed, 1 that BT.CPP refused the tree (the reason on standard error).
"""

import json
import sys

try:
    import behaviortreepy as bt
except ImportError as e:
    print(f"behaviortreepy is not installed ({e}); install it with: python3 -m pip install behaviortreepy==0.1.4",
          file=sys.stderr)
    sys.exit(2)


def main():
    case = json.load(sys.stdin)
    factory = bt.BehaviorTreeFactory()
    for a in case.get("actions", []):
        factory.register_simple_action(a, lambda node: bt.NodeStatus.SUCCESS)
    for c in case.get("conditions", []):
        factory.register_simple_condition(c, lambda node: bt.NodeStatus.SUCCESS)
    try:
        tree = factory.create_tree_from_text(case["xml"])
    except Exception as e:
        print(f"BehaviorTree.CPP refused the tree: {e}", file=sys.stderr)
        sys.exit(1)
    logger = bt.FileLogger(tree, sys.argv[1])
    del logger


if __name__ == "__main__":
    main()
