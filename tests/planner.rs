//! The planner: prompts, reply parsing, the goal-check template, the conversation, visual answers, and
//! the `prompt` command.

use super::support::cli::{bt, out};
use bt_builder::format::mdsl;
use bt_builder::model::{ChatRequest, Message, Part, Role};
use bt_builder::planner::{
    build_plan_messages, compile, environment_text, node_definitions_text, parse_reply,
    parse_visual_answer, self_prompt_request, Conversation, ConversationData, PlanReply,
    PromptPart, PromptSet, Settings, TurnOutcome, ACKNOWLEDGEMENT, DEFAULT_RETRIES,
};
use bt_builder::scene::Scene;
use proptest::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn cafe() -> Scene {
    Scene::load_dir(root().join("scenes/cafe")).unwrap()
}

/// A fresh empty folder for one test.
fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("bt-planner-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A copy of the shipped prompts folder.
fn prompt_copy(name: &str) -> PathBuf {
    let d = temp_dir(name);
    for e in std::fs::read_dir(root().join("prompts")).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), d.join(e.file_name())).unwrap();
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

/// The cafe task's reply as the paper's model writes it: a fenced python block, MAIN_SEQUENCE in single
/// quotes over several lines, and no commas between the entries.
const PAPER_REPLY: &str = r#"Here is the behavior tree for the task.

```python
{
    "MAIN_SEQUENCE": '
        action [PickUp, "cup", "table", "table_area"]
        selector {
            sequence {
                condition [VisualCheck, "the cup contains liquid"]
                action [PourIntoBucket, "cup", "bucket", "bucket_area"]
                action [ThrowAway, "cup", "trash_can", "trash_area"]
            }
            action [ThrowAway, "cup", "trash_can", "trash_area"]
        }
    '
    "ULTIMATE_GOAL": "there are no cups on the table"
    "WHERE_TO_CHECK_GOAL": "table_area"
}
```
The robot repeats this until no cup is left."#;

const CAFE_MAIN: &str = r#"action [PickUp, "cup", "table", "table_area"]
selector {
    sequence {
        condition [VisualCheck, "the cup contains liquid"]
        action [PourIntoBucket, "cup", "bucket", "bucket_area"]
        action [ThrowAway, "cup", "trash_can", "trash_area"]
    }
    action [ThrowAway, "cup", "trash_can", "trash_area"]
}"#;

fn cafe_reply_struct(main: &str) -> PlanReply {
    PlanReply {
        main_sequence: main.to_string(),
        ultimate_goal: "there are no cups on the table".into(),
        where_to_check_goal: "table_area".into(),
    }
}

/// The shipped tree, printed canonically (its comment header dropped).
fn clear_cups() -> String {
    let text = std::fs::read_to_string(root().join("scenes/cafe/trees/clear_cups.mdsl")).unwrap();
    mdsl::print(&mdsl::parse(&text).unwrap())
}

// ---------------------------------------------------------------------------------------------------
// Prompts

#[test]
fn shipped_prompt_folder_loads_and_equals_the_builtin_set() {
    let dir = PromptSet::load_dir(root().join("prompts")).unwrap();
    let builtin = PromptSet::builtin();
    for p in PromptPart::ALL {
        assert_eq!(dir.file(p).turns, builtin.file(p).turns, "{p}");
        assert!(!builtin.file(p).turns.is_empty(), "{p} is empty");
        assert!(builtin.file(p).origin.contains("built in"), "{p}");
    }
    // Every shipped file parses on its own (builtin() would otherwise fall back to one plain turn).
    let mut files = BTreeMap::new();
    for p in PromptPart::ALL {
        let text = std::fs::read_to_string(root().join("prompts").join(p.file_name())).unwrap();
        files.insert(p.file_name().to_string(), text);
    }
    assert_eq!(
        PromptSet::from_files(&files)
            .unwrap()
            .file(PromptPart::Role)
            .turns,
        builtin.file(PromptPart::Role).turns
    );
    // The system part is a system turn; the self-prompt has a system part and ends with a user turn.
    assert_eq!(builtin.file(PromptPart::System).turns[0].role, Role::System);
    let sp = &builtin.file(PromptPart::SelfPrompt).turns;
    assert_eq!(sp[0].role, Role::System);
    assert_eq!(sp.last().unwrap().role, Role::User);
}

#[test]
fn plan_messages_have_the_pre_prompt_acknowledgements_and_the_query_last() {
    let scene = cafe();
    let m = build_plan_messages(
        &PromptSet::builtin(),
        &scene.environment,
        &scene.actions,
        "throw away all cups on the table",
        DEFAULT_RETRIES,
    )
    .unwrap();
    // system + 5 parts with their acknowledgement + query.
    assert_eq!(m.len(), 12, "{m:#?}");
    assert_eq!(m[0].role, Role::System);
    for i in 0..5 {
        assert_eq!(m[1 + 2 * i].role, Role::User);
        assert_eq!(m[2 + 2 * i].role, Role::Assistant);
        assert_eq!(m[2 + 2 * i].joined_text(), ACKNOWLEDGEMENT);
    }
    let last = m.last().unwrap();
    assert_eq!(last.role, Role::User);
    assert!(last
        .joined_text()
        .contains("\"throw away all cups on the table\""));
    // No placeholder is left anywhere.
    assert!(!all_text(&m).contains("{{"), "{}", all_text(&m));
}

