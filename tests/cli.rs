//! The `bt-builder` command line, run as a user runs it.

use std::path::PathBuf;
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_bt-builder"))
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn run(args: &[&str]) -> Output {
    bin().current_dir(root()).args(args).output().expect("runs")
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn temp(name: &str, contents: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("bt-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, contents).unwrap();
    p
}

#[test]
fn check_passes_the_shipped_tree_and_exits_zero() {
    // The paper's tree has one warning (the else ThrowAway after a failed ThrowAway) and no error.
    let o = run(&[
        "check",
        "scenes/cafe/trees/clear_cups.mdsl",
        "--scene",
        "scenes/cafe",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(
        text(&o).contains("0 error(s), 1 warning(s)"),
        "{}",
        text(&o)
    );
    let o = run(&[
        "check",
        "scenes/wipe/trees/wipe_table.mdsl",
        "--scene",
        "scenes/wipe",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(text(&o).contains("ok"), "{}", text(&o));
}

#[test]
fn check_reports_findings_with_line_and_column_and_exits_one() {
    let bad = temp(
        "throw_first.mdsl",
        "root {\n    sequence {\n        action [ThrowAway, \"cup\", \"trash_can\", \"trash_area\"]\n    }\n}\n",
    );
    let o = run(&["check", bad.to_str().unwrap(), "--scene", "scenes/cafe"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(
        text(&o).contains("throw_first.mdsl:3:9: error: ThrowAway"),
        "{}",
        text(&o)
    );
    let o = run(&[
        "check",
        bad.to_str().unwrap(),
        "--scene",
        "scenes/cafe",
        "--json",
    ]);
    let first = String::from_utf8_lossy(&o.stdout)
        .lines()
        .next()
        .unwrap()
        .to_string();
    let v: serde_json::Value = serde_json::from_str(&first).unwrap();
    assert_eq!(v["line"], 3);
    assert_eq!(v["col"], 9);
}

#[test]
fn check_exits_two_on_unreadable_input() {
    let garbage = temp("garbage.mdsl", "root { sequence { action [a, ] }");
    let o = run(&["check", garbage.to_str().unwrap(), "--scene", "scenes/cafe"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("garbage.mdsl:1:"), "{}", text(&o));
    let o = run(&["check", "no/such/tree.mdsl", "--scene", "scenes/cafe"]);
    assert_eq!(o.status.code(), Some(2));
    let o = run(&[
        "check",
        "scenes/cafe/trees/clear_cups.mdsl",
        "--scene",
        "no/such/scene",
    ]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn convert_round_trips_through_json_and_btcpp() {
    let dir = std::env::temp_dir().join(format!("bt-cli-conv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let json = dir.join("t.json");
    let xml = dir.join("t.xml");
    let back = dir.join("t.mdsl");
    let src = "scenes/cafe/trees/clear_cups.mdsl";
    let o = run(&["convert", src, "--to", "json", "-o", json.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let o = run(&[
        "convert",
        json.to_str().unwrap(),
        "--to",
        "btcpp",
        "--actions",
        "scenes/cafe/actions.json5",
        "-o",
        xml.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let x = std::fs::read_to_string(&xml).unwrap();
    assert!(
        x.contains("<PickUp object=\"cup\" asset=\"table\" location=\"table_area\"/>"),
        "{x}"
    );
    let o = run(&[
        "convert",
        xml.to_str().unwrap(),
        "--to",
        "mdsl",
        "-o",
        back.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let original =
        bt_builder::format::mdsl::parse(&std::fs::read_to_string(root().join(src)).unwrap())
            .unwrap();
    let again = bt_builder::format::mdsl::parse(&std::fs::read_to_string(&back).unwrap()).unwrap();
    assert!(again.same_structure(&original));
}

#[test]
fn convert_refuses_what_btcpp_cannot_express_and_exits_one() {
    let lotto = temp(
        "lotto.mdsl",
        "root {\n    lotto {\n        action [A]\n        action [B]\n    }\n}\n",
    );
    let o = run(&["convert", lotto.to_str().unwrap(), "--to", "btcpp"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("lotto"), "{}", text(&o));
}

#[test]
fn help_and_bare_invocation() {
    let o = run(&["--help"]);
    assert_eq!(o.status.code(), Some(0));
    for cmd in ["check", "convert"] {
        assert!(text(&o).contains(cmd), "{}", text(&o));
        let o = run(&[cmd, "--help"]);
        assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    }
    let o = run(&["no-such-command"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn run_prints_the_papers_table_and_exits_zero_when_every_criterion_holds() {
    let o = run(&[
        "run",
        "--scene",
        "scenes/cafe",
        "--tree",
        "scenes/cafe/trees/clear_cups.mdsl",
        "--trials",
        "3",
    ]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(0), "{t}");
    for col in [
        "Generating a valid BT",
        "Removing all cups",
        "Correct branching",
        "All cups in the trash bin",
    ] {
        assert!(t.contains(col), "{t}");
    }
    assert!(
        t.lines()
            .any(|l| l.starts_with("Total") && l.matches("3/3").count() == 4),
        "{t}"
    );
}

#[test]
fn run_with_misjudgement_exits_one_and_writes_json_and_traces() {
    let dir = std::env::temp_dir().join(format!("bt-cli-run-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let trace = dir.join("t.jsonl");
    let o = run(&[
        "run",
        "--scene",
        "scenes/cafe",
        "--tree",
        "scenes/cafe/trees/clear_cups.mdsl",
        "--trials",
        "2",
        "--misjudge",
        "1.0",
        "--json",
        "--trace",
        trace.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["totals"]["Correct branching"], "0/2");
    assert_eq!(v["totals"]["All cups in the trash bin"], "2/2");
    let lines = std::fs::read_to_string(&trace).unwrap();
    assert_eq!(
        lines
            .lines()
            .filter(|l| l.contains("\"type\":\"header\""))
            .count(),
        2
    );
    assert!(
        lines.contains("misjudged"),
        "the trace says why the branch went wrong"
    );
}

#[test]
fn run_rejects_unknown_perception_and_bad_rates() {
    let base = [
        "run",
        "--scene",
        "scenes/cafe",
        "--tree",
        "scenes/cafe/trees/clear_cups.mdsl",
    ];
    let o = run(&[&base[..], &["--perception", "telepathy"]].concat());
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("unknown perception"), "{}", text(&o));
    let o = run(&[&base[..], &["--misjudge", "1.5"]].concat());
    assert_eq!(o.status.code(), Some(2));
    let script = temp("answers.json", "{\"the cup contains liquid\": [\"yes\"]}");
    let o = run(&[
        &base[..],
        &["--perception", &format!("scripted:{}", script.display())],
    ]
    .concat());
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("expected true or false"), "{}", text(&o));
}

#[test]
fn run_with_a_script_follows_the_scripted_answers() {
    // The script says both cups hold liquid: both get poured, which is wrong for the empty one.
    let script = temp(
        "both_full.json",
        "{\"the cup contains liquid\": [true, true], \"there are no cups on the table\": [false, false, true]}",
    );
    let o = run(&[
        "run",
        "--scene",
        "scenes/cafe",
        "--tree",
        "scenes/cafe/trees/clear_cups.mdsl",
        "--json",
        "--perception",
        &format!("scripted:{}", script.display()),
    ]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["totals"]["Correct branching"], "0/1", "{}", text(&o));
    assert_eq!(v["totals"]["Removing all cups"], "1/1", "{}", text(&o));
}

#[test]
fn render_writes_a_png_from_the_head_camera_and_the_overview() {
    let dir = std::env::temp_dir().join(format!("bt-cli-render-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for camera in ["head", "overview"] {
        let out = dir.join(format!("{camera}.png"));
        let o = run(&[
            "render",
            "--scene",
            "scenes/cafe",
            "--tree",
            "scenes/cafe/trees/clear_cups.mdsl",
            "--ticks",
            "30",
            "--camera",
            camera,
            "--size",
            "160x120",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(0), "{}", text(&o));
        let bytes = std::fs::read(&out).unwrap();
        let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
        let reader = decoder.read_info().unwrap();
        assert_eq!((reader.info().width, reader.info().height), (160, 120));
    }
    let o = run(&[
        "render",
        "--scene",
        "scenes/cafe",
        "--size",
        "big",
        "--out",
        "/tmp/x.png",
    ]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn the_app_takes_a_screenshot_of_its_own_window_under_xvfb() {
    let xvfb = Command::new("sh")
        .args(["-c", "command -v xvfb-run"])
        .output()
        .unwrap();
    assert!(
        xvfb.status.success(),
        "this test needs Xvfb (tests/run.sh installs it: apt-get install -y xvfb xauth)"
    );
    let out = std::env::temp_dir().join(format!("bt-window-{}.png", std::process::id()));
    let o = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1920x1080x24"])
        .arg(env!("CARGO_BIN_EXE_bt-builder"))
        .arg("--screenshot")
        .arg(&out)
        .env("WGPU_BACKEND", "vulkan")
        .current_dir(root())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let bytes = std::fs::read(&out).unwrap_or_else(|e| panic!("{e}: {}", text(&o)));
    let reader = png::Decoder::new(std::io::Cursor::new(bytes))
        .read_info()
        .unwrap();
    assert!(
        reader.info().width >= 800 && reader.info().height >= 600,
        "a whole window"
    );
}

#[test]
fn plan_replays_the_shipped_example_recording_offline_into_the_shipped_tree() {
    let out = std::env::temp_dir().join(format!("bt-planned-{}.mdsl", std::process::id()));
    let o = bin()
        .current_dir(root())
        .env_remove("OPENAI_API_KEY")
        .env_remove("OPENAI_BASE_URL")
        .args([
            "plan",
            "--scene",
            "scenes/cafe",
            "--provider",
            "replay:scenes/cafe/replays/clear_cups.json",
            "--instruction",
            "Throw away all cups on the table. If a cup has liquid in it, pour the liquid into the bucket first.",
            "-o",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let planned = std::fs::read_to_string(&out).unwrap();
    let shipped =
        std::fs::read_to_string(root().join("scenes/cafe/trees/clear_cups.mdsl")).unwrap();
    let body: String = shipped
        .lines()
        .skip_while(|l| !l.starts_with("root"))
        .map(|l| format!("{l}\n"))
        .collect();
    assert_eq!(
        planned, body,
        "the example reply compiles into the paper's tree"
    );
    let rec = std::fs::read_to_string(root().join("scenes/cafe/replays/clear_cups.json")).unwrap();
    assert!(
        rec.contains("NOT produced by a real model"),
        "the example says what it is"
    );
    let _ = std::fs::remove_file(&out);
    // Without a provider and without a server in the environment, plan says how to choose one.
    let o = bin()
        .current_dir(root())
        .env_remove("OPENAI_API_KEY")
        .env_remove("OPENAI_BASE_URL")
        .args(["plan", "--scene", "scenes/cafe", "--instruction", "x"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("OPENAI_API_KEY"), "{}", text(&o));
}
