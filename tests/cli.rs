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
    let o = run(&[
        "check",
        "scenes/cafe/trees/clear_cups.mdsl",
        "--scene",
        "scenes/cafe",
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
