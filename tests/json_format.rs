//! Mistreevous JSON definitions: import, export, Mistreevous' validation rules, and MDSL round trips.

use bt_builder::format::json::{export, export_string, import};
use bt_builder::format::mdsl;
use bt_builder::tree::{Arg, Count, NodeKind, Tree};
use serde_json::json;

/// The paper's cafe template with a concrete main sequence.
const CAFE: &str = r#"root {
    selector {
        action [GoalCheck, "the cup is on the table", "table_area"]
        retry [10] {
            sequence {
                sequence {
                    action [PickUp, "cup", "counter", "counter_area"]
                    action [Place, "cup", "table", "table_area"]
                }
                action [GoalCheck, "the cup is on the table", "table_area"]
            }
        }
    }
}"#;

/// Every node kind, argument kind and attribute, with a named root.
const EVERY_KIND: &str = r#"root while(IsAwake) then succeed {
    selector entry(Start, 1) exit(Stop) step(Tick, $speed) {
        lotto [1, 2] { action [A, "x", 2.5, true, null, $prop, -3] condition [C] }
        repeat [2, 4] { flip { succeed { fail { wait [10, 20] } } } }
        repeat [3] { retry { wait } }
        retry [3] { parallel { race { all { wait [5] wait } } } }
        sequence until(Done, "now") { branch [Sub] }
        lotto { action [B] }
    }
}
root [Sub] { repeat { retry [0, 2] { action [Leaf] } } }"#;

fn mdsl_tree(text: &str) -> Tree {
    mdsl::parse(text).unwrap_or_else(|e| panic!("MDSL should parse: {e}\n{text}"))
}

