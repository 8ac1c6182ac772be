//! Generated large inputs for every reader, shared by the corpus replay test (which reads each 1 MB input
//! once: no panic, no hang) and the `linear` benchmark (which times 100 KB against 1 MB in the same run).

use bt_builder::fuzzing;
use std::time::{Duration, Instant};

/// Every shape of every reader.
pub fn all_shapes() -> Vec<Shape> {
    let mut v = tree_shapes();
    v.extend(scene_shapes());
    v.extend(reply_shapes());
    v
}

// ---------------------------------------------------------------------------------------------------------
// Linear time

/// The fastest of `runs` runs of `f` on `input`.
fn fastest(f: fn(&[u8]), input: &[u8], runs: usize) -> Duration {
    (0..runs)
        .map(|_| {
            let t = Instant::now();
            f(input);
            t.elapsed()
        })
        .min()
        .expect("at least one run")
}

/// A text of about `size` bytes: `head`, then `unit(i)` for i = 0, 1, ... until the size is reached, then
/// `tail(n)` with the number of units written.
fn repeated(
    size: usize,
    head: &str,
    unit: impl Fn(usize) -> String,
    tail: impl Fn(usize) -> String,
) -> String {
    let mut s = String::from(head);
    let mut i = 0;
    while s.len() < size {
        s.push_str(&unit(i));
        i += 1;
    }
    s.push_str(&tail(i));
    s
}

/// One generated input shape for a parser: a name, the entry function that runs it, a generator of a text of
/// about the given size, and a check that the generated text is read as intended (so the time measured is
/// that of reading a whole valid input, not of an early error).
pub struct Shape {
    pub name: &'static str,
    pub entry: fn(&[u8]),
    pub make: fn(usize) -> String,
    pub accepted: fn(&str) -> bool,
}

pub const SMALL: usize = 100_000;
pub const BIG: usize = 1_000_000;

/// Times every shape at 100 KB and at 1 MB (the fastest of a few runs each) and returns the table lines and
/// the names whose 1 MB input took over 40 times as long as the 100 KB one (a ratio near 10 is linear).
pub fn measure(shapes: &[Shape]) -> (Vec<String>, Vec<&'static str>) {
    let mut lines = Vec::new();
    let mut slow = Vec::new();
    for s in shapes {
        let small = (s.make)(SMALL);
        let big = (s.make)(BIG);
        assert!(
            (s.accepted)(&small) && (s.accepted)(&big),
            "{}: the generated input is not read as intended:\n{}",
            s.name,
            &small[..small.len().min(600)]
        );
        let t_small = fastest(s.entry, small.as_bytes(), 3);
        let t_big = fastest(s.entry, big.as_bytes(), 2);
        let ratio = t_big.as_secs_f64() / t_small.as_secs_f64().max(1e-6);
        let line = format!(
            "{:<28} {:>9} B {:>9.2} ms   {:>9} B {:>9.2} ms   ratio {:>5.1}",
            s.name,
            small.len(),
            t_small.as_secs_f64() * 1e3,
            big.len(),
            t_big.as_secs_f64() * 1e3,
            ratio
        );
        lines.push(line);
        if ratio > 40.0 {
            slow.push(s.name);
        }
    }
    (lines, slow)
}

// Trees.

fn mdsl_ok(t: &str) -> bool {
    bt_builder::format::mdsl::parse(t).is_ok()
}

fn json_ok(t: &str) -> bool {
    bt_builder::format::json::import(t).is_ok()
}

fn btcpp_ok(t: &str) -> bool {
    bt_builder::format::btcpp::import(t).is_ok()
}

fn mdsl_tree(t: &str) -> bt_builder::tree::Tree {
    bt_builder::format::mdsl::parse(t).unwrap()
}

/// One sequence of many leaves with arguments, guards and callbacks.
fn mdsl_wide(size: usize) -> String {
    repeated(
        size,
        "root {\n    sequence {\n",
        |i| {
            format!(
                "        action [PickUp, \"cup_{i}\", {i}.5, $hand, true, null] while(IsOk, {i}) entry(Log, \"x\")\n"
            )
        },
        |_| "    }\n}\n".into(),
    )
}

