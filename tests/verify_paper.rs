//! The verifier on the tree shapes of the paper and of its published example prompt, instantiated with the
//! cafe scene's names (scenes/cafe): none of them is an error; warnings appear only where a failed action
//! leaves a precondition unknown, and each names that action. Negative rows keep real mistakes errors.
//!
//! The shapes follow the published prompts' examples (written here, not copied): a single action
//! (example 1), if-else with the else case a plain action (example 2), "do B before A if C" (example 3),
//! "X, then A then K, with B before A if C" (example 4), the else case omitted, nested selectors, "two cups"
//! sequences, each inside the compiled template (`retry [10]` as this project compiles it, plain `retry` as
//! the published output prompt writes it, and the paper's figure without the second GoalCheck).

use bt_builder::actions::ActionSet;
use bt_builder::format::mdsl;
use bt_builder::planner::{compile, parse_reply, DEFAULT_RETRIES};
use bt_builder::scene::Scene;
use bt_builder::tree::Tree;
use bt_builder::verify::{self, verify, verify_with, Finding, Options, Severity};
use std::path::PathBuf;
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn cafe() -> Scene {
    Scene::load_dir(root().join("scenes/cafe")).unwrap()
}

fn show(findings: &[Finding]) -> String {
    findings
        .iter()
        .map(|f| f.to_string())
        .collect::<Vec<_>>()
        .join("\n")
}

const GOAL: &str = "there are no cups on the table";

/// The compiled template around a main sequence, with the given retry line (`retry [10]` or `retry`).
fn template(main: &str, retry: &str) -> String {
    format!(
        "root {{\n    selector {{\n        action [GoalCheck, \"{GOAL}\", \"table_area\"]\n        {retry} {{\n            sequence {{\n                sequence {{\n{main}\n                }}\n                action [GoalCheck, \"{GOAL}\", \"table_area\"]\n            }}\n        }}\n    }}\n}}\n"
    )
}

/// The template with `retry [10]`.
fn t10(main: &str) -> String {
    template(main, "retry [10]")
}

/// The paper's figure of the compiled tree: `retry { sequence { main_sequence } }`, no second GoalCheck.
fn figure(main: &str) -> String {
    format!(
        "root {{\n    selector {{\n        action [GoalCheck, \"{GOAL}\", \"table_area\"]\n        retry {{\n            sequence {{\n{main}\n            }}\n        }}\n    }}\n}}\n"
    )
}

/// A bare tree: the main sequence in a sequence under the root, no template.
fn bare(main: &str) -> String {
    format!("root {{\n    sequence {{\n{main}\n    }}\n}}\n")
}

/// A model's reply compiled as the planner compiles it (retry [10]).
fn replied(reply: &str) -> String {
    let r = parse_reply(reply).unwrap_or_else(|e| panic!("{e}\n{reply}"));
    mdsl::print(&compile(&r, DEFAULT_RETRIES).unwrap_or_else(|e| panic!("{e}\n{reply}")))
}

// The cafe nodes, as a model writes them.
const PICK: &str = r#"action [PickUp, "cup", "table", "table_area"]"#;
const POUR: &str = r#"action [PourIntoBucket, "cup", "bucket", "bucket_area"]"#;
const THROW: &str = r#"action [ThrowAway, "cup", "trash_can", "trash_area"]"#;
const LIQUID: &str = r#"condition [VisualCheck, "the cup contains liquid"]"#;

/// "Do B before A if C" with the else case a plain action: the paper's cafe tree.
fn liquid_selector() -> String {
    format!("selector {{\n    sequence {{\n        {LIQUID}\n        {POUR}\n        {THROW}\n    }}\n    {THROW}\n}}")
}

fn paper_main() -> String {
    format!("{PICK}\n{}", liquid_selector())
}

/// The warning the paper's tree gets at its else ThrowAway.
const ELSE_WARNING: &str = "ThrowAway(cup, trash_can, trash_area): holding(cup) holds unless \
     ThrowAway(cup, trash_can, trash_area) let go of 'cup' before failing";