fn import_err(def: serde_json::Value) -> String {
    let text = serde_json::to_string_pretty(&def).unwrap();
    match import(&text) {
        Ok(_) => panic!("definition should be rejected:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn imports_every_node_type_from_json() {
    let def = json!([
        {
            "type": "root",
            "while": {"call": "IsAwake", "args": [], "succeedOnAbort": true},
            "child": {
                "type": "selector",
                "entry": {"call": "Start", "args": [1]},
                "exit": {"call": "Stop"},
                "step": {"call": "Tick", "args": [{"$": "speed"}]},
                "children": [
                    {"type": "lotto", "weights": [1, 2], "children": [
                        {"type": "action", "call": "A", "args": ["x", 2.5, true, null, {"$": "prop"}, -3]},
                        {"type": "condition", "call": "C"}
                    ]},
                    {"type": "repeat", "iterations": [2, 4], "child": {"type": "flip", "child":
                        {"type": "succeed", "child": {"type": "fail", "child":
                            {"type": "wait", "duration": [10, 20]}}}}},
                    {"type": "repeat", "iterations": 3, "child": {"type": "retry", "child": {"type": "wait"}}},
                    {"type": "retry", "attempts": 3, "child": {"type": "parallel", "children": [
                        {"type": "race", "children": [{"type": "all", "children": [
                            {"type": "wait", "duration": 5}, {"type": "wait"}]}]}]}},
                    {"type": "sequence", "until": {"call": "Done", "args": ["now"]},
                        "children": [{"type": "branch", "ref": "Sub"}]},
                    {"type": "lotto", "children": [{"type": "action", "call": "B"}]}
                ]
            }
        },
        {"type": "root", "id": "Sub", "child": {"type": "repeat", "child":
            {"type": "retry", "attempts": [0, 2], "child": {"type": "action", "call": "Leaf"}}}}
    ]);
    let tree = import(&def.to_string()).expect("valid definition");
    let expected = mdsl_tree(EVERY_KIND);
    assert!(
        tree.same_structure(&expected),
        "JSON import differs from the MDSL tree:\n{}",
        mdsl::print(&tree)
    );

    // Spot checks on values that only JSON can get wrong.
    let main = tree.main_root().unwrap();
    let selector = tree.children(main)[0];
    let lotto = tree.children(selector)[0];
    assert_eq!(
        tree.node(lotto).kind,
        NodeKind::Lotto {
            weights: Some(vec![1, 2])
        }
    );
    let action = tree.children(lotto)[0];
    let call = tree.node(action).kind.call().unwrap();
    assert_eq!(
        call.args,
        vec![
            Arg::Str("x".into()),
            Arg::Number(2.5),
            Arg::Bool(true),
            Arg::Null,
            Arg::PropRef("prop".into()),
            Arg::Number(-3.0)
        ]
    );
    let sub = tree.named_root("Sub").unwrap();
    let retry = tree.children(tree.children(sub)[0])[0];
    assert_eq!(
        tree.node(retry).kind,
        NodeKind::Retry {
            attempts: Count::Range(0, 2)
        }
    );
}

#[test]
fn export_mirrors_mistreevous_conversion() {
    let tree = mdsl_tree(
        r#"root {
    sequence while(Ready, 1) then fail entry(Begin) {
        action [PickUp, "cup", 2, $where]
        wait [100]
        repeat [1, 3] { condition [Full] }
        lotto [3, 1] { branch [Sub] action [Idle] }
    }
}
root [Sub] { flip { action [Nope] } }"#,
    );
    let expected = json!([
        {"type": "root", "child": {
            "type": "sequence",
            "while": {"call": "Ready", "args": [1], "succeedOnAbort": false},
            "entry": {"call": "Begin", "args": []},
            "children": [
                {"type": "action", "call": "PickUp", "args": ["cup", 2, {"$": "where"}]},
                {"type": "wait", "duration": 100},
                {"type": "repeat", "iterations": [1, 3], "child": {"type": "condition", "call": "Full", "args": []}},
                {"type": "lotto", "weights": [3, 1], "children": [
                    {"type": "branch", "ref": "Sub"},
                    {"type": "action", "call": "Idle", "args": []}
                ]}
            ]
        }},
        {"type": "root", "id": "Sub", "child": {"type": "flip", "child": {"type": "action", "call": "Nope", "args": []}}}
    ]);
    assert_eq!(export(&tree), expected);
    // Key order follows Mistreevous: type first, children last.
    let text = export_string(&tree);
    let type_at = text.find("\"type\": \"sequence\"").unwrap();
    let while_at = text.find("\"while\"").unwrap();
    let children_at = text.find("\"children\"").unwrap();
    assert!(type_at < while_at && while_at < children_at, "{text}");
}

#[test]
fn a_single_root_exports_as_one_object() {
    let tree = mdsl_tree(CAFE);
    let v = export(&tree);
    assert!(v.is_object(), "one root should export as an object: {v}");
    assert_eq!(v["type"], "root");
    assert_eq!(v["child"]["children"][1]["attempts"], 10);
    let back = import(&export_string(&tree)).unwrap();
    assert!(back.same_structure(&tree));
}

#[test]
fn mdsl_json_mdsl_round_trip_keeps_the_tree() {
    for text in [CAFE, EVERY_KIND] {
        let tree = mdsl_tree(text);
        let json_text = export_string(&tree);
        let back = import(&json_text).unwrap_or_else(|e| panic!("{e}\n{json_text}"));
        assert!(
            back.same_structure(&tree),
            "JSON round trip changed the tree:\n{json_text}"
        );
        let printed = mdsl::print(&back);
        assert_eq!(printed, mdsl::print(&tree));
        let again = mdsl_tree(&printed);
        assert!(again.same_structure(&tree));
        // Export is stable: importing and exporting again gives the same JSON.
        assert_eq!(export_string(&back), json_text);
    }
}

#[test]
fn integral_numbers_export_without_a_fraction() {
    let tree = mdsl_tree("root { action [A, 3, -0, 2.5, 1e3] }");
    assert_eq!(export(&tree)["child"]["args"], json!([3, 0, 2.5, 1000]));
    let text = export_string(&tree);
    assert!(text.contains("1000") && !text.contains("3.0"), "{text}");
}

#[test]
fn imported_nodes_carry_json_positions() {
    let text = "[\n  {\n    \"type\": \"root\",\n    \"child\": {\"type\": \"action\", \"call\": \"A\"}\n  }\n]";
    let tree = import(text).unwrap();
    let root = tree.main_root().unwrap();
    let span = tree.node(root).span.unwrap();
    assert_eq!((span.line, span.col), (2, 3));
    let leaf = tree.children(root)[0];
    let span = tree.node(leaf).span.unwrap();
    assert_eq!((span.line, span.col), (4, 14));
    assert_eq!(
        &text[span.start..span.end],
        "{\"type\": \"action\", \"call\": \"A\"}"
    );
}

#[test]
fn malformed_json_reports_line_and_column() {
    let text = "{\n  \"type\": \"root\",\n  \"child\": {\"type\": \"action\" \"call\": \"A\"}\n}";
    let e = import(text).unwrap_err();
    assert_eq!(e.line, 3);
    assert_eq!(e.col, 30);
    assert!(e.message.starts_with("malformed JSON: expected"), "{e}");
    assert!(
        !e.message.contains("at line"),
        "position is not repeated: {e}"
    );

    // Columns are counted in characters, not bytes.
    let e = import("{\"type\": \"röot\" ,, }").unwrap_err();
    assert_eq!((e.line, e.col), (1, 18), "{e}");

    let e = import("").unwrap_err();
    assert_eq!(e.line, 1);
    assert!(e.message.contains("EOF"), "{e}");
}

#[test]
fn structural_errors_name_the_json_path() {
    let cases = [
        (
            json!([{"type": "root", "child": {"type": "sequence", "children": [
                {"type": "action", "call": "A"},
                {"type": "selector", "children": []}
            ]}}]),
            "$[0].child.children[1]: expected non-empty 'children' array to be defined for selector node",
        ),
        (
            json!({"type": "sequence", "children": [{"type": "action", "call": "A"}]}),
            "$: expected root node at base of definition but got node of type 'sequence'",
        ),
        (
            json!({"type": "root", "child": {"type": "root", "child": {"type": "wait"}}}),
            "$.child: a root node cannot be the child of another node",
        ),
        (
            json!({"type": "root", "child": {"type": "flip"}}),
            "$.child: expected property 'child' to be defined for flip node",
        ),
        (
            json!({"type": "root", "child": {"type": "dance"}}),
            "$.child: unexpected node type of 'dance'",
        ),
        (
            json!({"type": "root", "child": {"type": ""}}),
            "$.child: node definition is not an object or 'type' property is not a non-empty string",
        ),
        (
            json!({"type": "root", "child": [1]}),
            "$.child: node definition is not an object",
        ),
        (
            json!({"type": "root", "child": {"type": "action", "call": ""}}),
            "$.child: expected non-empty string for 'call' property of action node",
        ),
        (
            json!({"type": "root", "child": {"type": "condition", "call": "C", "args": "x"}}),
            "$.child: expected array for 'args' property if defined for condition node",
        ),
        (
            json!({"type": "root", "child": {"type": "action", "call": "A", "args": [[1]]}}),
            "$.child: argument 0: unsupported argument value",
        ),
        (
            json!({"type": "root", "child": {"type": "action", "call": "A", "args": [{"$": ""}]}}),
            "$.child: argument 0: an agent property reference",
        ),
        (
            json!({"type": "root", "child": {"type": "repeat", "iterations": 1.5, "child": {"type": "wait"}}}),
            "$.child: expected integer value or array containing two integer values for 'iterations' property if defined for repeat node",
        ),
        (
            json!({"type": "root", "child": {"type": "retry", "attempts": -1, "child": {"type": "wait"}}}),
            "$.child: expected positive attempts count",
        ),
        (
            json!({"type": "root", "child": {"type": "wait", "duration": [5, 1]}}),
            "$.child: expected minimum duration value that does not exceed the maximum",
        ),
        (
            json!({"type": "root", "child": {"type": "wait", "duration": [1, 2, 3]}}),
            "$.child: expected array containing two integer values for 'duration' property",
        ),
        (
            json!({"type": "root", "child": {"type": "lotto", "weights": [1], "children": [
                {"type": "wait"}, {"type": "wait"}]}}),
            "$.child: expected an array of positive integer weight values with a length matching the number of child nodes",
        ),
        (
            json!({"type": "root", "child": {"type": "branch", "ref": "X", "while": {"call": "C"}}}),
            "$.child: guards should not be defined for branch nodes but guard 'while' was defined",
        ),
        (
            json!({"type": "root", "child": {"type": "branch", "ref": "X", "exit": {"call": "C"}}}),
            "$.child: callbacks should not be defined for branch nodes but callback 'exit' was defined",
        ),
        (
            json!({"type": "root", "child": {"type": "branch"}}),
            "$.child: expected non-empty string for 'ref' property for branch node",
        ),
        (
            json!({"type": "root", "child": {"type": "wait", "entry": "Go"}}),
            "$.child: expected attribute 'entry' to be an object for 'wait' node",
        ),
        (
            json!({"type": "root", "child": {"type": "wait", "until": {"args": []}}}),
            "$.child: expected 'call' property for attribute 'until' to be a non-empty string for 'wait' node",
        ),
        (
            json!({"type": "root", "child": {"type": "wait", "step": {"call": "S", "args": 1}}}),
            "$.child: expected 'args' property for attribute 'step' to be an array for 'wait' node",
        ),
        (
            json!({"type": "root", "child": {"type": "wait", "while": {"call": "S", "succeedOnAbort": "yes"}}}),
            "$.child: expected boolean for 'succeedOnAbort'",
        ),
        (
            json!({"type": "root", "id": "", "child": {"type": "wait"}}),
            "$: expected non-empty string for 'id' property if defined for root node",
        ),
        (
            json!({"type": "root"}),
            "$: expected property 'child' to be defined for root node",
        ),
        (
            json!({"type": "root", "child": {"type": "wait", "duration": 1e300}}),
            "$.child: wait node duration values larger than 2^53 are not supported",
        ),
        (
            json!("root { wait }"),
            "$: expected a root node object or an array of root node objects",
        ),
    ];
    for (def, expected) in cases {
        let e = import_err(def.clone());
        assert!(
            e.contains(expected),
            "for {def}\n  expected message containing: {expected}\n  got: {e}"
        );
    }
}

#[test]
fn whole_definition_errors() {
    let cases = [
        (
            json!([]),
            "expected single root node without 'id' property defined to act as main root",
        ),
        (
            json!([{"type": "root", "child": {"type": "wait"}}, {"type": "root", "child": {"type": "wait"}}]),
            "expected single root node without 'id' property defined to act as main root",
        ),
        (
            json!([
                {"type": "root", "child": {"type": "branch", "ref": "A"}},
                {"type": "root", "id": "A", "child": {"type": "wait"}},
                {"type": "root", "id": "A", "child": {"type": "wait"}}
            ]),
            "multiple root nodes found with duplicate 'id' property value of 'A'",
        ),
        (
            json!([
                {"type": "root", "child": {"type": "branch", "ref": "A"}},
                {"type": "root", "id": "A", "child": {"type": "branch", "ref": "B"}},
                {"type": "root", "id": "B", "child": {"type": "sequence", "children": [
                    {"type": "wait"}, {"type": "branch", "ref": "A"}]}}
            ]),
            "circular dependency found in branch node references: A => B => A",
        ),
        (
            json!({"type": "root", "child": {"type": "branch", "ref": "Nowhere"}}),
            "primary tree has branch node that references root node 'Nowhere' which has not been defined",
        ),
    ];
    for (def, expected) in cases {
        let e = import_err(def.clone());
        assert!(
            e.contains(expected),
            "for {def}\n  expected: {expected}\n  got: {e}"
        );
    }
}

#[test]
fn errors_point_at_the_offending_value() {
    let text = r#"[
  {
    "type": "root",
    "child": {
      "type": "sequence",
      "children": [
        { "type": "action", "call": "A" },
        { "type": "repeat", "iterations": "many", "child": { "type": "wait" } }
      ]
    }
  }
]"#;
    let e = import(text).unwrap_err();
    assert_eq!((e.line, e.col), (8, 43), "{e}");
    assert!(e.message.starts_with("$[0].child.children[1]: "), "{e}");

    let text = "[\n {\"type\": \"root\", \"child\": {\"type\": \"branch\", \"ref\": \"A\"}},\n {\"type\": \"root\", \"id\": \"A\",\n  \"child\": {\"type\": \"branch\", \"ref\": \"A\"}}\n]";
    let e = import(text).unwrap_err();
    assert_eq!(
        (e.line, e.col),
        (4, 12),
        "the branch closing the cycle: {e}"
    );
    assert!(e.message.contains("A => A"), "{e}");
}

