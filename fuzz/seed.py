#!/usr/bin/env python3
"""Seeds fuzz/seeds/<target>/ from the files the project ships and the inputs its tests use.

Run from the repository root after `cargo build` (it converts trees with target/debug/bt-builder):

    python3 fuzz/seed.py

`fuzz/run.sh` fuzzes from these seeds plus the kept corpus, then minimizes into fuzz/corpus/<target>/.
"""

import glob
import hashlib
import json
import sqlite3
import struct
import os
import re
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join(ROOT, "fuzz", "seeds")
BT = os.path.join(ROOT, "target", "debug", "bt-builder")


def put(target, data):
    if isinstance(data, str):
        data = data.encode()
    d = os.path.join(OUT, target)
    os.makedirs(d, exist_ok=True)
    name = hashlib.sha1(data).hexdigest()[:16]
    with open(os.path.join(d, name), "wb") as f:
        f.write(data)


def read(path):
    with open(os.path.join(ROOT, path), "rb") as f:
        return f.read()


def raw_strings(path):
    """The r#"..."# and plain "..." string literals of a Rust file (plain ones unescaped roughly)."""
    src = read(path).decode()
    out = [m.group(2) for m in re.finditer(r'r(#+)"(.*?)"\1', src, re.S)]
    for m in re.finditer(r'"((?:[^"\\\n]|\\.)*)"', src):
        s = m.group(1)
        try:
            s = json.loads('"' + s.replace("\\'", "'") + '"')
        except ValueError:
            continue
        out.append(s)
    return out


def convert(mdsl_text, to):
    with tempfile.NamedTemporaryFile("w", suffix=".mdsl", delete=False) as f:
        f.write(mdsl_text)
        name = f.name
    try:
        r = subprocess.run([BT, "convert", name, "--to", to], capture_output=True)
        return r.stdout.decode() if r.returncode == 0 else None
    finally:
        os.unlink(name)