/// Plain leaves only (what BT.CPP can express too).
fn mdsl_plain(size: usize) -> String {
    repeated(
        size,
        "root {\n    sequence {\n",
        |i| {
            format!("        action [PickUp, \"cup_{i}\", \"table\", 3]\n        condition [Full, \"cup_{i}\"]\n")
        },
        |_| "    }\n}\n".into(),
    )
}

/// Chains of 40 named roots, each root reaching the next through a branch; the main root reaches every chain.
fn mdsl_branch_chains(size: usize) -> String {
    repeated(
        size,
        "",
        |i| match i % 40 {
            39 => format!("root [r{i}] {{ action [End, {i}] }}\n"),
            _ => format!(
                "root [r{i}] {{ sequence {{ action [A, {i}] branch [r{}] }} }}\n",
                i + 1
            ),
        },
        |n| {
            let starts: String = (0..n)
                .step_by(40)
                .map(|i| format!(" branch [r{i}]"))
                .collect();
            format!("root [r{n}] {{ action [End] }}\nroot {{ sequence {{{starts} }} }}\n")
        },
    )
}

/// The same, each root reaching the next twice: 2^40 paths through each chain.
fn mdsl_branch_diamonds(size: usize) -> String {
    repeated(
        size,
        "",
        |i| match i % 40 {
            39 => format!("root [r{i}] {{ action [End, {i}] }}\n"),
            _ => format!(
                "root [r{i}] {{ sequence {{ branch [r{0}] branch [r{0}] }} }}\n",
                i + 1
            ),
        },
        |n| {
            let starts: String = (0..n)
                .step_by(40)
                .map(|i| format!(" branch [r{i}]"))
                .collect();
            format!("root [r{n}] {{ action [End] }}\nroot {{ sequence {{{starts} }} }}\n")
        },
    )
}

/// One chain of references as long as the input: deeper than any reader accepts.
fn mdsl_endless_chain(size: usize) -> String {
    repeated(
        size,
        "root { branch [r0] }\n",
        |i| {
            format!(
                "root [r{i}] {{ sequence {{ action [A, {i}] branch [r{}] }} }}\n",
                i + 1
            )
        },
        |n| format!("root [r{n}] {{ action [End] }}\n"),
    )
}

/// Decorators nested as deep as the input: deeper than any reader accepts.
fn mdsl_endless_nesting(size: usize) -> String {
    let n = size / 9;
    format!(
        "root {{ {}action [a] {}}}",
        "flip { ".repeat(n),
        "} ".repeat(n)
    )
}

fn too_deep(e: Result<bt_builder::tree::Tree, bt_builder::format::ParseError>) -> bool {
    e.is_err_and(|e| e.message.contains("deeper than 128"))
}

/// Many named roots, each a hundred decorators deep.
fn mdsl_deep_roots(size: usize) -> String {
    repeated(
        size,
        "root { action [Main] }\n",
        |i| {
            format!(
                "root [d{i}] {{ {}action [Leaf] {} }}\n",
                "flip { ".repeat(100),
                "} ".repeat(100)
            )
        },
        |_| String::new(),
    )
}

/// Comments, strings with punctuation, and mixed case keywords between the leaves.
fn mdsl_comments(size: usize) -> String {
    repeated(
        size,
        "/* a tree */\nROOT {\n    Sequence {\n",
        |i| {
            format!("        /* step {i}: {{ [ ( , */ ACTION [Say, \"text {i}, with (parens) [brackets] and {{braces}}\"]\n")
        },
        |_| "    }\n}\n".into(),
    )
}

/// One leaf with a string argument as long as the input.
fn mdsl_long_string(size: usize) -> String {
    format!("root {{ action [Say, \"{}\"] }}", "word, ".repeat(size / 6))
}

fn to_json(mdsl: String) -> String {
    bt_builder::format::json::export_string(&mdsl_tree(&mdsl))
}

fn to_btcpp(mdsl: String) -> String {
    bt_builder::format::btcpp::export(&mdsl_tree(&mdsl)).unwrap()
}