#[test]
fn unknown_properties_are_ignored_as_mistreevous_does() {
    let text = r#"{"type": "root", "comment": "hi", "child": {"type": "action", "call": "A", "extra": [1, {"x": 2}]}}"#;
    let tree = import(text).unwrap();
    assert!(tree.same_structure(&mdsl_tree("root { action [A] }")));
}

#[test]
fn exported_json_is_accepted_by_mistreevous_shapes() {
    // Export of every kind re-imports cleanly through the same validation Mistreevous applies.
    let tree = mdsl_tree(EVERY_KIND);
    let v = export(&tree);
    assert!(v.is_array());
    assert_eq!(v.as_array().unwrap().len(), 2);
    assert_eq!(v[1]["id"], "Sub");
    assert!(v[0].get("id").is_none());
    assert_eq!(v[0]["while"]["succeedOnAbort"], true);
    import(&v.to_string()).expect("export re-imports");
}

/// Runs `script` with Node.js, `input` on stdin, the Mistreevous copy of `tests/conformance` loadable as
/// `mistreevous`; returns what it prints as JSON. Fails (does not skip) when Node or Mistreevous is missing.
fn node(script: &str, input: &serde_json::Value) -> serde_json::Value {
    use std::io::Write;
    use std::process::{Command, Stdio};
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/conformance");
    assert!(
        dir.join("node_modules/mistreevous/package.json").exists(),
        "Mistreevous is not installed in {}: run `bash tests/run.sh` (or `npm install` there) first",
        dir.display()
    );
    let mut child = Command::new("node")
        .args(["-e", script])
        .current_dir(&dir)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("node is required for the Mistreevous comparison: {e}"));
    let text = input.to_string();
    let mut stdin = child.stdin.take().unwrap();
    let writer = std::thread::spawn(move || stdin.write_all(text.as_bytes()));
    let out = child.wait_with_output().unwrap();
    writer.join().unwrap().unwrap();
    assert!(
        out.status.success(),
        "node failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("node prints JSON")
}

