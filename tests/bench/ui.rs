//! UI frame-time benchmark: the real app driven headless (egui_kittest, no GPU) with a 300-node tree
//! while it runs, against a baseline frame of a trivial egui UI measured in the same run
//! (`cargo bench --bench ui`). Prints CPU time per frame; the goal is under 8 ms.

use bt_builder::ui::{BtApp, StartOptions};
use egui_kittest::Harness;
use std::time::Instant;

/// A tree of about 300 nodes: 60 sequences of four actions under a selector, inside the paper's template.
fn big_tree() -> String {
    let mut s = String::from("root {\n    selector {\n");
    for i in 0..60 {
        s.push_str("        sequence {\n");
        for j in 0..4 {
            s.push_str(&format!(
                "            action [PickUp, \"cup\", \"table\", \"table_area\"] /* {i}.{j} */\n"
            ));
        }
        s.push_str("        }\n");
    }
    s.push_str("    }\n}\n");
    s
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
    v[v.len() / 2]
}

fn main() {
    let dir = std::env::temp_dir().join(format!("bt-bench-ui-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let tree = dir.join("big.mdsl");
    std::fs::write(&tree, big_tree()).expect("write tree");

    // Baseline: a trivial UI, same harness, same frame count.
    let mut base = Harness::builder()
        .with_size([1600.0, 960.0])
        .build_ui(|ui| {
            ui.label("baseline");
        });
    base.run_steps(10);
    let mut base_times = Vec::new();
    for _ in 0..200 {
        let t = Instant::now();
        base.step();
        base_times.push(t.elapsed().as_secs_f64() * 1e3);
    }

    let mut h = Harness::builder()
        .with_size([1600.0, 960.0])
        .build_eframe(|cc| {
            BtApp::new(
                cc,
                StartOptions {
                    tree: Some(tree.clone()),
                    no_session: true,
                    ..Default::default()
                },
            )
        });
    h.run_steps(10);
    let nodes = h.state().document().tree().len();
    // Press Play so the run advances during the measured frames.
    {
        use egui_kittest::kittest::Queryable;
        h.get_by_label("▶ Play").click();
    }
    h.run_steps(3);
    let mut times = Vec::new();
    for _ in 0..200 {
        let t = Instant::now();
        h.step();
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let ticks = h.state().run_state().map(|r| r.frames.len()).unwrap_or(0);
    let (b, m) = (median(base_times), median(times.clone()));
    let p95 = {
        let mut t = times;
        t.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
        t[t.len() * 95 / 100]
    };
    println!("UI frame time, headless (CPU only, no GPU), {nodes}-node tree while running ({ticks} ticks recorded):");
    println!("  baseline (one label):  {b:.3} ms per frame");
    println!(
        "  app, median:           {m:.3} ms per frame ({:.1}x the baseline)",
        m / b.max(1e-9)
    );
    println!("  app, 95th percentile:  {p95:.3} ms per frame");
    println!("  goal < 8 ms: {}", if m < 8.0 { "PASS" } else { "MISS" });
}