/// Many `all`s, each reaching the same large subtree: the loop check below `all` must not walk it each time.
fn btcpp_alls_sharing_a_subtree(size: usize) -> String {
    let mut s = String::from(
        "<root BTCPP_format=\"4\" main_tree_to_execute=\"Main\">\n<BehaviorTree ID=\"Main\">\n<Sequence>\n",
    );
    let mut i = 0;
    while s.len() < size / 2 {
        s.push_str(&format!(
            "<ParallelAll max_failures=\"1\"><SubTree ID=\"Big\"/></ParallelAll><!-- {i} -->\n"
        ));
        i += 1;
    }
    s.push_str("</Sequence>\n</BehaviorTree>\n<BehaviorTree ID=\"Big\">\n<Sequence>\n");
    while s.len() < size {
        s.push_str(&format!("<Act x=\"{i}\"/>\n"));
        i += 1;
    }
    s.push_str("</Sequence>\n</BehaviorTree>\n</root>\n");
    s
}

/// A model declaring 200 ports, and leaves giving them all (the most attributes an element may have is 256).
fn btcpp_many_ports(size: usize) -> String {
    let n = 200;
    let mut s = String::from("<root BTCPP_format=\"4\">\n<TreeNodesModel>\n<Action ID=\"Act\">\n");
    for i in 0..n {
        s.push_str(&format!("<input_port name=\"p{i}\" type=\"int\"/>\n"));
    }
    s.push_str("</Action>\n</TreeNodesModel>\n<BehaviorTree ID=\"Main\">\n<Sequence>\n");
    while s.len() < size {
        s.push_str("<Act");
        for i in 0..n {
            s.push_str(&format!(" p{i}=\"{i}\""));
        }
        s.push_str("/>\n");
    }
    s.push_str("</Sequence>\n</BehaviorTree>\n</root>\n");
    s
}

/// One element with as many attributes as the input holds: refused before the XML reader, which would
/// compare every attribute with every earlier one.
fn btcpp_crowded_element(size: usize) -> String {
    let mut s = String::from("<root BTCPP_format=\"4\">\n<BehaviorTree ID=\"Main\">\n<Act");
    let mut i = 0;
    while s.len() < size {
        s.push_str(&format!(" p{i}=\"{i}\""));
        i += 1;
    }
    s.push_str("/>\n</BehaviorTree>\n</root>\n");
    s
}

/// The generated inputs of the tree readers.
pub fn tree_shapes() -> Vec<Shape> {
    vec![
        Shape {
            name: "mdsl: wide",
            entry: fuzzing::mdsl,
            make: mdsl_wide,
            accepted: mdsl_ok,
        },
        Shape {
            name: "mdsl: branch chains",
            entry: fuzzing::mdsl,
            make: mdsl_branch_chains,
            accepted: mdsl_ok,
        },
        Shape {
            name: "mdsl: branch diamonds",
            entry: fuzzing::mdsl,
            make: mdsl_branch_diamonds,
            accepted: mdsl_ok,
        },
        Shape {
            name: "mdsl: deep roots",
            entry: fuzzing::mdsl,
            make: mdsl_deep_roots,
            accepted: mdsl_ok,
        },
        Shape {
            name: "mdsl: comments",
            entry: fuzzing::mdsl,
            make: mdsl_comments,
            accepted: mdsl_ok,
        },
        Shape {
            name: "mdsl: long string",
            entry: fuzzing::mdsl,
            make: mdsl_long_string,
            accepted: mdsl_ok,
        },
        Shape {
            name: "mdsl: endless chain",
            entry: fuzzing::mdsl,
            make: mdsl_endless_chain,
            accepted: |t| too_deep(bt_builder::format::mdsl::parse(t)),
        },
        Shape {
            name: "mdsl: endless nesting",
            entry: fuzzing::mdsl,
            make: mdsl_endless_nesting,
            accepted: |t| too_deep(bt_builder::format::mdsl::parse(t)),
        },
        Shape {
            name: "json: wide",
            entry: fuzzing::json_tree,
            make: |n| to_json(mdsl_wide(n / 5)),
            accepted: json_ok,
        },
        Shape {
            name: "json: branch chains",
            entry: fuzzing::json_tree,
            make: |n| to_json(mdsl_branch_chains(n / 5)),
            accepted: json_ok,
        },
        Shape {
            name: "json: branch diamonds",
            entry: fuzzing::json_tree,
            make: |n| to_json(mdsl_branch_diamonds(n / 5)),
            accepted: json_ok,
        },
        Shape {
            name: "btcpp: wide",
            entry: fuzzing::btcpp,
            make: |n| to_btcpp(mdsl_plain(n)),
            accepted: btcpp_ok,
        },
        Shape {
            name: "btcpp: subtree chains",
            entry: fuzzing::btcpp,
            make: |n| to_btcpp(mdsl_branch_chains(n * 2 / 5)),
            accepted: btcpp_ok,
        },
        Shape {
            name: "btcpp: endless nesting",
            entry: fuzzing::btcpp,
            make: |n| {
                format!("<root BTCPP_format=\"4\"><BehaviorTree ID=\"Main\">{}<A/>{}</BehaviorTree></root>", "<Inverter>".repeat(n / 21), "</Inverter>".repeat(n / 21))
            },
            accepted: |t| too_deep(bt_builder::format::btcpp::import(t)),
        },
        Shape {
            name: "btcpp: alls share a subtree",
            entry: fuzzing::btcpp,
            make: btcpp_alls_sharing_a_subtree,
            accepted: btcpp_ok,
        },
        Shape {
            name: "btcpp: many ports",
            entry: fuzzing::btcpp,
            make: btcpp_many_ports,
            accepted: btcpp_ok,
        },
        Shape {
            name: "btcpp: crowded element",
            entry: fuzzing::btcpp,
            make: btcpp_crowded_element,
            accepted: |t| {
                bt_builder::format::btcpp::import(t)
                    .is_err_and(|e| e.message.contains("more than 256 attributes"))
            },
        },
    ]
}