#[test]
fn plan_messages_carry_the_definitions_and_the_environment_without_the_simulation() {
    let scene = cafe();
    let m = build_plan_messages(
        &PromptSet::builtin(),
        &scene.environment,
        &scene.actions,
        "throw away all cups on the table",
        DEFAULT_RETRIES,
    )
    .unwrap();
    let action_turn = m[7].joined_text();
    assert!(action_turn.contains("Robot action list:"), "{action_turn}");
    assert!(
        action_turn.contains(r#"action [PickUp, "@object", "@asset", "@location"]"#),
        "{action_turn}"
    );
    assert!(
        action_turn.contains(
            "Navigate the robot to @location, look at @object, and grasp it from @asset."
        ),
        "{action_turn}"
    );
    assert!(action_turn.contains(r#"condition [VisualCheck, "@true_situation"]"#));
    // GoalCheck moves the robot, so it is offered as an action (the verifier requires that).
    assert!(action_turn.contains(r#"action [GoalCheck, "@ultimate_goal", "@where_to_check_goal"]"#));
    let query = m.last().unwrap().joined_text();
    for present in [
        "\"environment\"",
        "semantic_map_locations",
        "table_area",
        "(on_something)cup",
        "trash_can",
        "location_asset_relations",
    ] {
        assert!(query.contains(present), "{present} missing:\n{query}");
    }
    for absent in [
        "simulation",
        "contains_liquid",
        "stained",
        "cup_1",
        "_note",
        "_doc",
        "instances",
    ] {
        assert!(!all_text(&m).contains(absent), "{absent} leaked:\n{query}");
    }
    // The output part shows the retry count in the template.
    let m3 = build_plan_messages(
        &PromptSet::builtin(),
        &scene.environment,
        &scene.actions,
        "x",
        3,
    )
    .unwrap();
    assert!(
        m3[5].joined_text().contains("retry [3] {"),
        "{}",
        m3[5].joined_text()
    );
    assert!(!m3[5].joined_text().contains("retry [10]"));
}

#[test]
fn the_environment_view_is_the_same_from_json_and_from_the_model() {
    let scene = cafe();
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("scenes/cafe/environment.json")).unwrap(),
    )
    .unwrap();
    let a = environment_text(&scene.environment);
    let b = environment_text(&json);
    assert_eq!(a, b);
    let v: serde_json::Value = serde_json::from_str(&a).unwrap();
    let keys: Vec<&String> = v["environment"].as_object().unwrap().keys().collect();
    assert_eq!(
        keys,
        [
            "semantic_map_locations",
            "objects_metadata",
            "assets_metadata",
            "asset_object_relations",
            "location_asset_relations"
        ]
    );
    assert_eq!(
        v["environment"]["semantic_map_locations"]["table_area"]["position"][0],
        0.2
    );
}

#[test]
fn node_definitions_list_every_node_with_its_arguments_in_order() {
    let text = node_definitions_text(&cafe().actions);
    let order: Vec<usize> = [
        "PickUp",
        "PourIntoBucket",
        "ThrowAway",
        "VisualCheck",
        "GoalCheck",
    ]
    .iter()
    .map(|n| {
        text.find(&format!("[{n}"))
            .unwrap_or_else(|| panic!("{n} missing: {text}"))
    })
    .collect();
    assert!(order.windows(2).all(|w| w[0] < w[1]), "{text}");
    assert!(text.starts_with("Actions:"), "{text}");
    assert!(text.contains("\nConditions:\n"), "{text}");
}

#[test]
fn an_instruction_is_inserted_as_written() {
    let scene = cafe();
    let m = build_plan_messages(
        &PromptSet::builtin(),
        &scene.environment,
        &scene.actions,
        "say {{environment}} and {{nothing}}",
        1,
    )
    .unwrap();
    assert!(m
        .last()
        .unwrap()
        .joined_text()
        .contains("\"say {{environment}} and {{nothing}}\""));
    let empty = build_plan_messages(
        &PromptSet::builtin(),
        &scene.environment,
        &scene.actions,
        "  ",
        1,
    );
    assert!(empty.unwrap_err().to_string().contains("empty"));
}

#[test]
fn changing_a_prompt_file_changes_what_is_sent() {
    let scene = cafe();
    let dir = prompt_copy("changed");
    let send = |dir: &Path| {
        let p = PromptSet::load_dir(dir).unwrap();
        build_plan_messages(
            &p,
            &scene.environment,
            &scene.actions,
            "clear the table",
            10,
        )
        .unwrap()
    };
    let before = send(&dir);
    assert_eq!(
        before,
        build_plan_messages(
            &PromptSet::builtin(),
            &scene.environment,
            &scene.actions,
            "clear the table",
            10
        )
        .unwrap()
    );
    std::fs::write(
        dir.join("role.txt"),
        "[user]\nYou are a careful cafe robot planner.\n[assistant]\nReady.\n",
    )
    .unwrap();
    let after = send(&dir);
    assert_ne!(before, after);
    assert_eq!(
        after[1].joined_text(),
        "You are a careful cafe robot planner."
    );
    assert_eq!(after[2].joined_text(), "Ready.");
    // A file without markers is one user turn, followed by the acknowledgement.
    std::fs::write(dir.join("example.txt"), "No examples today.\n").unwrap();
    let after = send(&dir);
    assert_eq!(after[9].role, Role::User);
    assert_eq!(after[9].joined_text(), "No examples today.");
    assert_eq!(after[10].joined_text(), ACKNOWLEDGEMENT);
    // An empty part sends nothing.
    std::fs::write(dir.join("example.txt"), "").unwrap();
    assert_eq!(send(&dir).len(), 10);
}

#[test]
fn scenario_overrides_replace_single_parts() {
    let scene = cafe();
    let base = PromptSet::builtin();
    let mut files = BTreeMap::new();
    files.insert(
        "action.txt".to_string(),
        "Only these nodes:\n{{node_definitions}}\n".to_string(),
    );
    let over = base.with_overrides(&files).unwrap();
    let m = build_plan_messages(&over, &scene.environment, &scene.actions, "x", 10).unwrap();
    assert!(
        m[7].joined_text()
            .starts_with("Only these nodes:\nActions:\n"),
        "{}",
        m[7].joined_text()
    );
    assert_eq!(
        m[1],
        build_plan_messages(&base, &scene.environment, &scene.actions, "x", 10).unwrap()[1]
    );
    // The same from a scene folder's prompts/ (the name without .txt works too in a map).
    let sdir = temp_dir("scene-override");
    for f in ["environment.json", "actions.json5"] {
        std::fs::copy(root().join("scenes/cafe").join(f), sdir.join(f)).unwrap();
    }
    std::fs::create_dir_all(sdir.join("prompts")).unwrap();
    std::fs::write(
        sdir.join("prompts/environment.txt"),
        "[user]\nThe cafe has three areas.\n",
    )
    .unwrap();
    let p = bt_builder::planner::load_prompts(Some(&root().join("prompts")), Some(&sdir)).unwrap();
    let m = build_plan_messages(&p, &scene.environment, &scene.actions, "x", 10).unwrap();
    assert_eq!(m[3].joined_text(), "The cafe has three areas.");
    assert!(p
        .file(PromptPart::Environment)
        .origin
        .ends_with("environment.txt"));
    // No prompts/ folder in the scene: nothing changes.
    let plain = base.with_overrides_from(sdir.join("nothing-here")).unwrap();
    assert_eq!(plain, base);
    // A misspelt part is an error, not silently ignored.
    let mut bad = BTreeMap::new();
    bad.insert("actoin.txt".to_string(), "x".to_string());
    let e = base.with_overrides(&bad).unwrap_err();
    assert!(
        e.to_string().contains("'actoin.txt' is not a prompt part"),
        "{e}"
    );
}

#[test]
fn unknown_placeholders_and_missing_parts_are_errors_naming_file_and_line() {
    let dir = prompt_copy("unknown");
    std::fs::write(
        dir.join("output.txt"),
        "[user]\nThe format.\nRetry {{retries}} times, {{ retires }} or not.\n[assistant]\nOk.\n",
    )
    .unwrap();
    let e = PromptSet::load_dir(&dir).unwrap_err();
    assert!(e.file.ends_with("output.txt"), "{e}");
    assert_eq!(e.line, 3, "{e}");
    assert!(
        e.to_string()
            .contains("output.txt:3: unknown placeholder {{retires}}"),
        "{e}"
    );
    // A placeholder of another part is unknown here too.
    std::fs::copy(root().join("prompts/output.txt"), dir.join("output.txt")).unwrap();
    std::fs::write(dir.join("role.txt"), "Hello.\n\nAsk {{question}}\n").unwrap();
    let e = PromptSet::load_dir(&dir).unwrap_err();
    assert!(
        e.to_string()
            .contains("role.txt:3: unknown placeholder {{question}}"),
        "{e}"
    );
    // The query must carry the instruction.
    std::fs::copy(root().join("prompts/role.txt"), dir.join("role.txt")).unwrap();
    std::fs::write(dir.join("query.txt"), "[user]\n{{environment}}\n").unwrap();
    let e = PromptSet::load_dir(&dir).unwrap_err();
    assert!(
        e.to_string()
            .contains("query.txt: query.txt must contain {{instruction}}"),
        "{e}"
    );
    // An empty turn.
    std::fs::write(
        dir.join("query.txt"),
        "[user]\n{{instruction}}\n[assistant]\n\n",
    )
    .unwrap();
    let e = PromptSet::load_dir(&dir).unwrap_err();
    assert!(
        e.to_string()
            .contains("query.txt:3: the [assistant] turn is empty"),
        "{e}"
    );
    // A missing file.
    std::fs::remove_file(dir.join("query.txt")).unwrap();
    let e = PromptSet::load_dir(&dir).unwrap_err();
    assert!(e.to_string().contains("query.txt: cannot read"), "{e}");
    // from_files needs every part.
    let mut files = BTreeMap::new();
    files.insert("role".to_string(), "x".to_string());
    let e = PromptSet::from_files(&files).unwrap_err();
    assert!(e.to_string().contains("missing"), "{e}");
}

#[test]
fn the_self_prompt_asks_about_the_statement_with_the_image_at_temperature_zero() {
    let png = [0x89u8, b'P', b'N', b'G', 1, 2, 3];
    let req: ChatRequest =
        self_prompt_request(&PromptSet::builtin(), "the cup contains liquid", &png);
    assert_eq!(req.temperature, Some(0.0));
    assert_eq!(req.messages[0].role, Role::System);
    let last = req.messages.last().unwrap();
    assert_eq!(last.role, Role::User);
    assert!(last.joined_text().contains("\"the cup contains liquid\""));
    assert!(last.joined_text().contains("\"answer\""));
    assert_eq!(last.parts.last(), Some(&Part::png(&png)));
    assert!(!all_text(&req.messages).contains("{{"));
}

// ---------------------------------------------------------------------------------------------------
// Reply parsing

fn ok(text: &str) -> PlanReply {
    parse_reply(text).unwrap_or_else(|e| panic!("{e} ({}:{})\n{text}", e.line, e.col))
}

#[test]
fn the_papers_reply_with_single_quotes_and_missing_commas_is_read() {
    let r = ok(PAPER_REPLY);
    assert_eq!(r.ultimate_goal, "there are no cups on the table");
    assert_eq!(r.where_to_check_goal, "table_area");
    assert!(r
        .main_sequence
        .contains(r#"action [PickUp, "cup", "table", "table_area"]"#));
    assert!(r.main_sequence.contains("selector {"));
}

#[test]
fn json_fences_bare_braces_and_python_forms_are_read() {
    let json = "```json\n{\n  \"MAIN_SEQUENCE\": \"action [PickUp, \\\"cup\\\", \\\"table\\\", \\\"table_area\\\"]\\naction [ThrowAway, \\\"cup\\\", \\\"trash_can\\\", \\\"trash_area\\\"]\",\n  \"ULTIMATE_GOAL\": \"no cups on the table\",\n  \"WHERE_TO_CHECK_GOAL\": \"table_area\"\n}\n```";
    let r = ok(json);
    assert_eq!(
        r.main_sequence,
        "action [PickUp, \"cup\", \"table\", \"table_area\"]\naction [ThrowAway, \"cup\", \"trash_can\", \"trash_area\"]"
    );
    // Bare braces in prose, lower-case keys, trailing commas, comments of both kinds.
    let bare = r#"Sure! {
        # the steps
        'main_sequence': '''
action [PickUp, "cup", "table", "table_area"]  // grab it
''',  // one cup per round
        'ultimate_goal': 'there are no cups on the table',
        'where_to_check_goal': 'table_area',
    } Let me know if you want changes."#;
    let r = ok(bare);
    assert_eq!(
        r.main_sequence.trim(),
        r#"action [PickUp, "cup", "table", "table_area"]  // grab it"#
    );
    assert_eq!(r.where_to_check_goal, "table_area");
    // Triple double quotes, bare keys, mixed case, an apostrophe inside single quotes.
    let py = "```\n{MAIN_SEQUENCE: \"\"\"\naction [ThrowAway, \"cup\", \"trash_can\", \"trash_area\"]\n\"\"\", Ultimate_Goal: 'the table's top is empty', \"Where To Check Goal\": \"table_area\"}\n```";
    let r = ok(py);
    assert_eq!(r.ultimate_goal, "the table's top is empty");
    assert_eq!(r.where_to_check_goal, "table_area");
    // MDSL written without quotes, a list of lines, a nested dictionary, strings joined with +.
    let unquoted = "{\n\"MAIN_SEQUENCE\": sequence {\n    action [PickUp, \"cup\", \"table\", \"table_area\"]\n}\n\"ULTIMATE_GOAL\": \"g\", \"WHERE_TO_CHECK_GOAL\": \"table_area\"}";
    let r = ok(unquoted);
    assert!(
        r.main_sequence.starts_with("sequence {") && r.main_sequence.ends_with('}'),
        "{}",
        r.main_sequence
    );
    let lines = r#"{"plan": {"MAIN_SEQUENCE": ["action [A]", "action [B]"], "ULTIMATE_GOAL": "g" + " h", "WHERE_TO_CHECK_GOAL": "w"}}"#;
    let r = ok(lines);
    assert_eq!(r.main_sequence, "action [A]\naction [B]");
    assert_eq!(r.ultimate_goal, "g h");
    // Unquoted MDSL followed by a bare key without a comma.
    let r = ok(
        "{MAIN_SEQUENCE: action [A]\n    action [B]\nULTIMATE_GOAL: 'g'\nWHERE_TO_CHECK_GOAL: 'w'}",
    );
    assert_eq!(r.main_sequence, "action [A]\n    action [B]");
    assert_eq!(r.ultimate_goal, "g");
    // No dictionary at all: the keys as Python assignments.
    let assigned = "```python\nMAIN_SEQUENCE = \'\'\'\nsequence {\n    action [A]\n}\n\'\'\'\nULTIMATE_GOAL = \"g\"\n**WHERE_TO_CHECK_GOAL**: \"w\"\n```";
    let r = ok(assigned);
    assert_eq!(r.main_sequence.trim(), "sequence {\n    action [A]\n}");
    assert_eq!(
        (r.ultimate_goal.as_str(), r.where_to_check_goal.as_str()),
        ("g", "w")
    );
    // An unclosed fence (the reply was cut after the dictionary).
    let cut = "```python\n{\"MAIN_SEQUENCE\": 'action [A]', \"ULTIMATE_GOAL\": \"g\", \"WHERE_TO_CHECK_GOAL\": \"w\"}\n";
    assert_eq!(ok(cut).main_sequence, "action [A]");
    // A first fence with MDSL only, the dictionary in the second.
    let two = "```mdsl\nsequence { action [A] }\n```\nand\n```python\n{'MAIN_SEQUENCE': 'action [A]', 'ULTIMATE_GOAL': 'g', 'WHERE_TO_CHECK_GOAL': 'w'}\n```";
    assert_eq!(ok(two).where_to_check_goal, "w");
    // Escapes.
    let esc = r#"{"MAIN_SEQUENCE": "action [A, \"caf\u00e9\"]\tx", "ULTIMATE_GOAL": "a\\b", "WHERE_TO_CHECK_GOAL": "w"}"#;
    let r = ok(esc);
    assert_eq!(r.main_sequence, "action [A, \"café\"]\tx");
    assert_eq!(r.ultimate_goal, "a\\b");
}

#[test]
fn broken_replies_say_what_is_wrong_and_where() {
    let e = parse_reply("I cannot help with that.").unwrap_err();
    assert!(e.message.contains("no dictionary"), "{e}");
    assert_eq!((e.line, e.col), (0, 0));

    let e = parse_reply("Plan:\n{\"MAIN_SEQUENCE\": 'action [A]',\n \"ULTIMATE_GOAL\": \"g\"}")
        .unwrap_err();
    assert_eq!(e.to_string(), "no WHERE_TO_CHECK_GOAL in the reply (the dictionary at 2:1 has MAIN_SEQUENCE and ULTIMATE_GOAL)");
    assert_eq!((e.line, e.col), (2, 1));

    // An unterminated string: its start is reported.
    let text =
        "```python\n{\n    \"ULTIMATE_GOAL\": \"g\",\n    \"MAIN_SEQUENCE\": 'action [A]\n}\n```";
    let e = parse_reply(text).unwrap_err();
    assert_eq!(e.to_string(), "unterminated string starting at 4:22");
    assert_eq!((e.line, e.col), (4, 22));

    let e = parse_reply(
        "{\"MAIN_SEQUENCE\" 'x', \"ULTIMATE_GOAL\": 'g', \"WHERE_TO_CHECK_GOAL\": 'w'}",
    )
    .unwrap_err();
    assert!(
        e.to_string().starts_with(
            "expected ':' after the key \"MAIN_SEQUENCE\" (at 1:2), found ''' at 1:18"
        ),
        "{e}"
    );
    assert_eq!((e.line, e.col), (1, 18));

    let e = parse_reply(
        "{\"MAIN_SEQUENCE\": 42, \"ULTIMATE_GOAL\": 'g', \"WHERE_TO_CHECK_GOAL\": 'w'}",
    )
    .unwrap_err();
    assert!(
        e.to_string()
            .contains("MAIN_SEQUENCE (at 1:2) must be MDSL text in a string, found a number"),
        "{e}"
    );

    let e = parse_reply(
        "{\"MAIN_SEQUENCE\": 'action [A]', \"ULTIMATE_GOAL\": '  ', \"WHERE_TO_CHECK_GOAL\": 'w'}",
    )
    .unwrap_err();
    assert!(e.to_string().contains("ULTIMATE_GOAL is empty"), "{e}");

    let e = parse_reply("{\"MAIN_SEQUENCE\": 'action [A]',\n\"ULTIMATE_GOAL\": 'g'").unwrap_err();
    assert!(
        e.to_string()
            .contains("the dictionary opened at 1:1 is not closed"),
        "{e}"
    );

    let e = parse_reply(
        "{\"MAIN_SEQUENCE\": 'action [A]', \"ULTIMATE_GOAL\": goal, \"WHERE_TO_CHECK_GOAL\": 'w'}",
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("unexpected word 'goal' at 1:50"),
        "{e}"
    );

    let e = parse_reply("{\"answer\": \"yes\"}").unwrap_err();
    assert!(
        e.to_string().contains("no MAIN_SEQUENCE in the reply"),
        "{e}"
    );
}

#[test]
fn reply_parsing_never_panics_on_odd_input() {
    let deep = "{".repeat(10_000);
    for text in [
        "",
        "{",
        "}",
        "{{{{",
        "```",
        "``````",
        "```python",
        "{'a",
        "{\"a\": \"\\u12",
        "{\"a\": \"\\ud800\"}",
        "{\"MAIN_SEQUENCE\": sequence {",
        "{'MAIN_SEQUENCE': [",
        "{é: ü}",
        "\u{feff}{",
        &deep,
        "{'MAIN_SEQUENCE': r'\\', 'ULTIMATE_GOAL': 'g', 'WHERE_TO_CHECK_GOAL': 'w'}",
    ] {
        let _ = parse_reply(text);
        let _ = parse_visual_answer(text);
    }
    // Truncations of a real reply at every character.
    for (i, _) in PAPER_REPLY.char_indices() {
        let _ = parse_reply(&PAPER_REPLY[..i]);
    }
}

/// A Python double-quoted literal of `s`.
fn py_string(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '\\' => out.push_str("\\\\"),
            '"' => out.push_str("\\\""),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn odd_text_never_panics(s in "[{}\\[\\]()'\"`,:#/*\\\\ \n\ta-zA-Z_0-9é+-]{0,300}") {
        let _ = parse_reply(&s);
        let _ = parse_visual_answer(&s);
        let reply = PlanReply {
            main_sequence: s.clone(),
            ultimate_goal: s.clone(),
            where_to_check_goal: "w".into(),
        };
        let _ = compile(&reply, 10);
        let mut files = BTreeMap::new();
        files.insert("example.txt".to_string(), s.clone());
        let _ = PromptSet::builtin().with_overrides(&files);
    }

    #[test]
    fn encoded_replies_read_back_exactly(
        goal in "[ -~é\n\t]{0,40}",
        place in "[a-z_]{1,12}",
        n in 1usize..5,
    ) {
        prop_assume!(!goal.trim().is_empty());
        let main = (0..n)
            .map(|i| format!("action [A{i}, \"x\"]"))
            .collect::<Vec<_>>()
            .join("\n");
        let v = serde_json::json!({
            "MAIN_SEQUENCE": main, "ULTIMATE_GOAL": goal, "WHERE_TO_CHECK_GOAL": place
        });
        let forms = [
            format!("```json\n{}\n```", serde_json::to_string_pretty(&v).unwrap()),
            format!("Plan: {v} -- done"),
            format!(
                "```python\n{{\n    'MAIN_SEQUENCE': \'\'\'\n{main}\n\'\'\'\n    'ULTIMATE_GOAL': {}\n    'WHERE_TO_CHECK_GOAL': '{place}',\n}}\n```",
                py_string(&goal)
            ),
        ];
        for text in forms {
            let r = parse_reply(&text).map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
            prop_assert_eq!(r.main_sequence.trim(), main.as_str());
            prop_assert_eq!(r.ultimate_goal.as_str(), goal.trim());
            prop_assert_eq!(r.where_to_check_goal.as_str(), place.as_str());
            let tree = compile(&r, 10).map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
            prop_assert_eq!(tree.len(), 7 + n);
        }
    }
}

// ---------------------------------------------------------------------------------------------------
// Compiling

#[test]
fn compiling_the_cafe_reply_gives_exactly_the_shipped_tree() {
    let tree = compile(&ok(PAPER_REPLY), DEFAULT_RETRIES).unwrap();
    assert_eq!(mdsl::print(&tree), clear_cups());
    // The same main sequence in other shapes compiles to the same tree.
    for main in [
        CAFE_MAIN.to_string(),
        format!("sequence {{\n{CAFE_MAIN}\n}}"),
        format!("root {{\n    sequence {{\n{CAFE_MAIN}\n    }}\n}}"),
        format!("```mdsl\n{CAFE_MAIN}\n```"),
        CAFE_MAIN.replace("\"cup\"", "'cup'") + "  // done with this cup",
        clear_cups(),
    ] {
        let t = compile(&cafe_reply_struct(&main), 10).unwrap();
        assert_eq!(mdsl::print(&t), clear_cups(), "from:\n{main}");
    }
}

#[test]
fn the_compiled_tree_has_the_retry_count_and_positions_of_its_text() {
    let tree = compile(&cafe_reply_struct(CAFE_MAIN), 3).unwrap();
    let text = mdsl::print(&tree);
    assert!(text.contains("        retry [3] {\n"), "{text}");
    // Spans refer to the printed text: the first GoalCheck is on line 3.
    let first_leaf = tree
        .all_preorder()
        .into_iter()
        .find(|&id| tree.node(id).kind.call().is_some())
        .unwrap();
    let span = tree.node(first_leaf).span.unwrap();
    assert_eq!((span.line, span.col), (3, 9));
    // Goal text with quotes is written so that it reads back.
    let mut r = cafe_reply_struct(CAFE_MAIN);
    r.ultimate_goal = "the sign says \"closed\" /* now */".into();
    let t = compile(&r, 10).unwrap();
    assert!(
        mdsl::print(&t)
            .contains("[GoalCheck, \"the sign says 'closed' / * now * /\", \"table_area\"]"),
        "{}",
        mdsl::print(&t)
    );
    // A backslash before a star would make a comment marker once backslashes are replaced.
    r.ultimate_goal = "\\*".into();
    let t = compile(&r, 10).unwrap();
    assert!(
        mdsl::print(&t).contains("[GoalCheck, \"/ *\", \"table_area\"]"),
        "{}",
        mdsl::print(&t)
    );
}

#[test]
fn compile_errors_are_placed_in_the_main_sequence() {
    let bad = "action [PickUp, \"cup\", \"table\", \"table_area\"]\nsequense {\n    action [A]\n}";
    let e = compile(&cafe_reply_struct(bad), 10).unwrap_err();
    assert_eq!((e.line, e.col), (2, 1), "{e}");
    assert!(
        e.to_string()
            .starts_with("MAIN_SEQUENCE line 2, column 1: "),
        "{e}"
    );

    let e = compile(&cafe_reply_struct("   // nothing\n"), 10).unwrap_err();
    assert_eq!(e.to_string(), "MAIN_SEQUENCE: it is empty");

    let e = compile(&cafe_reply_struct("selector {\n    action [A]\n"), 10).unwrap_err();
    assert!(e.line >= 1 && e.line <= 2, "{e}");
    assert!(e.to_string().starts_with("MAIN_SEQUENCE line "), "{e}");

    let e = compile(&cafe_reply_struct("action [A, cup]"), 10).unwrap_err();
    assert_eq!(e.line, 1, "{e}");

    let e = compile(&cafe_reply_struct("root [Sub] {\n action [A]\n}"), 10).unwrap_err();
    assert!(e.to_string().contains("unnamed root"), "{e}");

    let mut r = cafe_reply_struct(CAFE_MAIN);
    r.where_to_check_goal = " ".into();
    assert_eq!(
        compile(&r, 10).unwrap_err().to_string(),
        "MAIN_SEQUENCE: WHERE_TO_CHECK_GOAL is empty"
    );
}

// ---------------------------------------------------------------------------------------------------
// The conversation

fn conversation(settings: Settings) -> Conversation {
    let s = cafe();
    Conversation::new(PromptSet::builtin(), s.environment, s.actions, settings)
}

const UNPARSABLE: &str = "Sorry, here it is: {\"MAIN_SEQUENCE\": 'action [PickUp, \"cup\"";
/// Parses and compiles, but the verifier finds an error (throwing away a cup never picked up, and an
/// unknown node).
const UNVERIFIABLE: &str = "{'MAIN_SEQUENCE': 'action [ThrowAway, \"cup\", \"trash_can\", \"trash_area\"]\naction [Fly, \"moon\"]', 'ULTIMATE_GOAL': 'g', 'WHERE_TO_CHECK_GOAL': 'table_area'}";

#[test]
fn the_first_turn_is_the_pre_prompt_and_a_good_reply_is_accepted() {
    let mut c = conversation(Settings::default());
    let req = c.ask("throw away all cups on the table", None).unwrap();
    assert_eq!(req.messages.len(), 12);
    // The paper's sampling: temperature 0.2, top_p 0.5.
    assert_eq!(req.temperature, Some(0.2));
    assert_eq!(req.top_p, Some(0.5));
    assert!(c.is_pending());
    match c.receive(PAPER_REPLY) {
        TurnOutcome::Accepted {
            version_index,
            tree,
            mdsl: text,
            warnings,
        } => {
            assert_eq!(version_index, 0);
            assert_eq!(text, clear_cups());
            assert_eq!(mdsl::print(&tree), text);
            assert!(warnings
                .iter()
                .all(|w| w.severity == bt_builder::scene::Severity::Warning));
        }
        other => panic!("{other:?}"),
    }
    assert!(!c.is_pending());
    assert_eq!(c.versions().len(), 1);
    assert_eq!(
        c.versions()[0].instruction,
        "throw away all cups on the table"
    );
    assert_eq!(c.versions()[0].reply, PAPER_REPLY);
    assert_eq!(c.messages().len(), 13);
    assert_eq!(c.messages()[12].role, Role::Assistant);
    assert_eq!(c.current(), Some(0));
}

#[test]
fn rejected_replies_leave_the_versions_alone() {
    let mut c = conversation(Settings::default());
    c.ask("throw away all cups", None).unwrap();
    assert!(matches!(
        c.receive(PAPER_REPLY),
        TurnOutcome::Accepted { .. }
    ));
    let versions = c.versions().to_vec();
    c.ask("do it differently", None).unwrap();
    match c.receive(UNPARSABLE) {
        TurnOutcome::Rejected {
            reason,
            feedback,
            unverified,
        } => {
            assert!(
                reason.contains("unterminated string starting at 1:38"),
                "{reason}"
            );
            assert!(feedback.is_none(), "no consent, no automatic feedback");
            assert!(unverified.is_none(), "nothing compiled, nothing to keep");
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(c.versions(), versions.as_slice());
    assert_eq!(c.current(), Some(0));
    c.ask("try again", None).unwrap();
    match c.receive(UNVERIFIABLE) {
        TurnOutcome::Rejected {
            reason,
            feedback: None,
            unverified,
        } => {
            assert!(
                reason.contains("ThrowAway(cup, trash_can, trash_area)"),
                "{reason}"
            );
            assert!(reason.contains("Fly"), "{reason}");
            assert!(reason.starts_with("the tree has 2 errors:"), "{reason}");
            // The tree compiled: it is kept with its findings, for the user to load anyway.
            let u = unverified.expect("the compiled tree is kept");
            assert!(u.mdsl.contains("action [Fly, \"moon\"]"), "{}", u.mdsl);
            assert_eq!(u.instruction, "try again");
            assert_eq!(u.reply, UNVERIFIABLE);
            assert!(u.findings.len() >= 2, "{:?}", u.findings);
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(c.versions(), versions.as_slice());
    // A compile error is reported relative to MAIN_SEQUENCE.
    c.ask("again", None).unwrap();
    let r = "{'MAIN_SEQUENCE': 'sequense {}', 'ULTIMATE_GOAL': 'g', 'WHERE_TO_CHECK_GOAL': 'w'}";
    match c.receive(r) {
        TurnOutcome::Rejected { reason, .. } => {
            assert!(
                reason.starts_with("the reply does not compile: MAIN_SEQUENCE line 1, column 1"),
                "{reason}"
            )
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(c.versions().len(), 1);
}

#[test]
fn automatic_feedback_is_bounded_and_quotes_the_problem() {
    let mut c = conversation(Settings {
        auto_feedback: true,
        feedback_rounds: 2,
        ..Settings::default()
    });
    c.ask("throw away all cups", None).unwrap();
    let mut rounds = 0;
    loop {
        match c.receive(UNVERIFIABLE) {
            TurnOutcome::Rejected {
                feedback: Some(req),
                reason,
                ..
            } => {
                rounds += 1;
                let last = req.messages.last().unwrap();
                assert_eq!(last.role, Role::User);
                assert!(
                    last.joined_text().contains(&reason),
                    "{}",
                    last.joined_text()
                );
                assert!(last.joined_text().contains("same format"));
                assert_eq!(req.messages, c.messages());
            }
            TurnOutcome::Rejected { feedback: None, .. } => break,
            other => panic!("{other:?}"),
        }
        assert!(rounds <= 2, "more rounds than allowed");
    }
    assert_eq!(rounds, 2);
    assert!(c.versions().is_empty());
    // A new user turn has its own rounds; a good reply after feedback is accepted.
    c.ask("please fix it", None).unwrap();
    assert!(matches!(
        c.receive(UNPARSABLE),
        TurnOutcome::Rejected {
            feedback: Some(_),
            ..
        }
    ));
    match c.receive(PAPER_REPLY) {
        TurnOutcome::Accepted {
            version_index: 0, ..
        } => {}
        other => panic!("{other:?}"),
    }
    assert_eq!(c.versions()[0].instruction, "please fix it");
    // No rounds at all.
    let mut c = conversation(Settings {
        auto_feedback: true,
        feedback_rounds: 0,
        ..Settings::default()
    });
    c.ask("x", None).unwrap();
    assert!(matches!(
        c.receive(UNPARSABLE),
        TurnOutcome::Rejected { feedback: None, .. }
    ));
}

#[test]
fn refinements_send_the_users_text_and_an_edited_tree() {
    let mut c = conversation(Settings::default());
    // On the first turn the current tree is not sent.
    let first = c
        .ask("throw away all cups", Some("root { action [Other] }"))
        .unwrap();
    assert!(!all_text(&first.messages).contains("Other"));
    c.receive(PAPER_REPLY);
    // The same tree, formatted differently: only the user's text goes out.
    let same = clear_cups().replace("    ", "  ");
    let req = c
        .ask("also wipe the table afterwards", Some(&same))
        .unwrap();
    assert_eq!(req.messages.len(), 14);
    assert_eq!(
        req.messages[13],
        Message::text(Role::User, "also wipe the table afterwards")
    );
    // The user edited the tree: it goes out with the request, and the model edits that.
    let edited = clear_cups().replace("the cup contains liquid", "there is liquid in the cup");
    let req = c
        .ask("also wipe the table afterwards", Some(&edited))
        .unwrap();
    assert_eq!(req.messages.len(), 14, "the unanswered turn was replaced");
    let last = req.messages.last().unwrap().joined_text();
    assert!(last.contains("there is liquid in the cup"), "{last}");
    assert!(last.contains(edited.trim_end()), "{last}");
    assert!(last.ends_with("also wipe the table afterwards"), "{last}");
    // The model answers with the whole compiled tree it was shown: it still compiles to one template.
    let echo = format!(
        "```python\n{{'MAIN_SEQUENCE': '''\n{edited}''', 'ULTIMATE_GOAL': 'there are no cups on the table', 'WHERE_TO_CHECK_GOAL': 'table_area'}}\n```"
    );
    match c.receive(&echo) {
        TurnOutcome::Accepted {
            version_index: 1,
            mdsl: text,
            ..
        } => assert_eq!(text, mdsl::print(&mdsl::parse(&edited).unwrap())),
        other => panic!("{other:?}"),
    }
    // Cancelling takes the unanswered turn back.
    let n = c.messages().len();
    c.ask("something else", None).unwrap();
    assert_eq!(c.messages().len(), n + 1);
    assert!(c.cancel());
    assert_eq!(c.messages().len(), n);
    assert!(!c.cancel());
}

#[test]
fn restoring_a_version_and_asking_again_sends_that_tree() {
    let mut c = conversation(Settings::default());
    c.ask("throw away all cups", None).unwrap();
    c.receive(PAPER_REPLY);
    c.ask("skip the liquid check", None).unwrap();
    let simpler = "{'MAIN_SEQUENCE': 'action [PickUp, \"cup\", \"table\", \"table_area\"]\naction [ThrowAway, \"cup\", \"trash_can\", \"trash_area\"]', 'ULTIMATE_GOAL': 'there are no cups on the table', 'WHERE_TO_CHECK_GOAL': 'table_area'}";
    assert!(matches!(
        c.receive(simpler),
        TurnOutcome::Accepted {
            version_index: 1,
            ..
        }
    ));
    assert_eq!(c.versions().len(), 2);
    assert!(c.restore(7).is_none());
    assert_eq!(c.current(), Some(1));
    let v0 = c.restore(0).unwrap().clone();
    assert_eq!(v0.mdsl, clear_cups());
    assert_eq!(c.current(), Some(0));
    let req = c
        .ask("use this one, but retry fewer times", Some(&v0.mdsl))
        .unwrap();
    assert!(req
        .messages
        .last()
        .unwrap()
        .joined_text()
        .contains("the cup contains liquid"));
    // Nothing else changed.
    assert_eq!(c.versions().len(), 2);
}

#[test]
fn the_conversation_survives_a_session_file() {
    let mut c = conversation(Settings {
        retries: 4,
        ..Settings::default()
    });
    c.ask("throw away all cups", None).unwrap();
    c.receive(PAPER_REPLY);
    let json = serde_json::to_string(c.data()).unwrap();
    assert!(!json.to_ascii_lowercase().contains("api_key"));
    let data: ConversationData = serde_json::from_str(&json).unwrap();
    assert_eq!(&data, c.data());
    let s = cafe();
    let mut again = Conversation::resume(PromptSet::builtin(), s.environment, s.actions, data);
    assert_eq!(again.versions(), c.versions());
    assert!(again.versions()[0].mdsl.contains("retry [4]"));
    assert_eq!(again.settings().retries, 4);
    let req = again.ask("and then wipe the table", None).unwrap();
    assert_eq!(req.messages.len(), 14);
    // Old or partial session data still loads.
    let partial: ConversationData = serde_json::from_str("{\"versions\": []}").unwrap();
    assert_eq!(partial.settings, Settings::default());
    assert_eq!(
        Settings::default(),
        Settings {
            retries: 10,
            feedback_rounds: 2,
            auto_feedback: false,
            temperature: 0.2,
            top_p: 0.5,
        }
    );
    // clear() starts over with the pre-prompt.
    again.clear();
    assert!(again.versions().is_empty());
    assert_eq!(again.ask("new task", None).unwrap().messages.len(), 12);
}

// ---------------------------------------------------------------------------------------------------
// Visual answers

#[test]
fn visual_answers_are_read_in_their_usual_forms() {
    let cases: [(&str, bool, &str); 12] = [
        ("Yes.", true, ""),
        (
            "yes - the cup has coffee in it",
            true,
            "the cup has coffee in it",
        ),
        ("No, the cup is empty.", false, "the cup is empty."),
        (
            "**No**. Nothing is on the table.",
            false,
            "Nothing is on the table.",
        ),
        ("Answer: yes", true, ""),
        (
            "{\"answer\": \"yes\", \"reason\": \"brown liquid is visible\"}",
            true,
            "brown liquid is visible",
        ),
        (
            "```json\n{\"answer\": \"No\", \"reason\": \"the cup is dry\"}\n```",
            false,
            "the cup is dry",
        ),
        ("{'answer': False, 'reason': 'empty'}", false, "empty"),
        (
            "{\"result\": true, \"explanation\": \"a cup\"}",
            true,
            "a cup",
        ),
        (
            "Here is my judgement: {\"answer\": \"no\", \"reason\": \"none left\"}",
            false,
            "none left",
        ),
        ("TRUE", true, ""),
        ("n", false, ""),
    ];
    for (text, yes, reason) in cases {
        let a = parse_visual_answer(text).unwrap_or_else(|e| panic!("{text}: {e}"));
        assert_eq!(a.yes, yes, "{text}");
        assert_eq!(a.reason, reason, "{text}");
    }
    for bad in [
        "",
        "Maybe.",
        "I think the cup might be full",
        "{\"answer\": \"perhaps\"}",
        "Nothing to see",
        "Yesterday it was.",
    ] {
        let e = parse_visual_answer(bad).unwrap_err();
        assert!(!e.is_empty(), "{bad}");
    }
    assert!(parse_visual_answer("Maybe.")
        .unwrap_err()
        .contains("\"Maybe.\""));
}

// ---------------------------------------------------------------------------------------------------
// The `prompt` command

#[test]
fn prompt_prints_the_messages_as_text() {
    let o = bt(&[
        "prompt",
        "--scene",
        "scenes/cafe",
        "--instruction",
        "throw away all cups on the table",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", out(&o));
    let s = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(s.starts_with("=== system ===\n"), "{s}");
    assert_eq!(s.matches("=== assistant ===\n").count(), 5, "{s}");
    assert_eq!(s.matches("=== user ===\n").count(), 6, "{s}");
    assert!(s.contains("\"throw away all cups on the table\""));
    assert!(s.contains("action [PickUp, \"@object\", \"@asset\", \"@location\"]"));
    assert!(!s.contains("contains_liquid"));
    let expected = build_plan_messages(
        &PromptSet::builtin(),
        &cafe().environment,
        &cafe().actions,
        "throw away all cups on the table",
        10,
    )
    .unwrap();
    assert_eq!(s, bt_builder::planner::messages_text(&expected));
}

#[test]
fn prompt_json_is_the_openai_messages_array() {
    let o = bt(&[
        "prompt",
        "--scene",
        "scenes/cafe",
        "--instruction",
        "clear the table",
        "--json",
        "--retries",
        "5",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", out(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let a = v.as_array().unwrap();
    assert_eq!(a.len(), 12);
    assert_eq!(a[0]["role"], "system");
    assert_eq!(a[2]["role"], "assistant");
    assert_eq!(a[2]["content"], ACKNOWLEDGEMENT);
    assert_eq!(a[11]["role"], "user");
    assert!(a[11]["content"]
        .as_str()
        .unwrap()
        .contains("\"clear the table\""));
    assert!(a[5]["content"].as_str().unwrap().contains("retry [5]"));
    for m in a {
        assert_eq!(m.as_object().unwrap().len(), 2, "{m}");
    }
}

#[test]
fn prompt_reads_the_prompt_folder_the_environment_names_and_fails_with_two() {
    let dir = prompt_copy("cli");
    std::fs::write(
        dir.join("system.txt"),
        "[system]\nYou are a test planner.\n",
    )
    .unwrap();
    let o = bt(&[
        "prompt",
        "--scene",
        "scenes/cafe",
        "--instruction",
        "x",
        "--prompts",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", out(&o));
    assert!(
        String::from_utf8_lossy(&o.stdout).starts_with("=== system ===\nYou are a test planner.\n")
    );
    // The same folder through the environment variable.
    let o = Command::new(env!("CARGO_BIN_EXE_bt-builder"))
        .current_dir(root())
        .env("BT_BUILDER_PROMPTS", &dir)
        .args(["prompt", "--scene", "scenes/cafe", "--instruction", "x"])
        .output()
        .unwrap();
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("You are a test planner."),
        "{}",
        out(&o)
    );
    // An unknown placeholder: exit 2, naming the file and line.
    std::fs::write(dir.join("action.txt"), "Nodes:\n{{node_definition}}\n").unwrap();
    let o = bt(&[
        "prompt",
        "--scene",
        "scenes/cafe",
        "--instruction",
        "x",
        "--prompts",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", out(&o));
    assert!(
        out(&o).contains("action.txt:2: unknown placeholder {{node_definition}}"),
        "{}",
        out(&o)
    );
    // An unreadable scene: exit 2, naming the file.
    let o = bt(&["prompt", "--scene", "no/such/scene", "--instruction", "x"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(out(&o).contains("environment.json"), "{}", out(&o));
    let broken = temp_dir("broken-scene");
    std::fs::write(
        broken.join("environment.json"),
        "{\n  \"semantic_map_locations\": [1,\n",
    )
    .unwrap();
    std::fs::copy(
        root().join("scenes/cafe/actions.json5"),
        broken.join("actions.json5"),
    )
    .unwrap();
    let o = bt(&[
        "prompt",
        "--scene",
        broken.to_str().unwrap(),
        "--instruction",
        "x",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(out(&o).contains("environment.json:3:"), "{}", out(&o));
}