/// Mistreevous' own MDSL-to-JSON conversion and our export agree key for key, on the conformance cases and on
/// this file's trees; and Mistreevous' JSON imports to the tree the MDSL parser builds.
#[test]
fn export_equals_mistreevous_own_conversion() {
    let cases: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/conformance/cases.json"
        ))
        .unwrap(),
    )
    .unwrap();
    let mut texts: Vec<String> = vec![CAFE.into(), EVERY_KIND.into()];
    for case in cases["valid"].as_array().unwrap() {
        let text = match &case["mdsl"] {
            serde_json::Value::String(s) => s.clone(),
            serde_json::Value::Array(lines) => lines
                .iter()
                .map(|l| l.as_str().unwrap())
                .collect::<Vec<_>>()
                .join("\n"),
            _ => continue,
        };
        texts.push(text);
    }
    let theirs = node(
        r#"const m = require("mistreevous");
let input = ""; process.stdin.on("data", d => input += d).on("end", () => {
  const out = JSON.parse(input).map(t => { const r = m.validateDefinition(t); return r.succeeded ? r.json : {error: r.errorMessage}; });
  process.stdout.write(JSON.stringify(out));
});"#,
        &json!(texts),
    );
    let mut compared = 0;
    for (text, their) in texts.iter().zip(theirs.as_array().unwrap()) {
        let Ok(tree) = mdsl::parse(text) else {
            continue; // valid for Mistreevous' validator but refused when the tree is built
        };
        if text.contains('\\') || (text.contains('"') && text.contains("/*")) {
            continue; // the MDSL lexer's deliberate differences (comment markers and `\\` inside strings)
        }
        assert!(their.is_array(), "Mistreevous refused {text}: {their}");
        let ours = match export(&tree) {
            serde_json::Value::Array(a) => serde_json::Value::Array(a),
            one => serde_json::Value::Array(vec![one]),
        };
        // Values compare regardless of key order: Mistreevous keeps attributes in source order, the model
        // (and so export) in the fixed order while, until, entry, exit, step.
        assert_eq!(
            &ours, their,
            "export differs from Mistreevous' conversion of\n{text}"
        );
        let back = import(&their.to_string()).unwrap_or_else(|e| panic!("{e}\n{their}"));
        assert!(
            back.same_structure(&tree),
            "import of Mistreevous' JSON for\n{text}"
        );
        compared += 1;
    }
    assert!(compared > 50, "only {compared} trees compared");
}