// Scene files, the robot, traces.

fn env_ok(t: &str) -> bool {
    bt_builder::scene::Environment::from_json_str(t).is_ok()
}

/// Every section with many entries, all referring to one another, and a simulation placing an instance on
/// every asset.
fn environment_big(size: usize) -> String {
    let n = size / 490;
    let join = |f: &dyn Fn(usize) -> String| (0..n).map(f).collect::<Vec<_>>().join(",\n");
    format!(
        r#"{{
"semantic_map_locations": {{ {} }},
"objects_metadata": {{ {} }},
"assets_metadata": [ {} ],
"asset_object_relations": {{ {} }},
"location_asset_relations": {{ {} }},
"simulation": {{
  "assets": {{ {} }},
  "instances": {{ {} }}
}}
}}"#,
        join(&|i| format!(
            r#""loc_{i}": {{"position": [{i}, 0.5, 0], "orientation": [0, 0, 0, 1]}}"#
        )),
        join(&|i| format!(
            r#""obj_{i}": {{"right situation": {{"grasp_type": "power", "hand_laterality": "right"}}}}"#
        )),
        join(&|i| format!(r#""asset_{i}""#)),
        join(&|i| format!(
            r#""asset_{i}": ["(on_something)obj_{i}", "(inside_something, asset_{i})obj_{}"]"#,
            (i + 1) % n
        )),
        join(&|i| format!(r#""loc_{i}": ["asset_{i}"]"#)),
        join(&|i| format!(
            r#""asset_{i}": {{"position": [{i}, 0, 0], "orientation": [0, 0, 0, 1], "shape": "box", "size": [1, 1, 1]}}"#
        )),
        join(&|i| format!(
            r#""inst_{i}": {{"type": "obj_{i}", "asset": "asset_{i}", "state": "on_something", "position": [{i}, 0, 1]}}"#
        )),
    )
}

/// Many assets and relations that all name things the scene does not have: a finding for each, naming
/// what the scene has.
fn environment_unknown_names(size: usize) -> String {
    let n = size / 95;
    let assets: Vec<String> = (0..n).map(|i| format!("\"asset_{i}\"")).collect();
    let rels: Vec<String> = (0..n)
        .map(|i| format!("\"nothing_{i}\": [\"ghost_{i}\"]"))
        .collect();
    let locs: Vec<String> = (0..n)
        .map(|i| format!("\"nowhere_{i}\": [\"none_{i}\"]"))
        .collect();
    format!(
        "{{\"semantic_map_locations\": {{}}, \"objects_metadata\": [\"cup\"], \"assets_metadata\": [{}],\n\"asset_object_relations\": {{{}}},\n\"location_asset_relations\": {{{}}}}}",
        assets.join(", "),
        rels.join(",\n"),
        locs.join(",\n")
    )
}

fn actions_many(size: usize) -> String {
    repeated(
        size,
        "// generated\n{\n  \"Actions\": [\n",
        |i| {
            format!(
                "    {{ \"Node\": \"Act{i}\", // does thing {i} with @object at @location\n      \"@object\": \"\", \"@location\": \"\",\n      \"preconditions\": [\"holding(@object) or hand_empty\"], \"effects\": [\"robot_at(@location)\"], }},\n"
            )
        },
        |_| "  ],\n  \"Conditions\": [ { \"Node\": \"Check\", \"@what\": \"\" } ],\n}\n".into(),
    )
}

fn skills_many(size: usize) -> String {
    let skills = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/robots/cafe_bot/skills.json"
    ))
    .unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&skills).unwrap();
    let nodes = v["nodes"].as_object_mut().unwrap();
    let template = nodes.values().next().unwrap().clone();
    let mut i = 0;
    while serde_json::to_string(nodes).unwrap().len() < size {
        for _ in 0..5 {
            nodes.insert(format!("Node{i}"), template.clone());
            i += 1;
        }
    }
    serde_json::to_string_pretty(&v).unwrap()
}

