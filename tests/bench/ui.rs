//! UI frame-time benchmark (`cargo bench --bench ui`): the real app driven headless through egui_kittest
//! at 1280x800 while a tree runs, against a baseline frame of a trivial egui UI measured in the same run.
//!
//! - CPU only (no GPU): the app with a 60-node and a 1,000-node tree running (goal: under 8 ms at 1,000).
//! - CPU only, scene authoring: a cafe scene with 200 object instances, the Scene tab open (the picked
//!   cup's Objects section expanded), every viewport overlay on (locations, relations, reach), a cup
//!   selected (outline and gizmo) and the pointer hovering the viewport (a ray cast per frame); the run
//!   paused (goal: under 16 ms).
//! - With wgpu (Mesa's lavapipe here, a CPU Vulkan device): the app's whole frame rendered, the 3D
//!   viewport and the head-camera inset included, on the cafe demo while it runs.
//!
//! Prints medians and 95th percentiles in ms per frame, and each as a ratio to the baseline.

use bt_builder::ui::{BtApp, StartOptions};
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use std::path::Path;
use std::time::Instant;

const SIZE: [f32; 2] = [1280.0, 800.0];

/// A tree of about `n` nodes in the paper's shapes: a selector over sequences of a pick, a visual check
/// and a throw-away, under the root.
fn tree_of(n: usize) -> String {
    let mut s = String::from("root {\n    selector {\n");
    let mut count = 2;
    let mut k = 0;
    while count + 4 <= n {
        s.push_str(&format!(
            "        sequence {{\n            action [PickUp, \"cup\", \"table\", \"table_area\"]\n            condition [VisualCheck, \"the cup {k} is empty\"]\n            action [ThrowAway, \"cup\", \"trash_can\", \"trash_area\"]\n        }}\n"
        ));
        count += 4;
        k += 1;
    }
    while count < n {
        s.push_str("        wait [10]\n");
        count += 1;
    }
    s.push_str("    }\n}\n");
    s
}

fn stats(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
    (v[v.len() / 2], v[v.len() * 95 / 100])
}

fn start(tree: Option<&Path>) -> StartOptions {
    StartOptions {
        tree: tree.map(Path::to_path_buf),
        no_session: true,
        ..Default::default()
    }
}

