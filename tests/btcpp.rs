//! BehaviorTree.CPP v4 XML: export and import, the refusals, round trips, and runs in a real BehaviorTree.CPP
//! (PyPI `behaviortreepy` 0.1.4) compared with this project's executor, leaf call by leaf call.

use bt_builder::exec::{Executor, LeafCtx, LeafStatus, Leaves, Options, State};
use bt_builder::format::btcpp::{
    export, export_with, import, instance_name, ExportOptions, PortNames,
};
use bt_builder::format::mdsl;
use bt_builder::tree::{Arg, Call, Count, NodeId, NodeKind, Tree};
use serde_json::{json, Value};
use std::collections::{HashMap, VecDeque};
use std::io::Write;
use std::process::{Command, Stdio};

fn tree(text: &str) -> Tree {
    mdsl::parse(text).unwrap_or_else(|e| panic!("MDSL should parse: {e}\n{text}"))
}

/// The paper's template around a concrete main sequence, with the retry count given.
fn cafe(retries: u32) -> String {
    format!(
        r#"root {{
    selector {{
        action [GoalCheck, "the cup is empty", "sink_area"]
        retry [{retries}] {{
            sequence {{
                sequence {{
                    action [PickUp, "cup", "table", "table_area"]
                    action [PourOut, "cup", "sink", "sink_area"]
                    action [Place, "cup", "table", "table_area"]
                }}
                action [GoalCheck, "the cup is empty", "sink_area"]
            }}
        }}
    }}
}}"#
    )
}

// ---------------------------------------------------------------------------------------------------------
// Export

#[test]
fn exports_the_cafe_template() {
    let xml = export(&tree(&cafe(10))).expect("the template exports");
    let expected = r#"<?xml version="1.0" encoding="UTF-8"?>
<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Fallback>
      <GoalCheck arg0="the cup is empty" arg1="sink_area"/>
      <RetryUntilSuccessful num_attempts="10">
        <Sequence>
          <Sequence>
            <PickUp arg0="cup" arg1="table" arg2="table_area"/>
            <PourOut arg0="cup" arg1="sink" arg2="sink_area"/>
            <Place arg0="cup" arg1="table" arg2="table_area"/>
          </Sequence>
          <GoalCheck arg0="the cup is empty" arg1="sink_area"/>
        </Sequence>
      </RetryUntilSuccessful>
    </Fallback>
  </BehaviorTree>
  <TreeNodesModel>
    <Action ID="GoalCheck">
      <input_port name="arg0" type="std::string"/>
      <input_port name="arg1" type="std::string"/>
    </Action>
    <Action ID="PickUp">
      <input_port name="arg0" type="std::string"/>
      <input_port name="arg1" type="std::string"/>
      <input_port name="arg2" type="std::string"/>
    </Action>
    <Action ID="PourOut">
      <input_port name="arg0" type="std::string"/>
      <input_port name="arg1" type="std::string"/>
      <input_port name="arg2" type="std::string"/>
    </Action>
    <Action ID="Place">
      <input_port name="arg0" type="std::string"/>
      <input_port name="arg1" type="std::string"/>
      <input_port name="arg2" type="std::string"/>
    </Action>
  </TreeNodesModel>
</root>
"#;
    assert_eq!(xml, expected);
}

/// Port names as the paper's action definitions give them (`"@object"` keys).
fn paper_ports(leaf: &str) -> Option<Vec<String>> {
    let names: &[&str] = match leaf {
        "PickUp" | "Place" | "PourOut" => &["@object", "@asset", "@location"],
        "GoalCheck" => &["@visual_state", "@location"],
        _ => return None,
    };
    Some(names.iter().map(|s| s.to_string()).collect())
}