/// A chain of links, or (`star`) many links on the base.
fn urdf(size: usize, star: bool) -> String {
    repeated(
        size,
        "<?xml version=\"1.0\"?>\n<robot name=\"gen\">\n<material name=\"grey\"><color rgba=\"0.5 0.5 0.5 1\"/></material>\n<link name=\"l0\"><visual><geometry><box size=\"0.1 0.1 0.1\"/></geometry><material name=\"grey\"/></visual></link>\n",
        |i| {
            let parent = if star { 0 } else { i };
            format!(
                "<link name=\"l{}\"><visual><origin xyz=\"0 0 0.1\" rpy=\"0 0 0\"/><geometry><cylinder radius=\"0.02\" length=\"0.1\"/></geometry></visual></link>\n<joint name=\"j{i}\" type=\"revolute\"><parent link=\"l{parent}\"/><child link=\"l{}\"/><origin xyz=\"0 0 0.1\" rpy=\"0 0 0\"/><axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/></joint>\n",
                i + 1,
                i + 1
            )
        },
        |_| "</robot>\n".into(),
    )
}

/// A run of many steps over a few instances: each step a leaf starts and finishes.
fn trace_long(size: usize) -> String {
    let header = r#"{"type":"header","version":1,"seed":7,"instances":[{"node":0,"parent":null,"label":"root"},{"node":1,"parent":0,"label":"repeat"},{"node":2,"parent":1,"label":"action A"}]}"#;
    repeated(
        size,
        &format!("{header}\n{{\"type\":\"event\",\"tick\":1,\"instance\":0,\"node\":0,\"from\":\"ready\",\"to\":\"running\"}}\n{{\"type\":\"event\",\"tick\":1,\"instance\":1,\"node\":1,\"from\":\"ready\",\"to\":\"running\"}}\n"),
        |i| {
            let t = i + 1;
            format!(
                "{{\"type\":\"event\",\"tick\":{t},\"instance\":2,\"node\":2,\"from\":\"ready\",\"to\":\"running\"}}\n{{\"type\":\"event\",\"tick\":{t},\"instance\":2,\"node\":2,\"from\":\"running\",\"to\":\"succeeded\",\"reason\":\"done {i}\"}}\n{{\"type\":\"event\",\"tick\":{t},\"instance\":2,\"node\":2,\"from\":\"succeeded\",\"to\":\"ready\"}}\n{{\"type\":\"step\",\"tick\":{t},\"root\":\"running\"}}\n"
            )
        },
        |_| String::new(),
    )
}

