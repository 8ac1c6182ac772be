//! The paper's side of planning: its prompt folder layout works as published, both prompt folders make
//! complete requests, and `plan` takes replies shaped as GPT-4-class models answer the paper's prompts
//! (prose, step-by-step reasoning, a fenced python block in the examples' quirks) and refuses the ones
//! that must not run. The published files themselves are never copied here: the test folders are
//! written below in the same layout, in our own words.

use super::support::cli::{bt, out};
use bt_builder::model::{ChatReply, ChatRequest, Exchange, Message, Recording, Role};
use bt_builder::planner::{
    build_plan_messages_with, load_prompts, PromptPart, PromptSet, DEFAULT_TEMPERATURE,
    DEFAULT_TOP_P,
};
use bt_builder::scene::Scene;
use std::path::PathBuf;
use std::process::Output;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn cafe() -> Scene {
    Scene::load_dir(root().join("scenes/cafe")).unwrap()
}

fn cafe_actions_file() -> String {
    std::fs::read_to_string(root().join("scenes/cafe/actions.json5")).unwrap()
}

/// A fresh empty folder for one test.
fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("bt-paper-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A prompt folder in the paper's published layout (its file names, its placeholders, a system.txt
/// without a marker, a query.txt without a marker, its own acknowledgement), in our words.
fn paper_layout_folder(name: &str) -> PathBuf {
    let d = temp_dir(name);
    let files = [
        (
            "system.txt",
            "You turn requests into robot plans. (test system turn)",
        ),
        (
            "role_prompt.txt",
            "[user]\nTEST-ROLE: you plan for a robot. Wait for \"Start working.\" and answer \"Ready for more.\" until then.\n[assistant]\nReady for more.",
        ),
        (
            "environment_prompt.txt",
            "[user]\nTEST-ENVIRONMENT: the scene comes as a dictionary of five sections.\n[assistant]\nReady for more.",
        ),
        (
            "output_prompt.txt",
            "[user]\nTEST-OUTPUT: answer with MAIN_SEQUENCE, ULTIMATE_GOAL and WHERE_TO_CHECK_GOAL.\n[assistant]\nReady for more.",
        ),
        (
            "action_prompt.txt",
            "[user]\nTEST-ACTIONS: the nodes are\n\"\"\"\nNODE_DEFINITION_PLACEHOLDER\n\"\"\"\n[assistant]\nReady for more.",
        ),
        (
            "example_prompt.txt",
            "[user]\nTEST-EXAMPLES: 'action [PickUp, \"object1\", \"asset1\", \"area1\"]'\n[assistant]\nReady for more.",
        ),
        (
            "query.txt",
            "Start working. The scene:\n\"\"\"\n{\"environment\":[ENVIRONMENT]}\n\"\"\"\nThe request:\n\"\"\"\n{\"instruction\": [INSTRUCTION]}\n\"\"\"\nThink step by step.",
        ),
        // Not a prompt part: ignored, as the published folder's README is.
        ("README.md", "# test prompts\n"),
    ];
    for (f, t) in files {
        std::fs::write(d.join(f), t).unwrap();
    }
    d
}

fn all_text(messages: &[Message]) -> String {
    messages
        .iter()
        .map(|m| m.joined_text())
        .collect::<Vec<_>>()
        .join("\n")
}

/// No placeholder of either layout is left in the messages.
fn assert_filled(m: &[Message]) {
    let text = all_text(m);
    for p in [
        "{{",
        "[ENVIRONMENT]",
        "[INSTRUCTION]",
        "NODE_DEFINITION_PLACEHOLDER",
    ] {
        assert!(!text.contains(p), "{p} left in:\n{text}");
    }
}

#[test]
fn the_papers_folder_layout_makes_a_complete_request() {
    let dir = paper_layout_folder("layout");
    let set = PromptSet::load_dir(&dir).unwrap();
    let scene = cafe();
    let raw = cafe_actions_file();
    let m = build_plan_messages_with(
        &set,
        &scene.environment,
        &scene.actions,
        Some(&raw),
        "Throw away all cups",
        10,
    )
    .unwrap();
    // system, five parts each with the folder's own acknowledgement (none added), the query.
    let roles: Vec<Role> = m.iter().map(|x| x.role).collect();
    let mut want = vec![Role::System];
    for _ in 0..5 {
        want.extend([Role::User, Role::Assistant]);
    }
    want.push(Role::User);
    assert_eq!(roles, want, "{m:#?}");
    assert_eq!(
        m[0].joined_text(),
        "You turn requests into robot plans. (test system turn)"
    );
    for i in 0..5 {
        assert_eq!(
            m[2 + 2 * i].joined_text(),
            "Ready for more.",
            "kept as written"
        );
    }
    for (i, tag) in [
        "TEST-ROLE",
        "TEST-ENVIRONMENT",
        "TEST-OUTPUT",
        "TEST-ACTIONS",
        "TEST-EXAMPLES",
    ]
    .iter()
    .enumerate()
    {
        assert!(m[1 + 2 * i].joined_text().starts_with(tag), "{i}: {m:#?}");
    }
    assert_filled(&m);
    // NODE_DEFINITION_PLACEHOLDER is the node-definition file's own text, as the paper's code does.
    assert!(
        m[7].joined_text().contains(raw.trim()),
        "{}",
        m[7].joined_text()
    );
    // [ENVIRONMENT] is the environment as json.dumps writes it (one line, the five sections, no
    // simulation extension), [INSTRUCTION] the instruction as typed.
    let q = m[11].joined_text();
    assert!(q.starts_with("Start working."), "{q}");
    assert!(
        q.contains("{\"environment\":{\"semantic_map_locations\": {\"table_area\": "),
        "{q}"
    );
    assert!(q.contains("\"asset_object_relations\": {\"table\": [\"(on_something)cup\"]"));
    assert!(!q.contains("simulation"), "{q}");
    assert!(q.contains("{\"instruction\": Throw away all cups}"), "{q}");
    // The parts the paper has no file for come from the built-in set, and the set says so.
    let origins = set.origins();
    assert_eq!(origins.len(), PromptPart::ALL.len());
    for (part, origin) in origins {
        if part.is_plan_part() {
            let name = part.paper_file_name().unwrap();
            assert!(origin.ends_with(name), "{part}: {origin}");
        } else {
            assert!(origin.contains("built in"), "{part}: {origin}");
            assert_eq!(
                set.file(part).turns,
                PromptSet::builtin().file(part).turns,
                "{part}"
            );
        }
    }
}

#[test]
fn the_projects_own_folder_makes_a_complete_request_with_the_papers_instructions() {
    let set = PromptSet::load_dir(root().join("prompts")).unwrap();
    let scene = cafe();
    let m = build_plan_messages_with(
        &set,
        &scene.environment,
        &scene.actions,
        Some(&cafe_actions_file()),
        "throw away all cups",
        10,
    )
    .unwrap();
    assert_eq!(m.len(), 12);
    assert_eq!(m[0].role, Role::System);
    assert_filled(&m);
    let text = all_text(&m);
    // The environment, the instruction and the node definitions are inside.
    let q = m[11].joined_text();
    assert!(q.contains("\"throw away all cups\""), "{q}");
    assert!(q.contains("\"semantic_map_locations\""), "{q}");
    assert!(q.contains("\"trash_area\""), "{q}");
    assert!(text.contains("action [PourIntoBucket, \"@object\", \"@asset\", \"@location\"]"));
    // The paper's instructions, in the project's words.
    let lower = text.to_lowercase();
    for needle in [
        "start working.",                              // the hand-off after the staged parts
        "think step by step",                          // reason before answering
        "use only the nodes of the robot action list", // rule 1
        "from the environment above",                  // rule 2
        "valid python dictionary",                     // rule 3
        "```python",                                   // rule 4
        "always write the else case",                  // rule 5
        "visualcheck may only be the first child of a sequence",
        "goalcheck is not yours to write",
        "do not write a second check of the opposite",
    ] {
        assert!(lower.contains(needle), "missing: {needle}");
    }
    // The query hands over: it starts with "Start working.", and the role part announces it.
    assert!(q.starts_with("Start working."), "{q}");
    assert!(m[1].joined_text().contains("\"Start working.\""));
}

/// MDSL blocks of the example part: none writes the else case as a second VisualCheck, and every
/// VisualCheck opens its sequence (the paper's examples and node rules).
#[test]
fn the_projects_examples_teach_the_else_case_as_a_plain_action() {
    let example = std::fs::read_to_string(root().join("prompts/example.txt")).unwrap();
    let blocks: Vec<&str> = example.split("'''").skip(1).step_by(2).collect();
    assert!(blocks.len() >= 3, "{example}");
    let mut selectors = 0;
    for b in &blocks {
        let tree = bt_builder::format::mdsl::parse(&format!("root {{ sequence {{ {b} }} }}"))
            .unwrap_or_else(|e| panic!("{e}: {b}"));
        let text = bt_builder::format::mdsl::print(&tree);
        assert!(!text.contains("GoalCheck"), "{b}");
        let lines: Vec<&str> = text.lines().map(str::trim).collect();
        for (i, l) in lines.iter().enumerate() {
            if l.contains("[VisualCheck") {
                assert_eq!(
                    lines[i - 1],
                    "sequence {",
                    "a VisualCheck opens its sequence: {b}"
                );
            }
            if *l == "selector {" {
                selectors += 1;
            }
        }
        assert!(
            text.matches("[VisualCheck").count() <= 1,
            "no second check of the opposite: {b}"
        );
    }
    assert!(selectors >= 2, "the examples show the if/else shape");
    // The examples use another robot and room than the cafe scene.
    for name in ["trash_can", "PourIntoBucket", "ThrowAway", "bucket"] {
        assert!(!example.contains(name), "{name}");
    }
}

#[test]
fn both_names_of_one_part_or_a_missing_plan_part_are_errors() {
    let dir = paper_layout_folder("both");
    std::fs::write(dir.join("role.txt"), "[user]\nanother role\n").unwrap();
    let e = PromptSet::load_dir(&dir).unwrap_err();
    assert!(e.to_string().contains("same part"), "{e}");
    std::fs::remove_file(dir.join("role.txt")).unwrap();
    std::fs::remove_file(dir.join("query.txt")).unwrap();
    let e = PromptSet::load_dir(&dir).unwrap_err();
    assert!(e.to_string().contains("query.txt: cannot read"), "{e}");
    // The query must carry the instruction in one of the two forms.
    std::fs::write(dir.join("query.txt"), "Start working. [ENVIRONMENT]").unwrap();
    let e = PromptSet::load_dir(&dir).unwrap_err();
    assert!(e.to_string().contains("[INSTRUCTION]"), "{e}");
}

#[test]
fn prompt_reads_the_papers_layout_and_says_where_each_part_came_from() {
    let dir = paper_layout_folder("cli");
    let o = bt(&[
        "prompt",
        "--scene",
        "scenes/cafe",
        "--instruction",
        "clear the table",
        "--prompts",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", out(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stdout.starts_with("=== system ===\nYou turn requests into robot plans."));
    assert!(
        stdout.contains("{\"instruction\": clear the table}"),
        "{stdout}"
    );
    assert!(stdout.contains("\"Node\": \"PickUp\""), "{stdout}");
    let line = |part: &str| {
        stderr
            .lines()
            .find(|l| l.starts_with(part))
            .unwrap_or_else(|| panic!("no line for {part}: {stderr}"))
            .to_string()
    };
    assert!(line("role.txt:").ends_with("role_prompt.txt"), "{stderr}");
    assert!(line("query.txt:").ends_with("query.txt"), "{stderr}");
    assert!(line("self_prompt.txt:").contains("built in"), "{stderr}");
    assert!(line("feedback.txt:").contains("built in"), "{stderr}");
    assert!(line("edited_tree.txt:").contains("built in"), "{stderr}");
}

// ---------------------------------------------------------------------------------------------------
// Replies as models write them, through the replay provider and `plan`

const INSTRUCTION: &str =
    "Throw away all cups on the table. If a cup has liquid in it, pour the liquid into the bucket first.";

/// A recording that answers the first plan request for `INSTRUCTION` in the cafe scene with `reply`.
fn recording_for(name: &str, reply: &str) -> PathBuf {
    let scene = cafe();
    let prompts = load_prompts(
        Some(&root().join("prompts")),
        Some(&root().join("scenes/cafe")),
    )
    .unwrap();
    let messages = build_plan_messages_with(
        &prompts,
        &scene.environment,
        &scene.actions,
        Some(&cafe_actions_file()),
        INSTRUCTION,
        10,
    )
    .unwrap();
    let mut rec = Recording::new("Hand-written test replies, NOT produced by a real model.");
    rec.exchanges.push(Exchange {
        request: ChatRequest {
            messages,
            temperature: Some(DEFAULT_TEMPERATURE),
            top_p: Some(DEFAULT_TOP_P),
            max_tokens: None,
        },
        reply: ChatReply {
            text: reply.to_string(),
            model: "hand-written".into(),
            finish_reason: Some("stop".into()),
            usage: None,
        },
    });
    let path = temp_dir(&format!("rec-{name}")).join("rec.json");
    rec.save(&path).unwrap();
    path
}

fn plan_with(name: &str, reply: &str, extra: &[&str]) -> (Output, PathBuf) {
    let rec = recording_for(name, reply);
    let tree = rec.with_file_name("tree.mdsl");
    let provider = format!("replay:{}", rec.display());
    let mut args = vec![
        "plan",
        "--scene",
        "scenes/cafe",
        "--provider",
        &provider,
        "--instruction",
        INSTRUCTION,
        "--no-stream",
        "-o",
        tree.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    (bt(&args), tree)
}

/// The paper's example_prompt.txt shape: a multi-line single-quoted MAIN_SEQUENCE indented deep, `//`
/// comments after nodes, no comma between entries, the else case a plain action.
const PAPER_SHAPED: &str = r#"Let's think step by step.
1. The robot first picks up a cup from the table.
2. It checks whether the cup contains liquid. If so, it pours the liquid into the bucket and then throws the cup away.
3. Otherwise (the else case) it throws the cup away directly.
4. The retry repeats this until no cup is left on the table.

```python
{
    "MAIN_SEQUENCE": 'sequence {
                            action [PickUp, "cup", "table", "table_area"]
                            selector {
                                sequence {
                                    condition [VisualCheck, "the cup contains liquid"]
                                    action [PourIntoBucket, "cup", "bucket" "bucket_area"] // this is the IF case
                                    action [ThrowAway, "cup", "trash_can", "trash_area"]
                                }
                            action [ThrowAway, "cup", "trash_can", "trash_area"] // this is the ELSE case
                            }
                        }',
    "ULTIMATE_GOAL": "There are no cups on the table"
    "WHERE_TO_CHECK_GOAL":"table_area"
}
```
This way every cup is handled, whether it holds liquid or not."#;

/// Python quoting: single-quoted keys in lower case, a trailing comma, `#` comments, triple quotes.
const PYTHON_SHAPED: &str = r#"Sure! Here's my reasoning, step by step:

- Pick up the cup on the table.
- If it has liquid, pour it into the bucket, then throw the cup into the trash can.
- Else, just throw it away.

```python
{
    # one cup per round; the template repeats it
    'main_sequence': '''
action [PickUp, 'cup', 'table', 'table_area']
selector {
    sequence {
        condition [VisualCheck, 'the cup contains liquid']
        action [PourIntoBucket, 'cup', 'bucket', 'bucket_area']
        action [ThrowAway, 'cup', 'trash_can', 'trash_area']
    }
    action [ThrowAway, 'cup', 'trash_can', 'trash_area']
}
''',
    'ultimate_goal': 'there are no cups on the table',
    'where_to_check_goal': 'table_area',
}
```"#;

/// JSON with lowercase keys in a ```json fence, after reasoning; MAIN_SEQUENCE on one line as the
/// paper's first example writes it.
const JSON_SHAPED: &str = "Let's think step by step. The table holds one cup; it has to be picked up and thrown into the trash can. The liquid check decides whether to pour first.\n\n```json\n{\n  \"main_sequence\": \"action [PickUp, \\\"cup\\\", \\\"table\\\", \\\"table_area\\\"] selector { sequence { condition [VisualCheck, \\\"the cup contains liquid\\\"] action [PourIntoBucket, \\\"cup\\\", \\\"bucket\\\", \\\"bucket_area\\\"] action [ThrowAway, \\\"cup\\\", \\\"trash_can\\\", \\\"trash_area\\\"] } action [ThrowAway, \\\"cup\\\", \\\"trash_can\\\", \\\"trash_area\\\"] }\",\n  \"ultimate_goal\": \"no cups remain on the table\",\n  \"where_to_check_goal\": \"table_area\"\n}\n```";

/// A node the robot does not have.
const UNKNOWN_ACTION: &str = r#"Step by step: pick the cup up, wipe it, throw it away.

```python
{
    "MAIN_SEQUENCE": 'action [PickUp, "cup", "table", "table_area"]
                      action [Wipe, "cup", "table_area"]
                      action [ThrowAway, "cup", "trash_can", "trash_area"]',
    "ULTIMATE_GOAL": "there are no cups on the table",
    "WHERE_TO_CHECK_GOAL": "table_area"
}
```"#;

/// An object the environment does not have.
const HALLUCINATED_OBJECT: &str = r#"Let's think step by step. First the mug, then the trash.

```python
{
    "MAIN_SEQUENCE": 'action [PickUp, "mug", "table", "table_area"]
                      action [ThrowAway, "mug", "trash_can", "trash_area"]',
    "ULTIMATE_GOAL": "there are no cups on the table",
    "WHERE_TO_CHECK_GOAL": "table_area"
}
```"#;

/// No dictionary at all.
const NO_DICTIONARY: &str = "Let's think step by step. The robot should pick up each cup, pour out any liquid into the bucket, and throw the cup into the trash can. I can write the behavior tree once you confirm the cup's location.";

/// ThrowAway before any PickUp.
const THROW_BEFORE_PICK: &str = r#"Let's think step by step: the cups go straight into the trash.

```python
{
    "MAIN_SEQUENCE": 'action [ThrowAway, "cup", "trash_can", "trash_area"]',
    "ULTIMATE_GOAL": "there are no cups on the table",
    "WHERE_TO_CHECK_GOAL": "table_area"
}
```"#;

/// The MAIN_SEQUENCE the three good replies mean, canonical.
fn the_papers_cafe_main() -> String {
    let t = bt_builder::format::mdsl::parse(
        r#"root { sequence {
            action [PickUp, "cup", "table", "table_area"]
            selector {
                sequence {
                    condition [VisualCheck, "the cup contains liquid"]
                    action [PourIntoBucket, "cup", "bucket", "bucket_area"]
                    action [ThrowAway, "cup", "trash_can", "trash_area"]
                }
                action [ThrowAway, "cup", "trash_can", "trash_area"]
            }
        } }"#,
    )
    .unwrap();
    let text = bt_builder::format::mdsl::print(&t);
    // The lines inside `root { sequence { ... } }`, dedented.
    let lines: Vec<&str> = text.lines().collect();
    lines[2..lines.len() - 2]
        .iter()
        .map(|l| l.trim())
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn plan_accepts_replies_shaped_as_models_answer_the_papers_prompts() {
    let main = the_papers_cafe_main();
    for (name, reply) in [
        ("paper", PAPER_SHAPED),
        ("python", PYTHON_SHAPED),
        ("json", JSON_SHAPED),
    ] {
        let (o, tree) = plan_with(name, reply, &[]);
        assert_eq!(o.status.code(), Some(0), "{name}: {}", out(&o));
        let text = std::fs::read_to_string(&tree).unwrap();
        let t = bt_builder::format::mdsl::parse(&text).unwrap();
        let printed = bt_builder::format::mdsl::print(&t);
        let flat: String = printed
            .lines()
            .map(|l| l.trim())
            .collect::<Vec<_>>()
            .join("\n");
        assert!(flat.contains(&main), "{name}: {printed}");
        assert!(
            printed.contains("action [GoalCheck,") && printed.contains("retry [10]"),
            "{name}: {printed}"
        );
        assert!(!printed.contains("IF case"), "comments dropped: {printed}");
    }
}

#[test]
fn plan_refuses_unknown_actions_hallucinated_objects_no_dictionary_and_throwing_before_picking() {
    for (name, reply, why) in [
        ("unknown", UNKNOWN_ACTION, "Wipe"),
        ("object", HALLUCINATED_OBJECT, "mug"),
        ("nodict", NO_DICTIONARY, "no dictionary"),
        (
            "throw",
            THROW_BEFORE_PICK,
            "ThrowAway(cup, trash_can, trash_area)",
        ),
    ] {
        let (o, tree) = plan_with(name, reply, &[]);
        assert_eq!(o.status.code(), Some(1), "{name}: {}", out(&o));
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(stderr.contains("no usable tree"), "{name}: {stderr}");
        assert!(stderr.contains(why), "{name}: {stderr}");
        assert!(!tree.exists(), "{name}: nothing written");
    }
}

#[test]
fn keep_unverified_writes_the_tree_marked_with_its_findings() {
    let (o, tree) = plan_with("keep", THROW_BEFORE_PICK, &["--keep-unverified"]);
    assert_eq!(o.status.code(), Some(1), "{}", out(&o));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("UNVERIFIED"), "{stderr}");
    assert!(
        stderr.contains("error: ThrowAway(cup, trash_can, trash_area)"),
        "the findings on standard error: {stderr}"
    );
    let text = std::fs::read_to_string(&tree).unwrap();
    assert!(text.starts_with("/*\n * UNVERIFIED"), "{text}");
    assert!(
        text.contains("ThrowAway(cup, trash_can, trash_area)"),
        "{text}"
    );
    // The file is a tree the editor and `check` read; `check` still reports the error.
    let t = bt_builder::format::mdsl::parse(&text).unwrap();
    assert!(bt_builder::format::mdsl::print(&t).contains("action [ThrowAway, \"cup\""));
    let o = bt(&["check", tree.to_str().unwrap(), "--scene", "scenes/cafe"]);
    assert_eq!(o.status.code(), Some(1), "{}", out(&o));
    // A reply that does not compile has no tree to keep.
    let (o, tree) = plan_with("keep-none", NO_DICTIONARY, &["--keep-unverified"]);
    assert_eq!(o.status.code(), Some(1), "{}", out(&o));
    assert!(!tree.exists());
}

#[test]
fn plan_sends_the_sampling_settings_and_checks_them() {
    // The recording holds the request with the paper's defaults; plan sends the same.
    let (o, _) = plan_with(
        "sampling",
        PAPER_SHAPED,
        &["--temperature", "0.2", "--top-p", "0.5"],
    );
    assert_eq!(o.status.code(), Some(0), "{}", out(&o));
    for (bad, flag) in [
        ("--temperature=-1", "--temperature"),
        ("--top-p=0", "--top-p"),
        ("--top-p=1.5", "--top-p"),
    ] {
        let (o, _) = plan_with("bad-sampling", PAPER_SHAPED, &[bad]);
        assert_eq!(o.status.code(), Some(2), "{bad}: {}", out(&o));
        assert!(out(&o).contains(&format!("{flag} must be")), "{}", out(&o));
    }
}

/// The paper's sampling defaults reach the wire.
#[test]
fn plan_requests_carry_temperature_and_top_p_on_the_wire() {
    let scene = cafe();
    let mut c = bt_builder::planner::Conversation::new(
        PromptSet::builtin(),
        scene.environment,
        scene.actions,
        bt_builder::planner::Settings::default(),
    );
    let req = c.ask("x", None).unwrap();
    let body = bt_builder::model::request_json("m", &req, false);
    assert_eq!(body["temperature"], serde_json::json!(0.2));
    assert_eq!(body["top_p"], serde_json::json!(0.5));
    c.set_settings(bt_builder::planner::Settings {
        temperature: 0.7,
        top_p: 0.9,
        ..bt_builder::planner::Settings::default()
    });
    c.cancel();
    let req = c.ask("x", None).unwrap();
    let body = bt_builder::model::request_json("m", &req, false);
    assert_eq!(body["temperature"], serde_json::json!(0.7));
    assert_eq!(body["top_p"], serde_json::json!(0.9));
}