/// Mistreevous' BehaviourTree constructor accepts our exports and rejects what import rejects (apart from
/// the argument values import is stricter about).
#[test]
fn import_accepts_and_rejects_as_mistreevous_does() {
    let defs = vec![
        export(&mdsl_tree(CAFE)),
        export(&mdsl_tree(EVERY_KIND)),
        json!({"type": "root", "child": {"type": "action", "call": "A", "extra": 1}}),
        json!([{"type": "root", "child": {"type": "sequence", "children": []}}]),
        json!({"type": "sequence", "children": [{"type": "action", "call": "A"}]}),
        json!({"type": "root", "child": {"type": "root", "child": {"type": "wait"}}}),
        json!({"type": "root", "child": {"type": "flip"}}),
        json!({"type": "root", "child": {"type": "dance"}}),
        json!({"type": "root", "child": {"type": "action", "call": ""}}),
        json!({"type": "root", "child": {"type": "condition", "call": "C", "args": "x"}}),
        json!({"type": "root", "child": {"type": "repeat", "iterations": 1.5, "child": {"type": "wait"}}}),
        json!({"type": "root", "child": {"type": "retry", "attempts": -1, "child": {"type": "wait"}}}),
        json!({"type": "root", "child": {"type": "wait", "duration": [5, 1]}}),
        json!({"type": "root", "child": {"type": "lotto", "weights": [1], "children": [{"type": "wait"}, {"type": "wait"}]}}),
        json!({"type": "root", "child": {"type": "branch", "ref": "X", "while": {"call": "C"}}}),
        json!({"type": "root", "child": {"type": "wait", "entry": "Go"}}),
        json!({"type": "root", "id": "", "child": {"type": "wait"}}),
        json!({"type": "root"}),
        json!([]),
        json!([{"type": "root", "child": {"type": "wait"}}, {"type": "root", "child": {"type": "wait"}}]),
        json!([{"type": "root", "child": {"type": "branch", "ref": "A"}}, {"type": "root", "id": "A", "child": {"type": "wait"}}, {"type": "root", "id": "A", "child": {"type": "wait"}}]),
        json!([{"type": "root", "child": {"type": "branch", "ref": "A"}}, {"type": "root", "id": "A", "child": {"type": "branch", "ref": "A"}}]),
        json!({"type": "root", "child": {"type": "branch", "ref": "Nowhere"}}),
        json!([{"type": "root", "child": {"type": "wait"}}, {"type": "root", "id": "Unused", "child": {"type": "wait", "duration": 3}}]),
    ];
    let theirs = node(
        r#"const m = require("mistreevous");
let input = ""; process.stdin.on("data", d => input += d).on("end", () => {
  const agent = new Proxy({}, { get: (t, k) => (k === "then" ? undefined : () => true) });
  const out = JSON.parse(input).map(d => { try { new m.BehaviourTree(d, agent); return true; } catch (e) { return e.message; } });
  process.stdout.write(JSON.stringify(out));
});"#,
        &json!(defs),
    );
    for (def, their) in defs.iter().zip(theirs.as_array().unwrap()) {
        let ours = import(&def.to_string());
        assert_eq!(
            ours.is_ok(),
            their == &json!(true),
            "for {def}\n  ours: {ours:?}\n  Mistreevous: {their}"
        );
    }
}