def main():
    if not os.path.exists(BT):
        sys.exit("build the CLI first: cargo build")
    # Trees.
    mdsl = [read(p).decode() for p in sorted(glob.glob(os.path.join(ROOT, "scenes/*/trees/*.mdsl")))]
    cases = json.loads(read("tests/conformance/cases.json"))
    for group in cases.values():
        for c in group:
            if isinstance(c, dict) and isinstance(c.get("mdsl"), str):
                mdsl.append(c["mdsl"])
    for t in ["tests/mdsl.rs", "tests/exec.rs", "tests/verify.rs", "tests/edit.rs"]:
        mdsl += [s for s in raw_strings(t) if "root" in s and "{" in s and "<" not in s[:1]]
    for s in mdsl:
        put("mdsl", s)
    valid = [s for s in mdsl if s.strip().startswith("root") or s.strip().startswith("/*")]
    for s in valid[:80]:
        j = convert(s, "json")
        if j:
            put("json_tree", j)
        x = convert(s, "btcpp")
        if x:
            put("btcpp", x)
    for s in raw_strings("tests/json_format.rs"):
        if s.lstrip().startswith(("{", "[")):
            put("json_tree", s)
    for s in raw_strings("tests/btcpp.rs"):
        if "<root" in s:
            put("btcpp", s)
    # Scenes.
    for p in sorted(glob.glob(os.path.join(ROOT, "scenes/*/environment.json"))):
        put("environment", read(p))
    for p in sorted(glob.glob(os.path.join(ROOT, "scenes/*/experiment.json"))):
        put("experiment", read(p))
    for p in sorted(glob.glob(os.path.join(ROOT, "scenes/*/actions.json5")) + glob.glob(os.path.join(ROOT, "assets/actions/*.json5"))):
        put("actions", read(p))
    for s in raw_strings("tests/actions.rs"):
        if "Actions" in s or "Conditions" in s:
            put("actions", s)
    # The robot.
    put("skills", read("assets/robots/cafe_bot/skills.json"))
    put("urdf", read("assets/robots/cafe_bot/robot.urdf"))
    for s in raw_strings("tests/robot.rs"):
        if "<robot" in s:
            put("urdf", s)
    for s in raw_strings("tests/sim.rs"):
        if '"arm"' in s or '"nodes"' in s:
            put("skills", s)
    # Model replies and recordings.
    rec = read("scenes/cafe/replays/clear_cups.json")
    put("model", rec)
    for ex in json.loads(rec).get("exchanges", []):
        reply = ex.get("reply", {})
        text = reply.get("text") if isinstance(reply, dict) else None
        if text:
            put("reply", text)
            body = {"model": "gpt-4o", "choices": [{"message": {"role": "assistant", "content": text}, "finish_reason": "stop"}]}
            put("model", json.dumps(body))
            stream = "".join(
                "data: " + json.dumps({"model": "gpt-4o", "choices": [{"delta": {"content": text[i:i + 40]}}]}) + "\n\n"
                for i in range(0, min(len(text), 400), 40)
            )
            put("model", stream + 'data: {"choices":[{"delta":{},"finish_reason":"stop"}]}\n\ndata: [DONE]\n\n')
    put("model", '{"error": {"message": "Rate limit reached", "type": "requests"}}')
    put("model", ': keep-alive\r\nevent: x\r\ndata: {"choices":[]}\r\n\r\ndata: {"choices":[{"delta":{"content":[{"type":"text","text":"hi"}]}}]}\n\n')
    for s in raw_strings("tests/planner.rs"):
        if "MAIN_SEQUENCE" in s or "answer" in s.lower() or "yes" in s.lower():
            put("reply", s)
    put("reply", read("prompts/example.txt"))
    # Traces (the executor's JSON lines, app/exec/trace.rs): a sequence of two actions, and a failing step.
    header = {"type": "header", "version": 1, "tree_hash": "abc", "seed": 7, "instances": [
        {"node": 0, "parent": None, "label": "root"},
        {"node": 1, "parent": 0, "label": "sequence"},
        {"node": 2, "parent": 1, "label": "action A"},
        {"node": 5, "parent": 1, "branches": [3], "label": "action B"},
    ]}

    def ev(tick, inst, node, a, b, reason=None):
        e = {"type": "event", "tick": tick, "instance": inst, "node": node, "from": a, "to": b}
        if reason:
            e["reason"] = reason
        return e

    lines = [header,
             ev(1, 2, 2, "ready", "running"), ev(1, 1, 1, "ready", "running"), ev(1, 0, 0, "ready", "running"),
             {"type": "step", "tick": 1, "root": "running"},
             ev(2, 2, 2, "running", "succeeded"), ev(2, 3, 5, "ready", "failed", "no cup"),
             ev(2, 1, 1, "running", "failed"), ev(2, 0, 0, "running", "failed"),
             {"type": "step", "tick": 2, "root": "failed"},
             {"type": "step", "tick": 3, "root": "failed", "error": {"instance": 3, "message": "boom"}}]
    put("trace", "\n".join(json.dumps(l, separators=(",", ":")) for l in lines) + "\n")
    put("trace", "\n".join(json.dumps(l) for l in lines[:5]) + "\n\n")
    # BehaviorTree.CPP logs (app/btlog): a simulated cafe run written by `run --btlog`, a small current-format
    # file, the same in BT.CPP 4.2's packed layout, and a small SqliteLogger database with two sessions.
    with tempfile.TemporaryDirectory() as tmp:
        log = os.path.join(tmp, "cafe.btlog")
        r = subprocess.run([BT, "run", "--scene", os.path.join(ROOT, "scenes/cafe"), "--tree",
                            os.path.join(ROOT, "scenes/cafe/trees/clear_cups.mdsl"), "--btlog", log],
                           capture_output=True)
        if os.path.exists(log):
            put("btlog", read(log))
    xml = ('<root BTCPP_format="4"><BehaviorTree ID="Main" _fullpath=""><Sequence name="seq" _uid="1">'
           '<Act name="a" _uid="2"/><SubTree ID="S" _fullpath="sub" _uid="3"/></Sequence></BehaviorTree>'
           '<BehaviorTree ID="S" _fullpath="sub"><Act _uid="4"/></BehaviorTree></root>').encode()
    recs = [(0, 1, 1), (10, 2, 1), (2000, 2, 2), (2001, 3, 1), (2002, 4, 3), (2003, 3, 3), (2004, 1, 3)]
    head = struct.pack("<I", len(xml)) + xml + struct.pack("<Q", 1700000000000000)
    put("btlog", b"BTCPP4-FileLogger2\x01" + head
        + b"".join(struct.pack("<Q", us)[:6] + struct.pack("<HB", uid, st) for us, uid, st in recs))
    put("btlog", head + b"".join(struct.pack("<Q", us | uid << 45 | st << 61) for us, uid, st in recs))
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "small.db3")
        db = sqlite3.connect(path)
        db.execute("PRAGMA page_size=512")
        db.execute("CREATE TABLE Transitions (timestamp INTEGER PRIMARY KEY NOT NULL, session_id INTEGER NOT NULL, "
                   "node_uid INTEGER NOT NULL, duration INTEGER, state INTEGER NOT NULL,extra_data VARCHAR );")
        db.execute("CREATE TABLE Nodes (session_id INTEGER NOT NULL, fullpath VARCHAR, node_uid INTEGER NOT NULL );")
        db.execute("CREATE TABLE Definitions (session_id INTEGER PRIMARY KEY AUTOINCREMENT, date TEXT NOT NULL,"
                   "xml_tree TEXT NOT NULL);")
        for sid in (1, 2):
            db.execute("INSERT INTO Definitions (date, xml_tree) VALUES (datetime('now','localtime'),?)", (xml.decode(),))
            db.execute("INSERT INTO Nodes VALUES (?, 'sub/Act::4', 4)", (sid,))
            for us, uid, st in recs:
                db.execute("INSERT INTO Transitions VALUES (?, ?, ?, 0, ?, '')", (sid * 10**7 + us, sid, uid, st))
        db.commit()
        db.close()
        put("db3", read(path))
    # Perception scripts.
    put("perception", '{"the cup contains liquid": [true, false], "there are no cups on the table": [false, true]}')
    put("perception", '{"the cup contains liquid": ["yes"]}')
    put("perception", '{"q": []}')


if __name__ == "__main__":
    main()
