//! Graph-editor frame-time benchmark (`cargo bench --bench ui_graph`): the `GraphEditor` alone, headless
//! (`egui::Context::run_ui` plus tessellation, no GPU), in a canvas the size of the app's graph panel at
//! 1600x960 (619x432 points), on generated trees of 60 and 1,000 nodes in the paper's shapes with a
//! running-state map whose running node moves every few frames and the pointer over the canvas.
//!
//! Prints the median CPU time of one frame (layout when needed + drawing + tessellation) for each tree,
//! as opened (the editor folds deep subtrees to fit) and with every subtree expanded, the ratio
//! 1000/60 measured in the same run, and the cost of a frame that re-lays the tree out. Goal: under
//! 8 ms per frame at 1,000 nodes.

use bt_builder::exec::State;
use bt_builder::tree::{NodeId, Tree};
use bt_builder::ui::graph::{GraphEditor, GraphInput};
use egui::{Event, Pos2, RawInput, Rect, Vec2};
use std::collections::{HashMap, HashSet};
use std::time::Instant;

/// The graph panel's canvas at the native window size, in points.
const PANEL: Vec2 = Vec2::new(619.0, 432.0);
/// Frames measured per case.
const FRAMES: usize = 120;

/// A tree of exactly `n` nodes in the paper's shapes (the same generator as tests/ui_graph.rs).
fn paper_tree(n: usize) -> String {
    let mut body = String::new();
    let mut count = 2;
    let mut k = 0;
    while count + 9 <= n.saturating_sub(1) {
        body.push_str(&format!(
            "selector {{ condition [VisualCheck, \"cup_{k} is in the trash can\"] sequence {{ \
             action [MoveTo, \"table_area\"] action [PickUp, \"cup_{k}\", \"table\", \"table_area\"] \
             selector {{ condition [VisualCheck, \"cup_{k} is empty\"] action [Pour, \"cup_{k}\", \"sink\", \"sink_area\"] }} \
             action [ThrowAway, \"cup_{k}\", \"trash_can\", \"trash_area\"] }} }}\n"
        ));
        count += 9;
        k += 1;
    }
    while count < n {
        body.push_str("action [GoalCheck, \"there are no cups on the table\"]\n");
        count += 1;
    }
    format!("root {{ sequence {{\n{body} }} }}\n")
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// Live states as a run shows them: the `step`-th leaf running (its ancestors too), earlier ones done.
fn states_at(tree: &Tree, step: usize) -> Vec<Option<State>> {
    let mut s = vec![None; tree.id_bound()];
    let leaves: Vec<NodeId> = tree
        .all_preorder()
        .into_iter()
        .filter(|&n| tree.children(n).is_empty())
        .collect();
    if leaves.is_empty() {
        return s;
    }
    let i = step % leaves.len();
    for l in &leaves[..i] {
        s[l.0 as usize] = Some(State::Succeeded);
    }
    let run = leaves[i];
    s[run.0 as usize] = Some(State::Running);
    for a in tree.ancestors(run) {
        s[a.0 as usize] = Some(State::Running);
    }
    s
}

struct Case {
    first_ms: f64,
    median_ms: f64,
    p95_ms: f64,
    relayout_ms: f64,
    shown: usize,
}

/// Runs the editor on `text` for [`FRAMES`] frames (after warm-up) and times each frame.
fn measure(text: &str, expand: bool) -> Case {
    let tree = bt_builder::format::mdsl::parse(text).expect("the generated tree parses");
    let ctx = egui::Context::default();
    let mut editor = GraphEditor::new();
    let changed = HashSet::new();
    let breakpoints = HashSet::new();
    let findings = HashMap::new();
    let names: Vec<String> = Vec::new();
    let screen = Rect::from_min_size(Pos2::ZERO, PANEL);
    let frame = |editor: &mut GraphEditor, i: usize| {
        let states = states_at(&tree, i / 10);
        let state_of = |id: NodeId| states.get(id.0 as usize).copied().flatten();
        let input = RawInput {
            screen_rect: Some(screen),
            events: vec![Event::PointerMoved(Pos2::new(
                200.0 + (i % 50) as f32,
                150.0,
            ))],
            ..Default::default()
        };
        let t = Instant::now();
        let out = ctx.run_ui(input, |ui| {
            let view = GraphInput {
                tree: &tree,
                states: &state_of,
                changed: &changed,
                breakpoints: &breakpoints,
                findings: &findings,
                names: &names,
            };
            editor.show(ui, &view);
        });
        let prims = ctx.tessellate(out.shapes, out.pixels_per_point);
        std::hint::black_box(prims);
        t.elapsed().as_secs_f64() * 1e3
    };
    // Fonts and the context's own first-frame work are not the editor's: warm them up first.
    for _ in 0..2 {
        let warm = RawInput {
            screen_rect: Some(screen),
            ..Default::default()
        };
        let out = ctx.run_ui(warm, |ui| {
            ui.label("warm-up");
        });
        std::hint::black_box(ctx.tessellate(out.shapes, out.pixels_per_point));
    }
    // The first frame measures every node and lays the tree out.
    let first_ms = frame(&mut editor, 0);
    for i in 0..5 {
        frame(&mut editor, i);
    }
    if expand {
        editor.expand_all();
        for i in 0..5 {
            frame(&mut editor, i);
        }
    }
    let times: Vec<f64> = (0..FRAMES).map(|i| frame(&mut editor, i)).collect();
    let shown = editor.nodes_on_screen().len();
    // A frame that lays the tree out again (what an edit, a fold or a resize costs once).
    let mut relayout = Vec::new();
    for i in 0..5 {
        editor.fit();
        relayout.push(frame(&mut editor, i));
        if expand {
            editor.expand_all();
            relayout.push(frame(&mut editor, i));
        }
    }
    let mut sorted = times.clone();
    sorted.sort_by(|a, b| a.total_cmp(b));
    Case {
        first_ms,
        median_ms: median(times),
        p95_ms: sorted[sorted.len() * 95 / 100],
        relayout_ms: median(relayout),
        shown,
    }
}

fn main() {
    let small = paper_tree(60);
    let big = paper_tree(1000);
    println!(
        "Graph editor frame time, headless (CPU only, no GPU), {}x{} canvas, medians of {FRAMES} frames:",
        PANEL.x, PANEL.y
    );
    let mut results = Vec::new();
    for (label, expand) in [("as opened (folded to fit)", false), ("all expanded", true)] {
        let a = measure(&small, expand);
        let b = measure(&big, expand);
        println!("  {label}:");
        for (n, c) in [(60, &a), (1000, &b)] {
            println!(
                "    {n:>4} nodes ({:>4} shown): {:.3} ms per frame (95th percentile {:.3} ms); \
                 a re-layout frame {:.1} ms; the first frame {:.1} ms",
                c.shown, c.median_ms, c.p95_ms, c.relayout_ms, c.first_ms
            );
        }
        println!(
            "    ratio 1000/60: {:.2}",
            b.median_ms / a.median_ms.max(1e-9)
        );
        results.push(b.median_ms);
    }
    let worst = results.iter().copied().fold(0.0, f64::max);
    println!(
        "  goal < 8 ms per frame at 1,000 nodes: {}",
        if worst < 8.0 { "PASS" } else { "MISS" }
    );
}