/// Median and 95th percentile of `frames` app frames (CPU only), the tree running.
fn cpu_frames(tree: Option<&Path>, frames: usize) -> (usize, f64, f64) {
    let opts = start(tree);
    let mut h = Harness::builder()
        .with_size(SIZE)
        .build_eframe(move |cc| BtApp::new(cc, opts));
    h.run_steps(10);
    let nodes = h.state().document().tree().len();
    h.get_by_label("▶ Play").click();
    h.run_steps(3);
    let mut times = Vec::with_capacity(frames);
    for _ in 0..frames {
        let t = Instant::now();
        h.step();
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let (m, p) = stats(times);
    (nodes, m, p)
}

/// Median and 95th percentile of whole frames rendered through wgpu: the app's step plus rendering the
/// window (egui, the 3D viewport and the head-camera inset) and reading it back.
fn gpu_frames(frames: usize) -> Result<(f64, f64, String), String> {
    let opts = start(None);
    let mut h = Harness::builder()
        .with_size(SIZE)
        .wgpu()
        .build_eframe(move |cc| BtApp::new(cc, opts));
    h.run_steps(5);
    h.get_by_label("▶ Play").click();
    h.run_steps(3);
    // One render first: pipelines are built and the adapter is known.
    let first = h.render()?;
    let mut times = Vec::with_capacity(frames);
    for _ in 0..frames {
        let t = Instant::now();
        h.step();
        let img = h.render()?;
        std::hint::black_box(img.as_raw().len());
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let (m, p) = stats(times);
    Ok((m, p, format!("{}x{}", first.width(), first.height())))
}

/// The cafe environment `cafe` (JSON) with `n` small cups in a grid on the table.
fn many_cups(cafe: &str, n: usize) -> String {
    let mut v: serde_json::Value = serde_json::from_str(cafe).expect("cafe JSON");
    let instances = v["simulation"]["instances"]
        .as_object_mut()
        .expect("instances");
    let cup = instances["cup_2"].clone();
    instances.clear();
    for k in 0..n {
        let mut c = cup.clone();
        let (i, j) = ((k % 20) as f64, (k / 20) as f64);
        c["position"] = serde_json::json!([0.58 + 0.025 * j, -0.27 + 0.0245 * i, 0.75]);
        c["size"] = serde_json::json!([0.02, 0.02, 0.05]);
        instances.insert(format!("cup_{}", k + 1), c);
    }
    v.to_string()
}

/// Median and 95th percentile of app frames (CPU only) authoring a scene of 200 instances: the Scene
/// tab open, every overlay on, a cup selected, the pointer over the viewport.
/// With `chat_tab` the Chat tab is shown instead of the Scene tab after the pick; with `overlays`
/// false the locations, relations and reach overlays are off.
/// With `settle` the reach check of the new scene finishes first (one object per frame); without it the
/// frames measured are the ones it runs in.
fn scene_frames(
    frames: usize,
    chat_tab: bool,
    overlays: bool,
    settle: bool,
) -> Result<(f64, f64), String> {
    use bt_builder::appcore::Command;
    let opts = start(None);
    let mut h = Harness::builder()
        .with_size(SIZE)
        .build_eframe(move |cc| BtApp::new(cc, opts));
    h.run_steps(5);
    let text = many_cups(
        &h.state().document().scene.environment.to_json_string(),
        200,
    );
    h.state_mut().send(Command::ApplySceneJson(text))?;
    {
        let o = &mut h.state_mut().scene_view_mut().overlays;
        o.locations = overlays;
        o.relations = overlays;
        o.reach = overlays;
    }
    h.run_steps(3);
    let pos = h
        .state()
        .document()
        .scene
        .environment
        .sim()
        .and_then(|s| s.instance("cup_200"))
        .and_then(|i| i.body.position)
        .ok_or("no cup_200")?;
    let at = h
        .state()
        .scene_view()
        .screen_of([pos[0], pos[1], pos[2] + 0.045])
        .ok_or("cup_200 is not in view")?;
    for (pressed, steps) in [(true, 1), (false, 3)] {
        h.event(egui::Event::PointerButton {
            pos: at,
            button: egui::PointerButton::Primary,
            pressed,
            modifiers: egui::Modifiers::NONE,
        });
        h.run_steps(steps);
    }
    if h.state().scene_selection().item.is_none() {
        return Err("the click selected nothing".into());
    }
    if chat_tab {
        h.get_by_label("Chat").click();
        h.run_steps(3);
    }
    if settle {
        for _ in 0..1000 {
            let (done, all) = h.state().core().scene_checks().progress;
            if done == all {
                break;
            }
            h.run_steps(1);
        }
    }
    let mut times = Vec::with_capacity(frames);
    for k in 0..frames {
        h.event(egui::Event::PointerMoved(
            at + egui::vec2((k % 7) as f32, 0.0),
        ));
        let t = Instant::now();
        h.step();
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    Ok(stats(times))
}

fn main() {
    let dir = std::env::temp_dir().join(format!("bt-bench-ui-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let small = dir.join("sixty.mdsl");
    let big = dir.join("thousand.mdsl");
    std::fs::write(&small, tree_of(60)).expect("write tree");
    std::fs::write(&big, tree_of(1000)).expect("write tree");

    // Baseline: a trivial UI, same harness and size, same frame count.
    let mut base = Harness::builder().with_size(SIZE).build_ui(|ui| {
        ui.label("baseline");
    });
    base.run_steps(10);
    let mut base_times = Vec::new();
    for _ in 0..200 {
        let t = Instant::now();
        base.step();
        base_times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let (b, _) = stats(base_times);

    let (n60, m60, p60) = cpu_frames(Some(&small), 200);
    let (n1k, m1k, p1k) = cpu_frames(Some(&big), 200);
    println!("UI frame time at 1280x800 (release build; medians and 95th percentiles):");
    println!("  baseline, one label, CPU only:      {b:.3} ms");
    println!(
        "  app, {n60}-node tree running, CPU:     {m60:.3} ms (p95 {p60:.3}), {:.1}x the baseline",
        m60 / b.max(1e-9)
    );
    println!(
        "  app, {n1k}-node tree running, CPU:  {m1k:.3} ms (p95 {p1k:.3}), {:.1}x the baseline, {:.2}x the 60-node frame",
        m1k / b.max(1e-9),
        m1k / m60.max(1e-9)
    );
    println!(
        "  goal < 8 ms CPU at 1,000 nodes: {}",
        if m1k < 8.0 { "met" } else { "MISSED" }
    );
    for (chat, overlays, what) in [
        (true, false, "Chat tab, overlays off"),
        (true, true, "Chat tab, overlays on"),
        (false, false, "Scene tab open, overlays off"),
    ] {
        match scene_frames(200, chat, overlays, true) {
            Ok((m, p)) => println!(
                "  app, 200-instance scene, {what}, a cup selected, pointer hovering, CPU: {m:.3} ms (p95 {p:.3}), {:.1}x the baseline",
                m / b.max(1e-9)
            ),
            Err(e) => println!("  200-instance scene ({what}): not measured: {e}"),
        }
    }
    match scene_frames(200, false, true, false) {
        Ok((m, p)) => println!(
            "  app, 200-instance scene just applied, Scene tab open, overlays on, while the reach check runs (one object a frame), CPU: {m:.3} ms (p95 {p:.3}), {:.1}x the baseline",
            m / b.max(1e-9)
        ),
        Err(e) => println!("  200-instance scene (reach check running): not measured: {e}"),
    }
    match scene_frames(200, false, true, true) {
        Ok((m, p)) => {
            println!(
                "  app, 200-instance scene, Scene tab open, overlays on, a cup selected, pointer hovering, CPU: {m:.3} ms (p95 {p:.3}), {:.1}x the baseline",
                m / b.max(1e-9)
            );
            println!(
                "  goal < 16 ms CPU for the 200-instance scene: {}",
                if m < 16.0 { "met" } else { "MISSED" }
            );
        }
        Err(e) => println!("  200-instance scene: not measured: {e}"),
    }
    match gpu_frames(30) {
        Ok((m, p, size)) => println!(
            "  app with wgpu ({size} px: egui, the 3D viewport and the head-camera inset rendered and read back): {m:.1} ms (p95 {p:.1}), {:.1}x the CPU-only 60-node frame",
            m / m60.max(1e-9)
        ),
        Err(e) => println!("  app with wgpu: not measured: {e}"),
    }
    let _ = std::fs::remove_dir_all(&dir);
}
