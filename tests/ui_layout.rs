//! The app's first screen, measured: `bt-builder --screenshot --layout` under Xvfb writes where each
//! panel and graph node was drawn, and these tests check the graph fits its panel and is legible.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A rectangle `[x0, y0, x1, y1]` from the layout file.
fn rect(v: &Value) -> [f64; 4] {
    let a = v.as_array().expect("a rectangle is an array");
    assert_eq!(a.len(), 4, "{v}");
    let n: Vec<f64> = a.iter().map(|x| x.as_f64().expect("a number")).collect();
    assert!(n[0] <= n[2] && n[1] <= n[3], "not a rectangle: {v}");
    [n[0], n[1], n[2], n[3]]
}

fn inside(inner: [f64; 4], outer: [f64; 4]) -> bool {
    const EPS: f64 = 0.5;
    inner[0] >= outer[0] - EPS
        && inner[1] >= outer[1] - EPS
        && inner[2] <= outer[2] + EPS
        && inner[3] <= outer[3] + EPS
}

fn overlap(a: [f64; 4], b: [f64; 4]) -> bool {
    a[0] < b[2] && b[0] < a[2] && a[1] < b[3] && b[1] < a[3]
}

/// Runs the app under Xvfb with `extra` arguments, takes its screenshot and returns the layout file.
fn layout_of(name: &str, extra: &[&Path]) -> Value {
    let xvfb = Command::new("sh")
        .args(["-c", "command -v xvfb-run"])
        .output()
        .unwrap();
    assert!(
        xvfb.status.success(),
        "this test needs Xvfb (tests/run.sh installs it: apt-get install -y xvfb xauth)"
    );
    let dir = std::env::temp_dir().join(format!("bt-ui-layout-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("shot.png");
    let json = dir.join("layout.json");
    let mut c = Command::new("xvfb-run");
    c.args(["-a", "-s", "-screen 0 1920x1080x24"])
        .arg(env!("CARGO_BIN_EXE_bt-builder"))
        .arg("--screenshot")
        .arg(&png)
        .arg("--layout")
        .arg(&json)
        .arg("--no-session");
    if !extra.is_empty() {
        c.arg("--tree").args(extra);
    }
    let o = c
        .env("WGPU_BACKEND", "vulkan")
        .current_dir(root())
        .output()
        .unwrap();
    let log = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(o.status.success(), "{log}");
    let text = std::fs::read_to_string(&json).unwrap_or_else(|e| panic!("{e}: {log}"));
    let v: Value = serde_json::from_str(&text).expect("the layout file is JSON");
    let _ = std::fs::remove_dir_all(&dir);
    v
}

/// The checks every layout must pass: a 1600x960 window, the panels inside it, nodes with distinct
/// ids, labels at least 12 px tall and no two node boxes overlapping. Returns the graph panel and
/// the node boxes.
fn check_common(v: &Value) -> ([f64; 4], Vec<(String, [f64; 4])>) {
    assert_eq!(v["window"], serde_json::json!([1600, 960]), "{v}");
    let window = [0.0, 0.0, 1600.0, 960.0];
    let graph = rect(&v["panels"]["graph"]);
    for name in ["graph", "text", "viewport", "chat"] {
        let p = &v["panels"][name];
        assert!(
            !p.is_null(),
            "the {name} panel is shown on first launch: {v}"
        );
        assert!(inside(rect(p), window), "{name} panel outside the window");
    }
    for name in ["text", "viewport", "chat"] {
        assert!(
            !overlap(graph, rect(&v["panels"][name])),
            "the graph panel overlaps the {name} panel"
        );
    }
    // The graph panel is big enough to work in: at least a sixth of the window.
    let area = (graph[2] - graph[0]) * (graph[3] - graph[1]);
    assert!(
        area >= 1600.0 * 960.0 / 6.0,
        "graph panel {graph:?} is small"
    );

    let nodes: Vec<(String, [f64; 4], f64, u64)> = v["nodes"]
        .as_array()
        .expect("nodes")
        .iter()
        .map(|n| {
            (
                n["label"].as_str().expect("label").to_string(),
                rect(&n["rect"]),
                n["label_px"].as_f64().expect("label_px"),
                n["id"].as_u64().expect("id"),
            )
        })
        .collect();
    let mut ids: Vec<u64> = nodes.iter().map(|n| n.3).collect();
    ids.sort();
    ids.dedup();
    assert_eq!(ids.len(), nodes.len(), "node ids are distinct");
    for (label, _, px, _) in &nodes {
        assert!(*px >= 12.0, "{label}: label {px} px tall");
    }
    for (i, a) in nodes.iter().enumerate() {
        for b in &nodes[i + 1..] {
            assert!(
                !overlap(a.1, b.1),
                "{} {:?} overlaps {} {:?}",
                a.0,
                a.1,
                b.0,
                b.1
            );
        }
    }
    (graph, nodes.into_iter().map(|n| (n.0, n.1)).collect())
}

#[test]
fn the_cafe_demo_graph_fits_its_panel_with_legible_labels() {
    let v = layout_of("cafe", &[]);
    let (graph, nodes) = check_common(&v);
    assert!(nodes.len() >= 10, "the demo tree is drawn: {v}");
    for (label, r) in &nodes {
        assert!(
            inside(*r, graph),
            "{label} {r:?} is outside the graph panel {graph:?}"
        );
    }
}

/// A tree of `n` nodes: a root over a selector of sequences of three actions each, as a planner writes.
fn generated_tree(n: usize) -> String {
    let mut body = String::new();
    let mut count = 2; // root, selector
    let mut k = 0;
    while count + 4 <= n {
        body.push_str(&format!(
            "        sequence {{\n            action [PickUp, \"cup_{k}\", \"table\", \"table_area\"]\n            condition [VisualCheck, \"the cup is empty\"]\n            action [ThrowAway, \"cup_{k}\", \"trash_can\", \"trash_area\"]\n        }}\n"
        ));
        count += 4;
        k += 1;
    }
    while count < n {
        body.push_str("        action [GoalCheck, \"there are no cups on the table\"]\n");
        count += 1;
    }
    format!("root {{\n    selector {{\n{body}    }}\n}}\n")
}

#[test]
fn a_sixty_node_tree_keeps_legible_labels_without_overlap() {
    let dir = std::env::temp_dir().join(format!("bt-ui-layout-tree-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let tree = dir.join("sixty.mdsl");
    let text = generated_tree(60);
    let parsed = bt_builder::format::mdsl::parse(&text).expect("the generated tree parses");
    assert_eq!(parsed.all_preorder().len(), 60);
    std::fs::write(&tree, text).unwrap();
    let v = layout_of("sixty", &[&tree]);
    let _ = std::fs::remove_dir_all(&dir);
    let (graph, nodes) = check_common(&v);
    // Deep subtrees are folded until the tree fits at a legible size: every node shown is in the panel.
    assert!(
        (10..=60).contains(&nodes.len()),
        "{} nodes shown",
        nodes.len()
    );
    for (label, r) in &nodes {
        assert!(inside(*r, graph), "{label} {r:?} is outside {graph:?}");
    }
}

/// The graph editor alone in a kittest window, on the shipped cafe tree.
struct View {
    tree: bt_builder::tree::Tree,
    editor: bt_builder::ui::graph::GraphEditor,
}

fn check_view(v: &View, what: &str) -> f32 {
    let view = v.editor.view_rect().expect("drawn");
    let nodes = v.editor.nodes_on_screen();
    assert_eq!(nodes.len(), v.tree.all_preorder().len(), "{what}");
    for n in &nodes {
        assert!(
            view.expand(0.5).contains_rect(n.rect),
            "{what}: {} {:?} outside {view:?}",
            n.label,
            n.rect
        );
        assert!(n.label_size >= 12.0, "{what}: {} {}", n.label, n.label_size);
    }
    for (i, a) in nodes.iter().enumerate() {
        for b in &nodes[i + 1..] {
            assert!(!a.rect.intersects(b.rect) || a.rect.intersect(b.rect).area() == 0.0);
        }
    }
    nodes[0].label_size
}

#[test]
fn the_graph_refits_when_its_window_is_resized() {
    use bt_builder::exec::State;
    use bt_builder::tree::NodeId;
    use egui::Vec2;
    use std::collections::{HashMap, HashSet};

    let text = std::fs::read_to_string(root().join("scenes/cafe/trees/clear_cups.mdsl")).unwrap();
    let tree = bt_builder::format::mdsl::parse(&text).expect("the shipped tree parses");
    let view = View {
        tree,
        editor: bt_builder::ui::graph::GraphEditor::new(),
    };
    let mut h = egui_kittest::Harness::builder()
        .with_size(Vec2::new(720.0, 480.0))
        .build_ui_state(
            |ui, v: &mut View| {
                let none = |_: NodeId| -> Option<State> { None };
                let empty = HashSet::new();
                let findings = HashMap::new();
                let input = bt_builder::ui::graph::GraphInput {
                    tree: &v.tree,
                    states: &none,
                    changed: &empty,
                    breakpoints: &empty,
                    findings: &findings,
                    names: &[],
                };
                v.editor.show(ui, &input);
            },
            view,
        );
    h.run_steps(4);
    let small = check_view(h.state(), "720x480");
    h.set_size(Vec2::new(1200.0, 800.0));
    h.run_steps(4);
    let big = check_view(h.state(), "1200x800");
    assert!(big > small, "a bigger window zooms in: {small} -> {big}");
    h.set_size(Vec2::new(720.0, 480.0));
    h.run_steps(4);
    let again = check_view(h.state(), "back to 720x480");
    assert!((again - small).abs() < 0.01, "{small} vs {again}");
}

#[test]
fn the_view_follows_the_running_node_out_of_sight() {
    use bt_builder::exec::State;
    use bt_builder::tree::NodeId;
    use egui::Vec2;
    use std::collections::{HashMap, HashSet};

    struct Run {
        tree: bt_builder::tree::Tree,
        editor: bt_builder::ui::graph::GraphEditor,
        running: Option<NodeId>,
    }
    let tree = bt_builder::format::mdsl::parse(&generated_tree(60)).unwrap();
    let last = *tree.all_preorder().last().unwrap();
    let mut h = egui_kittest::Harness::builder()
        .with_size(Vec2::new(640.0, 420.0))
        .build_ui_state(
            |ui, r: &mut Run| {
                let running = r.running;
                let states = move |n: NodeId| (Some(n) == running).then_some(State::Running);
                let empty = HashSet::new();
                let findings = HashMap::new();
                let input = bt_builder::ui::graph::GraphInput {
                    tree: &r.tree,
                    states: &states,
                    changed: &empty,
                    breakpoints: &empty,
                    findings: &findings,
                    names: &[],
                };
                r.editor.show(ui, &input);
            },
            Run {
                tree,
                editor: bt_builder::ui::graph::GraphEditor::new(),
                running: None,
            },
        );
    h.run_steps(4);
    // Unfolded (the first frame folds deep subtrees to fit), the tree is bigger than the view.
    h.state_mut().editor.expand_all();
    h.run_steps(3);
    let view = h.state().editor.view_rect().unwrap();
    let before = h.state().editor.node_rect(last).unwrap();
    assert!(
        !view.contains_rect(before),
        "the last node starts out of view"
    );
    h.state_mut().running = Some(last);
    h.run_steps(4);
    let after = h.state().editor.node_rect(last).unwrap();
    assert!(view.contains_rect(after), "{after:?} in {view:?}");
}