/// What a row must give.
enum Expect {
    /// No finding at all.
    Clean,
    /// No error, and exactly these warnings (each text is contained in one warning's message).
    Warnings(Vec<&'static str>),
    /// At least one error; each text is contained in some error's message.
    Errors(Vec<&'static str>),
}

fn rows() -> Vec<(&'static str, String, Expect)> {
    use Expect::*;
    let two_cups = r#"action [PickUp, "cup_1", "table", "table_area"]
action [ThrowAway, "cup_1", "trash_can", "trash_area"]
action [PickUp, "cup_2", "table", "table_area"]
action [ThrowAway, "cup_2", "trash_can", "trash_area"]"#;
    let two_cups_warning =
        "PickUp(cup_1, table, table_area): hand_empty or holding(cup_1) holds unless";
    let per_cup = |c: &str| {
        format!(
            "action [PickUp, \"{c}\", \"table\", \"table_area\"]\nselector {{\n    sequence {{\n        condition [VisualCheck, \"{c} contains liquid\"]\n        action [PourIntoBucket, \"{c}\", \"bucket\", \"bucket_area\"]\n        action [ThrowAway, \"{c}\", \"trash_can\", \"trash_area\"]\n    }}\n    action [ThrowAway, \"{c}\", \"trash_can\", \"trash_area\"]\n}}"
        )
    };
    vec![
        // Example 1: a single action.
        (
            "single action (example 1), goal checked at current_loc",
            t10(PICK).replace(
                &format!("\"{GOAL}\", \"table_area\""),
                &format!("\"{GOAL}\", \"current_loc\""),
            ),
            Clean,
        ),
        (
            "single action, retry [10]",
            t10(PICK),
            Clean,
        ),
        ("PickUp then ThrowAway", t10(&format!("{PICK}\n{THROW}")), Clean),
        (
            "PickUp then ThrowAway in their own sequence, plain retry",
            template(&format!("sequence {{\n{PICK}\n{THROW}\n}}"), "retry"),
            Clean,
        ),
        ("PickUp, PourIntoBucket, ThrowAway (no check)", t10(&format!("{PICK}\n{POUR}\n{THROW}")), Clean),
        // Example 3: do B before A if C, the else case a plain action (the paper's cafe tree).
        ("the paper's tree, retry [10]", t10(&paper_main()), Warnings(vec![ELSE_WARNING])),
        ("the paper's tree, plain retry", template(&paper_main(), "retry"), Warnings(vec![ELSE_WARNING])),
        ("the paper's tree in the paper's figure template", figure(&paper_main()), Warnings(vec![ELSE_WARNING])),
        ("the paper's tree without the template", bare(&paper_main()), Warnings(vec![ELSE_WARNING])),
        (
            "the paper's tree on an instance (cup_1)",
            t10(&paper_main().replace("\"cup\"", "\"cup_1\"")),
            Warnings(vec![
                "ThrowAway(cup_1, trash_can, trash_area): holding(cup_1) holds unless ThrowAway(cup_1, trash_can, trash_area) let go of 'cup_1' before failing",
            ]),
        ),
        (
            "the paper's tree with the visual check called as an action",
            t10(&paper_main().replace("condition [VisualCheck", "action [VisualCheck")),
            Warnings(vec![ELSE_WARNING]),
        ),
        // Example 2: if C do A, else do B.
        (
            "if liquid pour, else throw away (example 2)",
            t10(&format!("{PICK}\nselector {{\n    sequence {{\n        {LIQUID}\n        {POUR}\n    }}\n    {THROW}\n}}")),
            Clean,
        ),
        // The else case omitted.
        (
            "else omitted: a selector with only the if case",
            t10(&format!("{PICK}\nselector {{\n    sequence {{\n        {LIQUID}\n        {POUR}\n        {THROW}\n    }}\n}}")),
            Clean,
        ),
        (
            "else omitted, ThrowAway after the selector",
            t10(&format!("{PICK}\nselector {{\n    sequence {{\n        {LIQUID}\n        {POUR}\n    }}\n}}\n{THROW}")),
            Clean,
        ),
        (
            "the check as a step of a sequence",
            t10(&format!("{PICK}\nsequence {{\n    {LIQUID}\n    {POUR}\n}}\n{THROW}")),
            Clean,
        ),
        (
            "else case a visual check of the opposite",
            t10(&format!("{PICK}\nselector {{\n    sequence {{\n        {LIQUID}\n        {POUR}\n    }}\n    condition [VisualCheck, \"the cup is empty\"]\n}}\n{THROW}")),
            Clean,
        ),
        // Nested selectors.
        (
            "nested selectors",
            t10(&format!("{PICK}\nselector {{\n    sequence {{\n        {LIQUID}\n        selector {{\n            sequence {{\n                condition [VisualCheck, \"the liquid is coffee\"]\n                {POUR}\n            }}\n            {POUR}\n        }}\n        {THROW}\n    }}\n    {THROW}\n}}")),
            Warnings(vec![ELSE_WARNING]),
        ),
        (
            "the else case a sequence (example 4's form, nothing after A)",
            t10(&format!("{PICK}\nselector {{\n    sequence {{\n        {LIQUID}\n        {POUR}\n        {THROW}\n    }}\n    sequence {{\n        {THROW}\n    }}\n}}")),
            Warnings(vec![ELSE_WARNING]),
        ),
        (
            "a selector around the whole cup: clear table as the else case",
            t10(&format!("selector {{\n    sequence {{\n        condition [VisualCheck, \"there is a cup on the table\"]\n        {PICK}\n        {THROW}\n    }}\n    condition [VisualCheck, \"the table is clear\"]\n}}")),
            Clean,
        ),
        (
            "retry around PickUp inside the main sequence",
            t10(&format!("retry [3] {{\n    {PICK}\n}}\n{}", liquid_selector())),
            Warnings(vec![ELSE_WARNING]),
        ),
        // Two cups.
        ("two cups, one after the other", t10(two_cups), Warnings(vec![two_cups_warning])),
        ("two cups, plain retry", template(two_cups, "retry"), Warnings(vec![two_cups_warning])),
        (
            "two cups by type name",
            t10(&format!("{PICK}\n{THROW}\n{PICK}\n{THROW}")),
            Clean,
        ),
        (
            "two cups, each with the liquid selector",
            t10(&format!("{}\n{}", per_cup("cup_1"), per_cup("cup_2"))),
            Warnings(vec![
                "ThrowAway(cup_1, trash_can, trash_area): holding(cup_1) holds unless ThrowAway(cup_1, trash_can, trash_area) let go of 'cup_1' before failing",
                "ThrowAway(cup_2, trash_can, trash_area): holding(cup_2) holds unless ThrowAway(cup_2, trash_can, trash_area) let go of 'cup_2' before failing",
                two_cups_warning,
            ]),
        ),
        // Replies as a model writes them, compiled by the planner.
        (
            "model reply: a single action (example 1's form)",
            replied("```python\n{\n    \"MAIN_SEQUENCE\": 'action [PickUp, \"cup\", \"table\", \"table_area\"]',\n    \"ULTIMATE_GOAL\": \"The cup is being held by a robot hand\"\n    \"WHERE_TO_CHECK_GOAL\":\"current_loc\"\n}\n```"),
            Clean,
        ),
        (
            "model reply: the paper's tree",
            replied(&format!(
                "Here is the tree.\n```python\n{{\n    \"MAIN_SEQUENCE\": 'sequence {{\n{}\n}}',\n    \"ULTIMATE_GOAL\": \"{GOAL}\",\n    \"WHERE_TO_CHECK_GOAL\": \"table_area\"\n}}\n```\n",
                paper_main()
            )),
            Warnings(vec![ELSE_WARNING]),
        ),
        // Negative rows: real mistakes stay errors.
        (
            "ThrowAway before any PickUp",
            bare(&format!("{THROW}\n{PICK}")),
            Errors(vec!["ThrowAway(cup, trash_can, trash_area): 'cup' is not in hand (the hand is empty)"]),
        ),
        (
            "ThrowAway before any PickUp, in the template",
            t10(&format!("{THROW}\n{PICK}")),
            Errors(vec!["ThrowAway(cup, trash_can, trash_area): 'cup' may not be in hand (the hand may be empty)"]),
        ),
        (
            "PourIntoBucket with an empty hand",
            bare(POUR),
            Errors(vec!["PourIntoBucket(cup, bucket, bucket_area): 'cup' is not in hand (the hand is empty)"]),
        ),
        (
            "PourIntoBucket after the cup was thrown away",
            t10(&format!("{PICK}\n{THROW}\n{POUR}")),
            Errors(vec!["PourIntoBucket(cup, bucket, bucket_area): 'cup' is not in hand (the hand is empty)"]),
        ),
        (
            "unknown action",
            t10(&paper_main().replace("PourIntoBucket", "PourInBucket")),
            Errors(vec!["unknown action 'PourInBucket'"]),
        ),
        (
            "unknown object",
            t10(&paper_main().replace("\"cup\"", "\"mug\"")),
            Errors(vec!["'mug' is not an object of the scene"]),
        ),
        (
            "unknown asset",
            t10(&format!("{PICK}\naction [ThrowAway, \"cup\", \"sink\", \"trash_area\"]")),
            Errors(vec!["'sink' is not an asset of the scene"]),
        ),
        (
            "a second PickUp with a full hand",
            t10(r#"action [PickUp, "cup_1", "table", "table_area"]
action [PickUp, "cup_2", "table", "table_area"]"#),
            Errors(vec!["PickUp(cup_2, table, table_area): the hand is full (it holds 'cup_1')"]),
        ),
        (
            "the else case throws away a cup never picked up",
            t10(&per_cup("cup_1").replace(
                "    action [ThrowAway, \"cup_1\", \"trash_can\", \"trash_area\"]\n}",
                "    action [ThrowAway, \"cup_2\", \"trash_can\", \"trash_area\"]\n}",
            )),
            Errors(vec!["ThrowAway(cup_2, trash_can, trash_area): 'cup_2' may not be in hand"]),
        ),
        (
            // Example 4's form with a step K after A in both cases: when K fails after A succeeded, the
            // selector runs the else case with the cup already thrown away. A real hazard, nothing failed
            // part-way: an error.
            "example 4 with a check after ThrowAway in both cases",
            t10(&format!("{PICK}\nselector {{\n    sequence {{\n        {LIQUID}\n        {POUR}\n        {THROW}\n        condition [VisualCheck, \"the cup is in the trash can\"]\n    }}\n    sequence {{\n        {THROW}\n        condition [VisualCheck, \"the cup is in the trash can\"]\n    }}\n}}")),
            Errors(vec!["ThrowAway(cup, trash_can, trash_area): 'cup' may not be in hand (the hand may be empty)"]),
        ),
    ]
}

/// Every warning says which failed action it is about, and its path goes through that failure.
fn assert_warning_names_its_failure(name: &str, f: &Finding) {
    let (_, why) = f
        .message
        .split_once(" holds unless ")
        .unwrap_or_else(|| panic!("{name}: warning without 'holds unless': {f}"));
    let cause = why
        .find(')')
        .map(|i| &why[..=i])
        .unwrap_or_else(|| panic!("{name}: the warning names no action: {f}"));
    assert!(
        f.path.iter().any(|s| *s == format!("{cause} failed")),
        "{name}: the path of\n{f}\ndoes not go through '{cause} failed'"
    );
}

#[test]
fn paper_shapes_verify_without_errors_and_mistakes_stay_errors() {
    let scene = cafe();
    let rows = rows();
    assert!(rows.len() >= 30, "{} rows", rows.len());
    let (mut positive, mut negative) = (0, 0);
    for (name, text, expect) in rows {
        let tree: Tree = mdsl::parse(&text).unwrap_or_else(|e| panic!("{name}: {e}\n{text}"));
        let findings = verify(&tree, &scene.actions, &scene.environment);
        let errors: Vec<&Finding> = findings
            .iter()
            .filter(|f| f.severity == Severity::Error)
            .collect();
        let warnings: Vec<&Finding> = findings
            .iter()
            .filter(|f| f.severity == Severity::Warning)
            .collect();
        let all = show(&findings);
        if std::env::var("VERIFY_DEBUG").is_ok() {
            eprintln!("== {name}\n{all}");
        }
        match expect {
            Expect::Clean => {
                positive += 1;
                assert!(findings.is_empty(), "{name}:\n{all}\n{text}");
            }
            Expect::Warnings(want) => {
                positive += 1;
                assert!(errors.is_empty(), "{name}: errors:\n{all}\n{text}");
                assert_eq!(warnings.len(), want.len(), "{name}:\n{all}\n{text}");
                for w in &want {
                    assert!(
                        warnings.iter().any(|f| f.message.contains(w)),
                        "{name}: no warning with {w:?}:\n{all}"
                    );
                }
                for f in &warnings {
                    assert_warning_names_its_failure(name, f);
                }
            }
            Expect::Errors(want) => {
                negative += 1;
                assert!(
                    verify::has_errors(&findings),
                    "{name}: no error:\n{all}\n{text}"
                );
                for w in &want {
                    assert!(
                        errors.iter().any(|f| f.message.contains(w)),
                        "{name}: no error with {w:?}:\n{all}"
                    );
                }
            }
        }
    }
    assert!(
        positive >= 20 && negative >= 4,
        "{positive} positive, {negative} negative rows"
    );
}

#[test]
fn the_shipped_cafe_tree_is_the_papers_shape_with_one_warning() {
    let scene = cafe();
    let shipped = mdsl::parse(&scene.tree("clear_cups").unwrap().text).unwrap();
    assert_eq!(
        mdsl::print(&shipped),
        mdsl::print(&mdsl::parse(&t10(&paper_main())).unwrap()),
        "the shipped tree is the paper's tree in the template"
    );
    let findings = verify(&shipped, &scene.actions, &scene.environment);
    assert_eq!(findings.len(), 1, "{}", show(&findings));
    let f = &findings[0];
    assert_eq!(f.severity, Severity::Warning);
    assert_eq!(
        f.to_string(),
        format!(
            "24:25: warning: {ELSE_WARNING} (path: GoalCheck({GOAL}, table_area) failed -> \
             PickUp(cup, table, table_area) succeeded -> VisualCheck(the cup contains liquid) succeeded -> \
             PourIntoBucket(cup, bucket, bucket_area) succeeded -> ThrowAway(cup, trash_can, trash_area) failed)"
        )
    );
}

/// The cafe definitions with `"on_failure": [..]` added to one node, through the file form as a user
/// writes it.
fn with_on_failure(node: &str, on_failure: &str) -> ActionSet {
    let text = std::fs::read_to_string(root().join("scenes/cafe/actions.json5")).unwrap();
    let marker = format!("\"Node\": \"{node}\",");
    let at = text.find(&marker).expect("node in the file");
    let mut changed = text.clone();
    changed.insert_str(
        at,
        &format!("\"on_failure\": [{on_failure}],\n            "),
    );
    ActionSet::from_json5(&changed).unwrap_or_else(|e| panic!("{e}\n{changed}"))
}

#[test]
fn an_on_failure_declaration_decides_what_a_failure_leaves() {
    let scene = cafe();
    let tree = mdsl::parse(&t10(&paper_main())).unwrap();
    // A ThrowAway that is known to keep the cup when it fails: the else ThrowAway is fine.
    let keeps = with_on_failure("ThrowAway", "\"holding(@object)\"");
    let d = keeps.get("ThrowAway").unwrap();
    assert_eq!(d.on_failure.as_ref().map(Vec::len), Some(1));
    let findings = verify(&tree, &keeps, &scene.environment);
    assert!(findings.is_empty(), "{}", show(&findings));
    // One that is known to drop it: the else ThrowAway runs with an empty hand, an error.
    let drops = with_on_failure("ThrowAway", "\"hand_empty\"");
    let findings = verify(&tree, &drops, &scene.environment);
    assert_eq!(findings.len(), 1, "{}", show(&findings));
    assert_eq!(findings[0].severity, Severity::Error);
    assert!(
        findings[0]
            .message
            .contains("'cup' may not be in hand (the hand may be empty)"),
        "{}",
        show(&findings)
    );
    // Without a declaration a failed PickUp leaves the hand unknown: a warning that names it.
    let text = "root {\n    sequence {\n        succeed {\n            action [PickUp, \"cup_1\", \"table\", \"table_area\"]\n        }\n        action [ThrowAway, \"cup_1\", \"trash_can\", \"trash_area\"]\n    }\n}\n";
    let tree = mdsl::parse(text).unwrap();
    let findings = verify(&tree, &scene.actions, &scene.environment);
    assert_eq!(findings.len(), 1, "{}", show(&findings));
    assert_eq!(findings[0].severity, Severity::Warning);
    assert_eq!(
        findings[0].message,
        "ThrowAway(cup_1, trash_can, trash_area): holding(cup_1) holds unless PickUp(cup_1, table, table_area) \
         failed before grasping 'cup_1'"
    );
    // Declared: a failed PickUp leaves the hand empty, so the ThrowAway after it is an error.
    let empty = with_on_failure("PickUp", "\"hand_empty\"");
    let findings = verify(&tree, &empty, &scene.environment);
    assert!(verify::has_errors(&findings), "{}", show(&findings));
}

#[test]
fn on_failure_literals_are_checked_when_read() {
    let scene = cafe();
    let text = std::fs::read_to_string(root().join("scenes/cafe/actions.json5")).unwrap();
    let at = text.find("\"Node\": \"ThrowAway\",").unwrap();
    for (bad, why) in [
        (
            "\"holding(@thing)\"",
            "'@thing' is not an argument of ThrowAway",
        ),
        ("\"holding(\"", "on_failure"),
        ("3", "each on_failure literal must be a string"),
    ] {
        let mut changed = text.clone();
        changed.insert_str(at, &format!("\"on_failure\": [{bad}], "));
        let e = ActionSet::from_json5(&changed).unwrap_err();
        assert!(e.to_string().contains(why), "{bad}: {e}");
    }
    let mut changed = text.clone();
    changed.insert_str(at, "\"on_failure\": \"hand_empty\", ");
    assert!(ActionSet::from_json5(&changed).is_err());
    // The shipped definitions declare none: what a failure leaves is unknown.
    assert!(scene
        .actions
        .definitions()
        .iter()
        .all(|d| d.on_failure.is_none()));
}

#[test]
fn a_failed_navigation_leaves_the_location_in_doubt() {
    let scene = cafe();
    let general = ActionSet::from_json5(
        &std::fs::read_to_string(root().join("assets/actions/cafe_general.json5")).unwrap(),
    )
    .unwrap();
    let text = "root {\n    sequence {\n        succeed {\n            action [GoTo, \"table_area\"]\n        }\n        action [PickUp, \"cup\", \"table\", \"table_area\"]\n    }\n}\n";
    let tree = mdsl::parse(text).unwrap();
    // From a known place: where the robot is depends only on how far GoTo got. A warning naming it.
    let from_trash = Options {
        initial_location: Some("trash_area".into()),
        ..Options::default()
    };
    let findings = verify_with(&tree, &general, &scene.environment, &from_trash);
    assert_eq!(findings.len(), 1, "{}", show(&findings));
    assert_eq!(findings[0].severity, Severity::Warning);
    assert_eq!(
        findings[0].message,
        "PickUp(cup, table, table_area): robot_at(table_area) holds unless GoTo(table_area) stopped on its \
         way to 'table_area' before failing, or GoTo(table_area) failed before setting off"
    );
    // From an unknown place the failure is not the only reason: an error, as before.
    let findings = verify_with(&tree, &general, &scene.environment, &Options::default());
    assert!(verify::has_errors(&findings), "{}", show(&findings));
    assert!(
        findings[0]
            .message
            .contains("where it is is unknown; go there first"),
        "{}",
        show(&findings)
    );
}

fn check_exit(path: &std::path::Path) -> (Option<i32>, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_bt-builder"))
        .current_dir(root())
        .args(["check", path.to_str().unwrap(), "--scene", "scenes/cafe"])
        .output()
        .unwrap();
    (
        o.status.code(),
        format!(
            "{}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        ),
    )
}

#[test]
fn check_exits_zero_with_warnings_only_and_one_with_errors() {
    let dir = std::env::temp_dir().join(format!("bt-verify-paper-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (code, out) = check_exit(&root().join("scenes/cafe/trees/clear_cups.mdsl"));
    assert_eq!(code, Some(0), "{out}");
    assert!(
        out.contains(": warning: ThrowAway(cup, trash_can, trash_area): holding(cup) holds unless"),
        "{out}"
    );
    assert!(out.contains("0 error(s), 1 warning(s)"), "{out}");
    let bad = dir.join("throw_first.mdsl");
    std::fs::write(&bad, bare(&format!("{THROW}\n{PICK}"))).unwrap();
    let (code, out) = check_exit(&bad);
    assert_eq!(code, Some(1), "{out}");
    assert!(out.contains("error: ThrowAway"), "{out}");
    let garbage = dir.join("garbage.mdsl");
    std::fs::write(&garbage, "root { sequence {").unwrap();
    let (code, out) = check_exit(&garbage);
    assert_eq!(code, Some(2), "{out}");
    let _ = std::fs::remove_dir_all(&dir);
}
