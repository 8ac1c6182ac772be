#!/usr/bin/env python3
"""Writes a BehaviorTree.CPP SqliteLogger database the way `src/loggers/bt_sqlite_logger.cpp` does (the same
CREATE TABLE and INSERT statements, one Definitions row per session, its Nodes and its Transitions), with
Python's own sqlite3 module: behaviortreepy 0.1.4 has no SqliteLogger binding.

Usage: make_db3.py OUT.db3 < sessions.json
sessions.json: [{"xml": "...", "nodes": [[uid, fullpath], ...], "transitions": [[timestamp_us, uid, state], ...]}, ...]
"""

import json
import sqlite3
import sys


def main():
    sessions = json.load(sys.stdin)
    db = sqlite3.connect(sys.argv[1])
    db.execute("CREATE TABLE IF NOT EXISTS Transitions ("
               "timestamp  INTEGER PRIMARY KEY NOT NULL, "
               "session_id INTEGER NOT NULL, "
               "node_uid   INTEGER NOT NULL, "
               "duration   INTEGER, "
               "state      INTEGER NOT NULL,"
               "extra_data VARCHAR );")
    db.execute("CREATE TABLE IF NOT EXISTS Nodes ("
               "session_id INTEGER NOT NULL, "
               "fullpath   VARCHAR, "
               "node_uid   INTEGER NOT NULL );")
    db.execute("CREATE TABLE IF NOT EXISTS Definitions ("
               "session_id INTEGER PRIMARY KEY AUTOINCREMENT, "
               "date       TEXT NOT NULL,"
               "xml_tree   TEXT NOT NULL);")
    for s in sessions:
        db.execute("INSERT into Definitions (date, xml_tree) VALUES (datetime('now','localtime'),?);",
                   (s["xml"],))
        session_id = db.execute("SELECT MAX(session_id) FROM Definitions LIMIT 1;").fetchone()[0]
        for uid, path in s["nodes"]:
            db.execute("INSERT INTO Nodes VALUES (?, ?, ?)", (session_id, path, uid))
        for ts, uid, state in s["transitions"]:
            db.execute("INSERT INTO Transitions VALUES (?, ?, ?, ?, ?, ?)", (ts, session_id, uid, 0, state, ""))
    db.commit()
    db.close()


if __name__ == "__main__":
    main()