#[test]
fn port_names_come_from_definitions() {
    let t = tree(&cafe(3));
    let opts = ExportOptions {
        port_names: Some(&paper_ports),
        ..Default::default()
    };
    let xml = export_with(&t, &opts).unwrap();
    assert!(
        xml.contains(r#"<PickUp object="cup" asset="table" location="table_area"/>"#),
        "{xml}"
    );
    assert!(
        xml.contains(r#"<GoalCheck visual_state="the cup is empty" location="sink_area"/>"#),
        "{xml}"
    );
    assert!(xml.contains(r#"<input_port name="object" type="std::string"/>"#));

    // A leaf without a definition falls back to arg0, arg1, ...
    let t = tree(r#"root { sequence { action [PickUp, "cup"] action [Wave, "hand"] } }"#);
    let xml = export_with(&t, &opts).unwrap();
    assert!(xml.contains(r#"<PickUp object="cup"/>"#), "{xml}");
    assert!(xml.contains(r#"<Wave arg0="hand"/>"#), "{xml}");

    // More arguments than the definition has ports is refused.
    let t = tree(r#"root { action [GoalCheck, "a", "b", "c"] }"#);
    let e = export_with(&t, &opts).unwrap_err().to_string();
    assert!(
        e.contains("action GoalCheck (line 1, col 8)")
            && e.contains("3 arguments but its definition declares 2 ports"),
        "{e}"
    );

    // A struct can implement the trait too.
    struct Fixed;
    impl PortNames for Fixed {
        fn port_names(&self, _leaf: &str) -> Option<Vec<String>> {
            Some(vec!["target".into()])
        }
    }
    let t = tree(r#"root { condition [Seen, "cup"] }"#);
    let xml = export_with(
        &t,
        &ExportOptions {
            port_names: Some(&Fixed),
            ..Default::default()
        },
    )
    .unwrap();
    assert!(xml.contains(r#"<Seen target="cup"/>"#), "{xml}");
    assert!(xml.contains(r#"<Condition ID="Seen">"#), "{xml}");
}

#[test]
fn exports_every_node_with_an_equivalent() {
    let t = tree(
        r#"root {
    sequence {
        selector { condition [IsFull, 2.5, true] action [Fill, $cup] }
        all { action [A] action [B] action [C] }
        repeat { flip { action [D] } }
        repeat [4] { succeed { action [E] } }
        retry { fail { action [F] } }
        retry [0] { wait [250] }
        wait
        branch [Sub]
    }
}
root [Sub] { action [G, -1, "x & <y> 'z'
"] }"#,
    );
    let xml = export(&t).unwrap();
    for part in [
        r#"<IsFull arg0="2.5" arg1="true"/>"#,
        r#"<Fill arg0="{cup}"/>"#,
        r#"<ParallelAll max_failures="3">"#,
        r#"<Repeat num_cycles="-1">"#,
        "<Inverter>",
        r#"<Repeat num_cycles="4">"#,
        "<ForceSuccess>",
        r#"<RetryUntilSuccessful num_attempts="-1">"#,
        "<ForceFailure>",
        r#"<RetryUntilSuccessful num_attempts="0">"#,
        r#"<Sleep msec="250"/>"#,
        "<KeepRunningUntilFailure><AlwaysSuccess/></KeepRunningUntilFailure>",
        r#"<SubTree ID="Sub" _autoremap="true"/>"#,
        r#"<BehaviorTree ID="Sub">"#,
        r#"<G arg0="-1" arg1="x &amp; &lt;y&gt; &apos;z&apos;&#10;"/>"#,
        r#"<Condition ID="IsFull">"#,
        r#"<input_port name="arg0" type="double"/>"#,
        r#"<input_port name="arg1" type="bool"/>"#,
    ] {
        assert!(xml.contains(part), "missing {part} in\n{xml}");
    }
    // A property reference gives no type; the port is declared untyped.
    assert!(
        xml.contains("<Action ID=\"Fill\">\n      <input_port name=\"arg0\"/>"),
        "{xml}"
    );
    roxmltree::Document::parse(&xml).expect("well-formed XML");
}

#[test]
fn refuses_nodes_without_an_exact_equivalent() {
    let cases = [
        (
            "root {\n  sequence {\n    action [A]\n    lotto { action [B] action [C] }\n  }\n}",
            "cannot export to BehaviorTree.CPP: lotto (line 4, col 5) has no BT.CPP equivalent with the same behaviour",
        ),
        (
            "root { parallel { action [A] action [B] } }",
            "parallel (line 1, col 8) has no BT.CPP equivalent with the same behaviour: BT.CPP's Parallel returns FAILURE as soon as one child fails",
        ),
        (
            "root { race { action [A] action [B] } }",
            "race (line 1, col 8) has no BT.CPP equivalent with the same behaviour",
        ),
        (
            "root { repeat [1, 3] { action [A] } }",
            "repeat [1, 3] (line 1, col 8) has no BT.CPP equivalent with the same behaviour: the count is drawn at random",
        ),
        (
            "root { retry [2, 5] { action [A] } }",
            "retry [2, 5] (line 1, col 8) has no BT.CPP equivalent",
        ),
        (
            "root { wait [10, 20] }",
            "wait [10, 20] (line 1, col 8) has no BT.CPP equivalent",
        ),
        (
            "root { sequence while(Ok) { action [A] } }",
            "sequence (line 1, col 8) cannot be exported: its 'while' guard has no BT.CPP equivalent",
        ),
        (
            "root { action [A] until(Done) then succeed }",
            "action A (line 1, col 8) cannot be exported: its 'until' guard",
        ),
        (
            "root { action [A] entry(Start) }",
            "its 'entry' callback has no BT.CPP equivalent: BT.CPP's _onSuccess/_onFailure/_onHalted/_post attributes are blackboard scripts",
        ),
        (
            "root exit(Bye) { action [A] }",
            "root (line 1, col 1) cannot be exported: its 'exit' callback",
        ),
        (
            "root { action [A, null] }",
            "action A (line 1, col 8) cannot be exported: argument 1 is null",
        ),
        (
            r#"root { action [A, "{x}"] }"#,
            "the string argument \"{x}\" would be read by BT.CPP as a blackboard reference",
        ),
        (
            r#"root { sequence { action [A, 1] action [A, "one"] } }"#,
            "action A (line 1, col 33) cannot be exported: its port 'arg0' gets a string here and a number elsewhere",
        ),
        (
            "root { sequence { action [A] condition [A] } }",
            "is used both as an action and as a condition",
        ),
        (
            "root { action [Sleep] }",
            "'Sleep' is the name of a BT.CPP built-in node",
        ),
        (
            "root { action [Fallback] }",
            "'Fallback' is the name of a BT.CPP built-in node",
        ),
        (
            "root { repeat [3000000000] { action [A] } }",
            "BT.CPP reads the count as a 32-bit int",
        ),
        (
            "root {\n  all {\n    action [A]\n    sequence { retry [2] { action [B] } }\n  }\n}",
            "retry [2] (line 4, col 16) has no BT.CPP equivalent with the same behaviour: it runs beside the other children of all (line 2, col 3)",
        ),
        (
            "root { all { action [A] branch [S] } }\nroot [S] { repeat { action [B] } }",
            "repeat (line 2, col 12) has no BT.CPP equivalent with the same behaviour: it runs beside the other children of all (line 1, col 8)",
        ),
    ];
    for (text, expected) in cases {
        let e = export(&tree(text)).expect_err(text);
        let msg = e.to_string();
        assert!(
            msg.contains(expected),
            "for {text}\n  expected: {expected}\n  got: {msg}"
        );
        assert!(e.node.is_some(), "the error names a node: {msg}");
    }
}

#[test]
fn main_tree_id_avoids_a_named_root_called_main() {
    let t = tree("root { branch [Main] }\nroot [Main] { action [A] }");
    let xml = export(&t).unwrap();
    assert!(xml.contains(r#"main_tree_to_execute="MainTree""#), "{xml}");
    assert!(xml.contains(r#"<BehaviorTree ID="MainTree">"#));
    assert!(xml.contains(r#"<SubTree ID="Main" _autoremap="true"/>"#));
    let back = import(&xml).unwrap();
    assert!(back.same_structure(&t));
}

#[test]
fn instance_names_and_omitted_ports() {
    let t = tree(r#"root { sequence { action [PickUp, "cup"] condition [Seen, "cup"] } }"#);
    let opts = ExportOptions {
        instance_names: true,
        omit_ports: true,
        ..Default::default()
    };
    let xml = export_with(&t, &opts).unwrap();
    let main = t.main_root().unwrap();
    let seq = t.children(main)[0];
    let (a, c) = (t.children(seq)[0], t.children(seq)[1]);
    assert!(
        xml.contains(&format!(r#"<PickUp name="{}"/>"#, instance_name(a))),
        "{xml}"
    );
    assert!(
        xml.contains(&format!(r#"<Seen name="{}"/>"#, instance_name(c))),
        "{xml}"
    );
    assert!(!xml.contains("input_port"), "{xml}");
}

// ---------------------------------------------------------------------------------------------------------
// Import

#[test]
fn imports_btcpp_xml() {
    let xml = r#"<?xml version="1.0"?>
<root BTCPP_format="4" main_tree_to_execute="Task">
  <!-- a comment -->
  <BehaviorTree ID="Task">
    <Fallback name="top">
      <IsDone/>
      <RetryUntilSuccessful num_attempts="5">
        <Sequence>
          <Action ID="PickUp" object="cup" asset="table"/>
          <Move speed="0.5" to="{target}" fast="true"/>
          <Inverter><ForceFailure><IsDone/></ForceFailure></Inverter>
          <ForceSuccess><Repeat num_cycles="-1"><Sleep msec="100"/></Repeat></ForceSuccess>
          <ParallelAll max_failures="2"><Say text="hi"/><Say text="ho"/></ParallelAll>
          <KeepRunningUntilFailure><AlwaysSuccess/></KeepRunningUntilFailure>
          <SubTree ID="Helper" _autoremap="true"/>
        </Sequence>
      </RetryUntilSuccessful>
    </Fallback>
  </BehaviorTree>
  <BehaviorTree ID="Helper">
    <Condition ID="Seen" what="cup"/>
  </BehaviorTree>
  <TreeNodesModel>
    <Condition ID="IsDone"/>
    <Action ID="Move">
      <input_port name="to"/>
      <input_port name="speed" type="double"/>
      <input_port name="fast" type="bool"/>
    </Action>
  </TreeNodesModel>
</root>"#;
    let t = import(xml).unwrap_or_else(|e| panic!("{e}"));
    let expected = tree(
        r#"root {
    selector {
        condition [IsDone]
        retry [5] {
            sequence {
                action [PickUp, "cup", "table"]
                action [Move, $target, 0.5, true]
                flip { fail { condition [IsDone] } }
                succeed { repeat { wait [100] } }
                all { action [Say, "hi"] action [Say, "ho"] }
                wait
                branch [Helper]
            }
        }
    }
}
root [Helper] { condition [Seen, "cup"] }"#,
    );
    assert!(
        t.same_structure(&expected),
        "imported:\n{}",
        mdsl::print(&t)
    );
    // Nodes carry their XML positions.
    let main = t.main_root().unwrap();
    let fallback = t.children(main)[0];
    let span = t.node(fallback).span.unwrap();
    assert_eq!((span.line, span.col), (5, 5));
    assert!(xml[span.start..span.end].starts_with("<Fallback name=\"top\">"));
}

#[test]
fn import_uses_model_defaults_and_port_order() {
    let xml = r#"<root BTCPP_format="4">
  <BehaviorTree ID="Main">
    <PickUp location="table_area" object="cup"/>
  </BehaviorTree>
  <TreeNodesModel>
    <Action ID="PickUp">
      <input_port name="object"/>
      <input_port name="asset" default="table"/>
      <input_port name="location"/>
      <input_port name="speed" type="int"/>
    </Action>
  </TreeNodesModel>
</root>"#;
    let t = import(xml).unwrap();
    let leaf = t.children(t.main_root().unwrap())[0];
    assert_eq!(
        t.node(leaf).kind,
        NodeKind::Action(Call::new(
            "PickUp",
            vec![
                Arg::Str("cup".into()),
                Arg::Str("table".into()),
                Arg::Str("table_area".into())
            ]
        ))
    );
}

#[test]
fn import_refuses_what_mdsl_cannot_express() {
    let wrap = |body: &str| {
        format!("<root BTCPP_format=\"4\">\n  <BehaviorTree ID=\"Main\">\n    {body}\n  </BehaviorTree>\n</root>")
    };
    let cases = [
        (
            wrap("<ReactiveSequence><A/><B/></ReactiveSequence>"),
            (3, 5),
            "<ReactiveSequence> has no MDSL equivalent: it re-ticks its earlier children on every tick",
        ),
        (
            wrap("<ReactiveFallback><A/></ReactiveFallback>"),
            (3, 5),
            "<ReactiveFallback> has no MDSL equivalent",
        ),
        (
            wrap("<Sequence>\n      <SequenceWithMemory><A/></SequenceWithMemory>\n    </Sequence>"),
            (4, 7),
            "<SequenceWithMemory> has no MDSL equivalent: after a failure it does not start again from its first child",
        ),
        (
            wrap(r#"<Parallel success_count="2" failure_count="1"><A/><B/></Parallel>"#),
            (3, 5),
            "<Parallel> has no MDSL equivalent",
        ),
        (
            wrap(r#"<ParallelAll max_failures="1"><A/><B/></ParallelAll>"#),
            (3, 5),
            "max_failures=\"1\" of 2 children",
        ),
        (
            wrap(r#"<Timeout msec="10"><A/></Timeout>"#),
            (3, 5),
            "<Timeout> has no MDSL equivalent",
        ),
        (
            wrap(r#"<Script code="x:=1"/>"#),
            (3, 5),
            "<Script> has no MDSL equivalent",
        ),
        (
            wrap("<AlwaysSuccess/>"),
            (3, 5),
            "<AlwaysSuccess> has no MDSL equivalent",
        ),
        (
            wrap(r#"<A _skipIf="x == 1"/>"#),
            (3, 8),
            "<A>: the _skipIf attribute has no MDSL equivalent",
        ),
        (
            wrap(r#"<SubTree ID="Main"/>"#),
            (3, 14),
            "refers to the main tree",
        ),
        (
            wrap(r#"<SubTree ID="Other"/>"#),
            (3, 14),
            "refers to a tree this document does not define",
        ),
        (
            wrap(r#"<RetryUntilSuccessful num_attempts="{n}"><A/></RetryUntilSuccessful>"#),
            (3, 27),
            "reads the count from the blackboard at run time",
        ),
        (
            wrap(r#"<Repeat num_cycles="-2"><A/></Repeat>"#),
            (3, 13),
            "must be -1 (forever) or a non-negative integer",
        ),
        (
            wrap("<Inverter><A/><B/></Inverter>"),
            (3, 5),
            "<Inverter> is a decorator and must have exactly one child, found 2",
        ),
        (
            wrap("<Sequence/>"),
            (3, 5),
            "<Sequence> must have at least one child",
        ),
        (
            wrap("<Custom><A/></Custom>"),
            (3, 5),
            "<Custom> has children",
        ),
        (
            wrap(r#"<A x="1"/><B/>"#),
            (2, 3),
            "must contain exactly one node, found 2",
        ),
        (
            "<root BTCPP_format=\"3\"><BehaviorTree ID=\"Main\"><A/></BehaviorTree></root>".into(),
            (1, 7),
            "only BehaviorTree.CPP v4 XML is read",
        ),
        (
            "<root><BehaviorTree ID=\"A\"><X/></BehaviorTree><BehaviorTree ID=\"B\"><X/></BehaviorTree></root>".into(),
            (1, 1),
            "no main_tree_to_execute attribute",
        ),
        (
            "<tree/>".into(),
            (1, 1),
            "expected <root> as the document element",
        ),
        (
            "<root BTCPP_format=\"4\">\n  <BehaviorTree ID=\"Main\">\n    <A>\n  </BehaviorTree>\n</root>".into(),
            (4, 3),
            "malformed XML: expected 'A' tag, not 'BehaviorTree'",
        ),
    ];
    for (xml, (line, col), expected) in cases {
        let e = import(&xml).expect_err(&xml);
        assert!(
            e.message.contains(expected),
            "for {xml}\n  expected: {expected}\n  got: {e}"
        );
        assert_eq!((e.line, e.col), (line, col), "position for {xml}: {e}");
    }

    // A loop beside the other children of a ParallelAll, directly or through a SubTree.
    let looped = r#"<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <ParallelAll max_failures="2">
      <A/>
      <SubTree ID="S"/>
    </ParallelAll>
  </BehaviorTree>
  <BehaviorTree ID="S"><Sequence><B/><Repeat num_cycles="2"><C/></Repeat></Sequence></BehaviorTree>
</root>"#;
    let e = import(looped).unwrap_err();
    assert!(
        e.message.starts_with(
            "<Repeat> inside the <ParallelAll> at line 3, col 5 has no MDSL equivalent"
        ),
        "{e}"
    );
    assert_eq!((e.line, e.col), (8, 38));
    let zero = looped.replace("num_cycles=\"2\"", "num_cycles=\"0\"");
    import(&zero).expect("a loop of zero iterations resolves at once in both");

    let model = r#"<root BTCPP_format="4">
  <BehaviorTree ID="Main"><PickUp object="cup" colour="red"/></BehaviorTree>
  <TreeNodesModel><Action ID="PickUp"><input_port name="object"/></Action></TreeNodesModel>
</root>"#;
    let e = import(model).unwrap_err();
    assert!(
        e.message
            .contains("the port 'colour' is not declared for 'PickUp' in the <TreeNodesModel>"),
        "{e}"
    );
    assert_eq!((e.line, e.col), (2, 48));

    let gap = r#"<root BTCPP_format="4">
  <BehaviorTree ID="Main"><PickUp location="x"/></BehaviorTree>
  <TreeNodesModel><Action ID="PickUp"><input_port name="object"/><input_port name="location"/></Action></TreeNodesModel>
</root>"#;
    let e = import(gap).unwrap_err();
    assert!(
        e.message
            .contains("the port 'object' is not given but the later port 'location' is"),
        "{e}"
    );

    let typed = r#"<root BTCPP_format="4">
  <BehaviorTree ID="Main"><Move speed="fast"/></BehaviorTree>
  <TreeNodesModel><Action ID="Move"><input_port name="speed" type="double"/></Action></TreeNodesModel>
</root>"#;
    let e = import(typed).unwrap_err();
    assert!(
        e.message
            .contains("is declared double but its value \"fast\" is not a number"),
        "{e}"
    );
}

#[test]
fn mdsl_xml_mdsl_round_trip() {
    let cases = [
        cafe(10),
        r#"root {
    sequence {
        selector { condition [IsFull, 2.5, true] action [Fill, $cup, "x & <y>"] }
        all { action [A] action [B] action [C] }
        repeat { flip { action [D] } }
        repeat [4] { succeed { action [E, 0] } }
        retry { fail { action [F, -1e-7] } }
        retry [0] { wait [250] }
        wait
        branch [Sub]
        branch [Sub]
    }
}
root [Sub] { sequence { action [G, "tab\there"] branch [Deeper] } }
root [Deeper] { condition [H, false, "line\nbreak"] }"#
            .to_string(),
    ];
    for text in &cases {
        let t = tree(text);
        for opts in [
            ExportOptions::default(),
            ExportOptions {
                port_names: Some(&paper_ports),
                instance_names: true,
                ..Default::default()
            },
        ] {
            let xml = export_with(&t, &opts).unwrap();
            let back = import(&xml).unwrap_or_else(|e| panic!("{e}\n{xml}"));
            assert!(
                back.same_structure(&t),
                "round trip changed the tree:\n{xml}\n{}",
                mdsl::print(&back)
            );
            assert_eq!(export_with(&back, &opts).unwrap(), xml, "export is stable");
        }
    }
}

// ---------------------------------------------------------------------------------------------------------
// Real BehaviorTree.CPP against this project's executor

/// One scripted result of a leaf call.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum R {
    S,
    F,
    Run,
}

impl R {
    fn btcpp(self) -> &'static str {
        match self {
            R::S => "SUCCESS",
            R::F => "FAILURE",
            R::Run => "RUNNING",
        }
    }
}

/// What a run did: final outcome and the leaves called, in order, by instance name.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Run {
    status: String,
    calls: Vec<String>,
    halts: Vec<String>,
}

/// Scripted leaves for the executor: each leaf node answers its script in order, then `default`.
struct Scripted {
    scripts: HashMap<NodeId, VecDeque<R>>,
    default: R,
    calls: Vec<String>,
    halts: Vec<String>,
}

impl Scripted {
    fn next(&mut self, node: NodeId) -> R {
        self.calls.push(instance_name(node));
        self.scripts
            .get_mut(&node)
            .and_then(VecDeque::pop_front)
            .unwrap_or(self.default)
    }
}

impl Leaves for Scripted {
    fn action(&mut self, ctx: &LeafCtx, _call: &Call) -> Result<LeafStatus, String> {
        Ok(match self.next(ctx.node) {
            R::S => LeafStatus::Succeeded,
            R::F => LeafStatus::Failed,
            R::Run => LeafStatus::Running,
        })
    }

    fn abort(&mut self, ctx: &LeafCtx, _call: &Call) {
        self.halts.push(instance_name(ctx.node));
    }

    fn condition(&mut self, ctx: &LeafCtx, _call: &Call) -> Result<bool, String> {
        match self.next(ctx.node) {
            R::S => Ok(true),
            R::F => Ok(false),
            R::Run => Err("a condition cannot answer RUNNING".into()),
        }
    }

    fn delta_time(&mut self) -> f64 {
        0.001
    }
}

/// A tree and per-leaf scripts, keyed by the leaves' positions among the tree's leaves in pre-order.
struct Case {
    tree: Tree,
    scripts: HashMap<NodeId, Vec<R>>,
    default: R,
}

fn leaves_of(t: &Tree) -> Vec<NodeId> {
    t.all_preorder()
        .into_iter()
        .filter(|&id| {
            matches!(
                t.node(id).kind,
                NodeKind::Action(_) | NodeKind::Condition(_)
            )
        })
        .collect()
}

impl Case {
    /// `scripts[i]` is the script of the i-th action/condition in pre-order over all roots.
    fn new(text: &str, scripts: &[&[R]], default: R) -> Case {
        let t = tree(text);
        let leaves = leaves_of(&t);
        assert!(scripts.len() <= leaves.len(), "more scripts than leaves");
        let scripts = leaves
            .iter()
            .zip(scripts)
            .map(|(&id, s)| (id, s.to_vec()))
            .collect();
        Case {
            tree: t,
            scripts,
            default,
        }
    }

    fn btcpp_json(&self) -> Value {
        let xml = export_with(
            &self.tree,
            &ExportOptions {
                instance_names: true,
                omit_ports: true,
                ..Default::default()
            },
        )
        .unwrap_or_else(|e| panic!("{e}"));
        let mut actions = Vec::new();
        let mut conditions = Vec::new();
        for id in leaves_of(&self.tree) {
            match &self.tree.node(id).kind {
                NodeKind::Action(c) if !actions.contains(&c.name) => actions.push(c.name.clone()),
                NodeKind::Condition(c) if !conditions.contains(&c.name) => {
                    conditions.push(c.name.clone())
                }
                _ => {}
            }
        }
        let scripts: serde_json::Map<String, Value> = self
            .scripts
            .iter()
            .map(|(id, s)| {
                (
                    instance_name(*id),
                    Value::from(s.iter().map(|r| r.btcpp()).collect::<Vec<_>>()),
                )
            })
            .collect();
        json!({
            "xml": xml,
            "actions": actions,
            "conditions": conditions,
            "scripts": scripts,
            "default": self.default.btcpp(),
            "max_ticks": 500,
        })
    }

    fn run_ours(&self) -> Run {
        let mut ex = Executor::new(&self.tree, Options::seeded(1)).expect("executor builds");
        let mut leaves = Scripted {
            scripts: self
                .scripts
                .iter()
                .map(|(&id, s)| (id, s.iter().copied().collect()))
                .collect(),
            default: self.default,
            calls: Vec::new(),
            halts: Vec::new(),
        };
        let mut steps = 0;
        loop {
            let report = ex.step(&mut leaves);
            if let Some(e) = report.error {
                panic!("executor error: {e}");
            }
            steps += 1;
            if report.root != State::Running || steps >= 2000 {
                break;
            }
        }
        let status = match ex.root_state() {
            State::Succeeded => "SUCCESS",
            State::Failed => "FAILURE",
            _ => "RUNNING",
        };
        Run {
            status: status.into(),
            calls: leaves.calls,
            halts: leaves.halts,
        }
    }
}

/// Runs cases through tests/btcpp/run_btcpp.py in one Python process. Fails (does not skip) when Python or
/// behaviortreepy is missing: CI installs `behaviortreepy==0.1.4` (see tests/run.sh).
fn run_btcpp(cases: &[Value]) -> Vec<Run> {
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/btcpp/run_btcpp.py");
    let python = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
    let mut child = Command::new(&python)
        .arg(script)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| {
            panic!("cannot start {python} for the BehaviorTree.CPP comparison ({e}); install Python 3 and `python3 -m pip install behaviortreepy==0.1.4`")
        });
    child
        .stdin
        .take()
        .unwrap()
        .write_all(Value::from(cases.to_vec()).to_string().as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    if out.status.code() == Some(2) {
        panic!(
            "BehaviorTree.CPP is not available for the comparison tests: {stdout}\n\
             (CI installs it; locally run `python3 -m pip install behaviortreepy==0.1.4`)"
        );
    }
    let results: Value = serde_json::from_str(&stdout).unwrap_or_else(|e| {
        panic!(
            "run_btcpp.py printed no JSON ({e}):\n{stdout}\n{}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    let results = results.as_array().expect("an array of results");
    assert_eq!(results.len(), cases.len());
    results
        .iter()
        .zip(cases)
        .map(|(r, case)| {
            if let Some(e) = r.get("error") {
                panic!("{e}\nfor XML:\n{}", case["xml"].as_str().unwrap());
            }
            let names = |k: &str| -> Vec<String> {
                r[k].as_array()
                    .unwrap()
                    .iter()
                    .map(|v| v.as_str().unwrap().to_string())
                    .collect()
            };
            Run {
                status: r["status"].as_str().unwrap().to_string(),
                calls: names("calls"),
                halts: names("halts"),
            }
        })
        .collect()
}

/// Runs every case in both and requires the same outcome, leaf call order and halts.
fn compare(cases: &[Case]) -> Vec<Run> {
    let inputs: Vec<Value> = cases.iter().map(Case::btcpp_json).collect();
    let theirs = run_btcpp(&inputs);
    let mut runs = Vec::new();
    for ((case, input), theirs) in cases.iter().zip(&inputs).zip(theirs) {
        let ours = case.run_ours();
        assert_eq!(
            ours,
            theirs,
            "executor (left) and BehaviorTree.CPP (right) differ for\n{}\nXML:\n{}",
            mdsl::print(&case.tree),
            input["xml"].as_str().unwrap()
        );
        runs.push(ours);
    }
    runs
}

use R::{Run as Rn, F, S};

#[test]
fn btcpp_cafe_template_matches_the_executor() {
    // Leaves in pre-order: GoalCheck(1), PickUp, PourOut, Place, GoalCheck(2).
    let cup_has_liquid = Case::new(
        &cafe(10),
        &[
            &[F],
            &[Rn, Rn, S, S, S],
            &[Rn, S, S, S],
            &[F, S, S],
            &[F, S],
        ],
        F,
    );
    let cup_empty = Case::new(&cafe(10), &[&[S]], F);
    let never = Case::new(
        &cafe(3),
        &[&[F], &[S, S, S], &[S, S, S], &[S, S, S], &[]],
        F,
    );
    let runs = compare(&[cup_has_liquid, cup_empty, never]);

    // Cup with liquid: the first attempt's Place fails, the second attempt succeeds and the goal holds.
    assert_eq!(runs[0].status, "SUCCESS");
    let names = |t: &Tree| -> Vec<String> { leaves_of(t).into_iter().map(instance_name).collect() };
    let t = tree(&cafe(10));
    let l = names(&t);
    let expected: Vec<&String> = vec![
        &l[0], &l[1], &l[1], &l[1], &l[2], &l[2], &l[3], // attempt 1: Place fails
        &l[1], &l[2], &l[3], &l[4], // attempt 2: GoalCheck fails
        &l[1], &l[2], &l[3], &l[4], // attempt 3: goal holds
    ];
    assert_eq!(runs[0].calls.iter().collect::<Vec<_>>(), expected);
    // Cup already empty: one GoalCheck and done.
    assert_eq!(runs[1].status, "SUCCESS");
    assert_eq!(runs[1].calls, vec![l[0].clone()]);
    // The goal never holds: three full attempts, then FAILURE.
    assert_eq!(runs[2].status, "FAILURE");
    assert_eq!(runs[2].calls.len(), 1 + 3 * 4);
}

#[test]
fn btcpp_nested_composites_match_the_executor() {
    let nested = r#"root {
    sequence {
        selector {
            condition [A]
            sequence { action [B] condition [C] action [D] }
            action [E]
        }
        sequence {
            action [F]
            selector { condition [G] condition [H] }
            action [I]
        }
    }
}"#;
    let cases = vec![
        // A fails, B runs then succeeds, C fails mid-sequence, E succeeds; F, G fails, H ok, I ok.
        Case::new(
            nested,
            &[
                &[F],
                &[Rn, S],
                &[F],
                &[],
                &[Rn, Rn, S],
                &[S],
                &[F],
                &[S],
                &[S],
            ],
            F,
        ),
        // Everything in the first selector fails: the whole tree fails without touching F..I.
        Case::new(nested, &[&[F], &[S], &[S], &[F], &[F]], S),
        // The second sequence fails in its middle selector.
        Case::new(nested, &[&[S], &[], &[], &[], &[], &[Rn, S], &[F], &[F]], S),
        // All succeed.
        Case::new(nested, &[], S),
    ];
    compare(&cases);
}

#[test]
fn btcpp_decorators_and_counts_match_the_executor() {
    let cases = vec![
        Case::new(
            "root { sequence { flip { condition [A] } succeed { action [B] } fail { action [C] } } }",
            &[&[F], &[F]],
            F,
        ),
        Case::new(
            "root { selector { fail { action [C] } flip { action [D] } succeed { action [E] } } }",
            &[&[Rn, S], &[S]],
            F,
        ),
        // retry [3] over an always-failing child: three calls, then FAILURE.
        Case::new("root { retry [3] { action [A] } }", &[], F),
        // ... and succeeding on the second attempt, with a running call in between.
        Case::new("root { retry [3] { action [A] } }", &[&[F, Rn, S]], F),
        Case::new("root { retry [0] { action [A] } }", &[], S),
        // retry forever until the fifth attempt succeeds.
        Case::new("root { retry { sequence { action [A] condition [B] } } }", &[&[], &[F, F, F, F, S]], S),
        // repeat [3] over an always-succeeding child, and one that fails on the third iteration.
        Case::new("root { repeat [3] { action [A] } }", &[], S),
        Case::new("root { repeat [3] { sequence { action [A] condition [B] } } }", &[&[S, Rn, S, S], &[S, S, F]], S),
        Case::new("root { repeat [0] { action [A] } }", &[], F),
        // repeat forever until the child fails.
        Case::new("root { repeat { action [A] } }", &[&[S, S, Rn, S, F]], S),
        // Nested loops.
        Case::new(
            "root { repeat [2] { retry [2] { sequence { action [A] flip { condition [B] } } } } }",
            &[&[], &[S, F, S, F]],
            S,
        ),
    ];
    compare(&cases);
}

#[test]
fn btcpp_subtrees_and_all_match_the_executor() {
    let cases = vec![
        Case::new(
            r#"root {
    sequence {
        branch [Fetch]
        selector { branch [Check] action [Ask] }
        branch [Fetch]
    }
}
root [Fetch] { sequence { action [Go] action [Grab] } }
root [Check] { flip { condition [Missing] } }"#,
            &[&[], &[Rn, S, Rn, Rn, S], &[S], &[S]],
            S,
        ),
        // all: every child runs to the end; FAILURE only when all failed.
        Case::new(
            "root { all { action [A] action [B] condition [C] } }",
            &[&[Rn, Rn, F], &[Rn, S], &[F]],
            S,
        ),
        Case::new(
            "root { all { action [A] action [B] } }",
            &[&[Rn, F], &[F]],
            S,
        ),
        Case::new(
            "root { retry [2] { all { sequence { action [A] action [B] } action [C] } } }",
            &[&[S, Rn, S], &[Rn, F, F], &[F, Rn, F]],
            S,
        ),
    ];
    compare(&cases);
}

#[test]
fn btcpp_wait_matches_the_executor() {
    // Sleep counts wall-clock time and the executor the host's delta time; outcome and calls agree.
    let cases = vec![Case::new(
        "root { sequence { action [A] wait [5] retry [2] { sequence { wait [0] action [B] } } } }",
        &[&[Rn, S], &[F, S]],
        S,
    )];
    compare(&cases);
}

/// A small deterministic generator for the generated comparisons.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
}

/// An MDSL subtree made only of nodes that export, with bounded loops so every run ends.
fn gen_node(r: &mut Rng, depth: u32, out: &mut String, subtrees: bool) {
    let leaf = depth == 0 || r.below(10) < 2;
    if leaf {
        match r.below(10) {
            0..=5 => out.push_str(&format!("action [A{}]", r.below(3))),
            6..=8 => out.push_str(&format!("condition [C{}]", r.below(2))),
            _ if subtrees => out.push_str("branch [Sub]"),
            _ => out.push_str("action [A0]"),
        }
        return;
    }
    match r.below(9) {
        0..=4 => {
            out.push_str(
                ["sequence", "selector", "all", "sequence", "selector"][r.below(5) as usize],
            );
            out.push_str(" { ");
            for _ in 0..2 + r.below(3) {
                gen_node(r, depth - 1, out, subtrees);
                out.push(' ');
            }
            out.push('}');
        }
        5 => out.push_str(&format!("repeat [{}] {{ ", r.below(4))),
        6 => out.push_str(&format!("retry [{}] {{ ", r.below(4))),
        _ => out.push_str(["flip { ", "succeed { ", "fail { "][r.below(3) as usize]),
    }
    if !out.ends_with('}') {
        gen_node(r, depth - 1, out, subtrees);
        out.push_str(" }");
    }
}

#[test]
fn btcpp_generated_trees_match_the_executor() {
    let mut r = Rng(0x5eed);
    let mut cases = Vec::new();
    let mut refused = 0;
    while cases.len() < 200 {
        let mut main = String::new();
        gen_node(&mut r, 4, &mut main, true);
        let mut sub = String::new();
        gen_node(&mut r, 2, &mut sub, false);
        let text = format!("root {{ {main} }}\nroot [Sub] {{ {sub} }}");
        let t = tree(&text);
        if let Err(e) = export(&t) {
            // The only refusal the generator can hit: a loop running beside the other children of an all.
            assert!(
                e.message.contains("runs beside the other children of all"),
                "{e}"
            );
            refused += 1;
            continue;
        }
        let back = import(&export(&t).unwrap()).unwrap();
        assert!(back.same_structure(&t), "XML round trip changed\n{text}");
        let leaves = leaves_of(&t);
        let scripts: Vec<Vec<R>> = leaves
            .iter()
            .map(|&id| {
                let condition = matches!(t.node(id).kind, NodeKind::Condition(_));
                (0..r.below(8))
                    .map(|_| match r.below(if condition { 2 } else { 3 }) {
                        0 => S,
                        1 => F,
                        _ => Rn,
                    })
                    .collect()
            })
            .collect();
        let refs: Vec<&[R]> = scripts.iter().map(Vec::as_slice).collect();
        let default = if r.below(2) == 0 { S } else { F };
        cases.push(Case::new(&text, &refs, default));
    }
    let runs = compare(&cases);
    // The generator exercises both outcomes and non-trivial call sequences.
    assert!(runs.iter().any(|r| r.status == "SUCCESS"));
    assert!(runs.iter().any(|r| r.status == "FAILURE"));
    assert!(refused < cases.len(), "{refused} refused");
    let long = runs.iter().filter(|r| r.calls.len() >= 5).count();
    assert!(
        long > 40,
        "only {long} of {} runs made 5 calls or more",
        runs.len()
    );
}

/// Why `parallel`, `race` and `SequenceWithMemory` are refused: run the closest BT.CPP nodes and show they call
/// leaves differently from the executor.
#[test]
fn btcpp_near_equivalents_really_differ() {
    // Mistreevous parallel { A fails, B } updates B in the same step; BT.CPP's Parallel stops at A.
    let t = tree("root { parallel { action [A] action [B] } }");
    let leaves = leaves_of(&t);
    let (a, b) = (instance_name(leaves[0]), instance_name(leaves[1]));
    let case = Case {
        tree: t,
        scripts: [(leaves[0], vec![F]), (leaves[1], vec![S])].into(),
        default: S,
    };
    let ours = case.run_ours();
    assert_eq!(ours.calls, vec![a.clone(), b.clone()]);
    let parallel = format!(
        r#"<root BTCPP_format="4"><BehaviorTree ID="Main"><Parallel success_count="2" failure_count="1"><A name="{a}"/><B name="{b}"/></Parallel></BehaviorTree></root>"#
    );
    // The same race shape: B is never ticked once A succeeds.
    let race = format!(
        r#"<root BTCPP_format="4"><BehaviorTree ID="Main"><Parallel success_count="1" failure_count="2"><A name="{a}"/><B name="{b}"/></Parallel></BehaviorTree></root>"#
    );
    // SequenceWithMemory inside a retry re-ticks only the failed child; the executor starts over.
    let t = tree("root { retry [2] { sequence { action [A] action [B] } } }");
    let leaves2 = leaves_of(&t);
    let (a2, b2) = (instance_name(leaves2[0]), instance_name(leaves2[1]));
    let seq = Case {
        tree: t,
        scripts: [(leaves2[1], vec![F, S])].into(),
        default: S,
    };
    let ours_seq = seq.run_ours();
    assert_eq!(
        ours_seq.calls,
        vec![a2.clone(), b2.clone(), a2.clone(), b2.clone()]
    );
    let with_memory = format!(
        r#"<root BTCPP_format="4"><BehaviorTree ID="Main"><RetryUntilSuccessful num_attempts="2"><SequenceWithMemory><A name="{a2}"/><B name="{b2}"/></SequenceWithMemory></RetryUntilSuccessful></BehaviorTree></root>"#
    );
    // A repeat beside another child of an all: BT.CPP makes the second iteration in the same tick.
    let t = tree("root { all { repeat [2] { action [A] } action [B] } }");
    let leaves3 = leaves_of(&t);
    let (a3, b3) = (instance_name(leaves3[0]), instance_name(leaves3[1]));
    let looped = Case {
        tree: t,
        scripts: [(leaves3[0], vec![Rn, S, S]), (leaves3[1], vec![Rn, Rn, S])].into(),
        default: S,
    };
    let ours_looped = looped.run_ours();
    assert_eq!(
        ours_looped.calls,
        vec![
            a3.clone(),
            b3.clone(),
            a3.clone(),
            b3.clone(),
            a3.clone(),
            b3.clone()
        ]
    );
    let e = export(&looped.tree).unwrap_err();
    assert!(
        e.message.contains("runs beside the other children of all"),
        "{e}"
    );
    let all_repeat = format!(
        r#"<root BTCPP_format="4"><BehaviorTree ID="Main"><ParallelAll max_failures="2"><Repeat num_cycles="2"><A name="{a3}"/></Repeat><B name="{b3}"/></ParallelAll></BehaviorTree></root>"#
    );
    let mut exported = seq.btcpp_json();
    let inputs = vec![
        json!({"xml": parallel, "actions": ["A", "B"], "scripts": {a.clone(): ["FAILURE"], b.clone(): ["SUCCESS"]}, "default": "SUCCESS"}),
        json!({"xml": race, "actions": ["A", "B"], "scripts": {a.clone(): ["SUCCESS"], b.clone(): ["FAILURE"]}, "default": "SUCCESS"}),
        json!({"xml": with_memory, "actions": ["A", "B"], "scripts": {b2.clone(): ["FAILURE", "SUCCESS"]}, "default": "SUCCESS"}),
        exported.take(),
        json!({"xml": all_repeat, "actions": ["A", "B"], "scripts": {a3.clone(): ["RUNNING", "SUCCESS", "SUCCESS"], b3.clone(): ["RUNNING", "RUNNING", "SUCCESS"]}, "default": "SUCCESS"}),
    ];
    let theirs = run_btcpp(&inputs);
    assert_eq!(theirs[0].status, "FAILURE");
    assert_eq!(
        theirs[0].calls,
        vec![a.clone()],
        "BT.CPP Parallel never ticks B"
    );
    assert_eq!(theirs[1].status, "SUCCESS");
    assert_eq!(
        theirs[1].calls,
        vec![a.clone()],
        "BT.CPP Parallel never ticks B"
    );
    assert_eq!(
        theirs[2].calls,
        vec![a2.clone(), b2.clone(), b2.clone()],
        "SequenceWithMemory re-ticks only B"
    );
    // The exported <Sequence> matches the executor.
    assert_eq!(theirs[3], ours_seq);
    assert_eq!(theirs[4].status, ours_looped.status);
    assert_eq!(
        theirs[4].calls,
        vec![
            a3.clone(),
            b3.clone(),
            a3.clone(),
            a3.clone(),
            b3.clone(),
            b3.clone()
        ],
        "BT.CPP's Repeat runs both iterations of A before B's second call"
    );
}

#[test]
fn btcpp_loads_the_exported_cafe_tree_with_retry_unbounded() {
    // `retry` with no count exports as num_attempts="-1" and retries until success in BT.CPP as well.
    let text = cafe(10).replace("retry [10]", "retry");
    let case = Case::new(
        &text,
        &[&[F], &[], &[], &[], &[F, F, F, F, F, F, F, F, F, F, F, S]],
        S,
    );
    let runs = compare(&[case]);
    assert_eq!(runs[0].status, "SUCCESS");
    assert_eq!(runs[0].calls.len(), 1 + 12 * 4);
    assert!(matches!(
        tree(&text).node(leaves_of(&tree(&text))[0]).kind,
        NodeKind::Action(_)
    ));
    let _ = Count::Unbounded;
}