/// A header with many instances (a wide tree), a few events.
fn trace_wide(size: usize) -> String {
    let n = size / 60;
    let mut inst = vec![r#"{"node":0,"parent":null,"label":"root"}"#.to_string()];
    inst.extend((1..n).map(|i| format!(r#"{{"node":{i},"parent":0,"label":"action A{i}"}}"#)));
    format!(
        "{{\"type\":\"header\",\"version\":1,\"instances\":[{}]}}\n{{\"type\":\"event\",\"tick\":1,\"instance\":0,\"node\":0,\"from\":\"ready\",\"to\":\"running\"}}\n{{\"type\":\"step\",\"tick\":1,\"root\":\"running\"}}\n",
        inst.join(",")
    )
}

fn experiment_many(size: usize) -> String {
    repeated(
        size,
        "{\"criteria\": [\n",
        |i| {
            format!("{}{{\"name\": \"Removing cup {i}\", \"check\": \"none_on\", \"object\": \"cup_{i}\", \"asset\": \"table\"}}\n", if i > 0 { "," } else { "" })
        },
        |_| "]}\n".into(),
    )
}

fn perception_many(size: usize) -> String {
    repeated(
        size,
        "{\n",
        |i| {
            format!(
                "{}\"the cup {i} contains liquid\": [true, false, true]\n",
                if i > 0 { "," } else { "" }
            )
        },
        |_| "}\n".into(),
    )
}

/// The generated inputs of the scene readers.
pub fn scene_shapes() -> Vec<Shape> {
    use bt_builder::actions::ActionSet;
    use bt_builder::exec::Trace;
    use bt_builder::robot::RobotModel;
    use bt_builder::scene::{validate, Environment};
    use bt_builder::sim::{Experiment, Scripted, SkillMap};
    vec![
        Shape {
            name: "environment: every section",
            entry: fuzzing::environment,
            make: environment_big,
            accepted: |t| {
                env_ok(t)
                    && validate(&Environment::from_json_str(t).unwrap())
                        .iter()
                        .all(|f| f.severity == bt_builder::scene::Severity::Warning)
            },
        },
        Shape {
            name: "environment: unknown names",
            entry: fuzzing::environment,
            make: environment_unknown_names,
            accepted: |t| {
                env_ok(t) && validate(&Environment::from_json_str(t).unwrap()).len() > 100
            },
        },
        Shape {
            name: "actions: many definitions",
            entry: fuzzing::actions,
            make: actions_many,
            accepted: |t| ActionSet::from_json5(t).is_ok(),
        },
        Shape {
            name: "skills: many nodes",
            entry: fuzzing::skills,
            make: skills_many,
            accepted: |t| SkillMap::from_json_str(t).is_ok(),
        },
        Shape {
            name: "urdf: chain",
            entry: fuzzing::urdf,
            make: |n| urdf(n, false),
            accepted: |t| RobotModel::from_urdf(t).is_ok(),
        },
        Shape {
            name: "urdf: star",
            entry: fuzzing::urdf,
            make: |n| urdf(n, true),
            accepted: |t| RobotModel::from_urdf(t).is_ok(),
        },
        Shape {
            name: "trace: many steps",
            entry: fuzzing::trace,
            make: trace_long,
            accepted: |t| Trace::from_jsonl(t).is_ok(),
        },
        Shape {
            name: "trace: many instances",
            entry: fuzzing::trace,
            make: trace_wide,
            accepted: |t| Trace::from_jsonl(t).is_ok(),
        },
        Shape {
            name: "experiment: many criteria",
            entry: fuzzing::experiment,
            make: experiment_many,
            accepted: |t| Experiment::from_json_str(t).is_ok(),
        },
        Shape {
            name: "perception: many questions",
            entry: fuzzing::perception,
            make: perception_many,
            accepted: |t| Scripted::from_json_str(t).is_ok(),
        },
    ]
}

// Model replies.

/// The reply the planner prompt asks for: prose, then a fenced dictionary whose MAIN_SEQUENCE is long.
fn reply_long_plan(size: usize) -> String {
    let body = repeated(
        size,
        "",
        |i| {
            format!("    action [PickUp, \"cup_{i}\", \"table\", \"table_area\"]\n    action [ThrowAway, \"cup_{i}\", \"trash_can\", \"trash_area\"]\n")
        },
        |_| String::new(),
    );
    format!(
        "Here is the plan. First the robot picks up each cup.\n\n```python\n{{'MAIN_SEQUENCE': \'\'\'\nsequence {{\n{body}}}\n\'\'\', 'ULTIMATE_GOAL': 'there are no cups on the table', 'WHERE_TO_CHECK_GOAL': 'table_area'}}\n```\n"
    )
}

/// Prose with braces, brackets, quotes and fences that are not the dictionary, then the dictionary.
fn reply_noise(size: usize) -> String {
    repeated(
        size,
        "",
        |i| {
            format!("Step {i}: {{ the robot [maybe] 'looks' at \"cup\" }} ``` not code ``` (x, y) = {{{i}: [1, 2]}}\n")
        },
        |_| {
            "{'MAIN_SEQUENCE': 'action [PickUp, \"cup\", \"table\", \"table_area\"]', 'ULTIMATE_GOAL': 'done', 'WHERE_TO_CHECK_GOAL': 'table_area'}\n".into()
        },
    )
}

/// Lines that start like the keys written as assignments, each opening a string that never closes.
fn reply_assignments(size: usize) -> String {
    repeated(
        size,
        "The plan:\n",
        |i| format!("    MAIN_SEQUENCE = \'\'\'sequence {{ action [PickUp, \"cup_{i}\"] }}\n"),
        |_| "ULTIMATE_GOAL: 'done'\n".into(),
    )
}

/// A whole chat-completions body with a long message.
fn completion_big(size: usize) -> String {
    let text = "The cup holds coffee. ".repeat(size / 22);
    serde_json::json!({
        "id": "x", "model": "gpt-4o",
        "choices": [{"index": 0, "message": {"role": "assistant", "content": text}, "finish_reason": "stop"}]
    })
    .to_string()
}

/// A streamed reply of many small events, with comments and CRLF line ends.
fn stream_many(size: usize) -> String {
    repeated(
        size,
        ": keep-alive\r\n\r\n",
        |i| {
            format!("data: {{\"model\":\"gpt-4o\",\"choices\":[{{\"delta\":{{\"content\":\"word {i} \"}}}}]}}\r\n\r\n")
        },
        |_| {
            "data: {\"choices\":[{\"delta\":{},\"finish_reason\":\"stop\"}]}\n\ndata: [DONE]\n\n"
                .into()
        },
    )
}

/// A recording of many exchanges.
fn recording_many(size: usize) -> String {
    repeated(
        size,
        "{\"note\": \"generated\", \"exchanges\": [\n",
        |i| {
            format!(
            "{}{{\"request\": {{\"messages\": [{{\"role\": \"user\", \"parts\": [{{\"type\": \"text\", \"text\": \"question {i}\"}}]}}]}}, \"reply\": {{\"text\": \"answer {i}\", \"model\": \"gpt-4o\", \"finish_reason\": \"stop\"}}}}\n",
            if i > 0 { "," } else { "" }
        )
        },
        |_| "]}\n".into(),
    )
}

/// The generated inputs of the reply readers.
pub fn reply_shapes() -> Vec<Shape> {
    use bt_builder::model::{parse_completion, Recording};
    use bt_builder::planner::{compile, parse_reply};
    vec![
        Shape {
            name: "reply: long plan",
            entry: fuzzing::reply,
            make: reply_long_plan,
            accepted: |t| parse_reply(t).is_ok_and(|r| compile(&r, 3).is_ok()),
        },
        Shape {
            name: "reply: noise",
            entry: fuzzing::reply,
            make: reply_noise,
            accepted: |t| parse_reply(t).is_ok(),
        },
        Shape {
            name: "reply: assignments",
            entry: fuzzing::reply,
            make: reply_assignments,
            accepted: |t| parse_reply(t).is_err(),
        },
        Shape {
            name: "model: whole reply",
            entry: fuzzing::model,
            make: completion_big,
            accepted: |t| parse_completion(t.as_bytes(), "m").is_ok(),
        },
        Shape {
            name: "model: stream",
            entry: fuzzing::model,
            make: stream_many,
            accepted: |t| {
                bt_builder::model::fuzz_stream(&[t.as_bytes()]).is_ok_and(|r| r.text.len() > 1000)
            },
        },
        Shape {
            name: "model: recording",
            entry: fuzzing::model,
            make: recording_many,
            accepted: |t| Recording::from_json_str(t).is_ok(),
        },
    ]
}
