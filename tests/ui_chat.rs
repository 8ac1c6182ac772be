//! The app's chat against a local OpenAI-compatible server: a reply becomes a verified tree version, a
//! broken reply is shown with its reason and the tree stays, earlier versions can be restored.

use super::support::app::{app_on_server, choose_vlm_perception, no_session, send_chat, settings};
use super::support::openai_server::{Reply, TestServer};
use bt_builder::appcore::Command;
use bt_builder::ui::{BtApp, ChatEntry, StartOptions};
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;

const GOOD: &str = "Here is the plan.\n```python\n{\n    \"MAIN_SEQUENCE\": 'sequence {\n        action [PickUp, \"cup\", \"table\", \"table_area\"]\n        action [ThrowAway, \"cup\", \"trash_can\", \"trash_area\"]\n    }',\n    \"ULTIMATE_GOAL\": \"there are no cups on the table\"\n    \"WHERE_TO_CHECK_GOAL\": \"table_area\"\n}\n```";

fn app(server: &TestServer) -> Harness<'static, BtApp> {
    app_on_server(no_session(), &server.url())
}

/// Frames until the chat has `n` entries matching `pred` (the call runs on its own thread).
fn until(h: &mut Harness<'static, BtApp>, pred: impl Fn(&[ChatEntry]) -> bool) {
    for _ in 0..500 {
        h.step();
        if pred(h.state().chat_entries()) {
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    panic!("the chat did not get there: {:?}", h.state().chat_entries());
}

#[test]
fn a_reply_becomes_a_tree_version_and_a_broken_one_leaves_the_tree() {
    let server = TestServer::start(|req, n| {
        let body = req.body_text();
        if n == 0 {
            assert!(
                body.contains("throw away the cup"),
                "the instruction is sent"
            );
            assert!(
                body.contains("PourIntoBucket"),
                "the node definitions are sent"
            );
            Reply::sse_deltas(&[&GOOD[..40], &GOOD[40..]], true)
        } else {
            Reply::completion("I cannot help with that.")
        }
    });
    let mut h = app(&server);
    let before = h.state().document().text.clone();
    h.state_mut()
        .send(Command::SetApiKey("sk-MARKER-ui-chat-1234".into()))
        .unwrap();
    h.state_mut().send(Command::SetRecording(true)).unwrap();
    send_chat(&mut h, "throw away the cup");
    until(&mut h, |e| {
        e.iter().any(|x| matches!(x, ChatEntry::Accepted { .. }))
    });
    let rec = h.state().core().chat().recording().unwrap();
    assert_eq!(rec.exchanges.len(), 1, "the exchange is recorded");
    assert!(
        !rec.to_json_string().contains("MARKER"),
        "a recording never holds the key"
    );
    assert_eq!(
        server.requests()[0].header("authorization"),
        Some("Bearer sk-MARKER-ui-chat-1234"),
        "the key typed in Settings is sent"
    );
    let text = h.state().document().text.clone();
    assert_ne!(text, before);
    assert!(
        text.contains("retry [10]") && text.contains("GoalCheck"),
        "{text}"
    );
    assert!(
        !h.state().document().changed_nodes().is_empty(),
        "what changed since the last version is marked"
    );
    h.run_steps(2);
    h.get_by_label("v1");
    // Feedback the model cannot turn into a tree: the reason is shown, the tree stays.
    send_chat(&mut h, "also wipe the table afterwards");
    until(&mut h, |e| {
        e.iter().any(|x| matches!(x, ChatEntry::Rejected(_)))
    });
    assert_eq!(h.state().document().text, text, "the current tree stays");
    let requests = server.requests();
    assert_eq!(requests.len(), 2);
    let second = requests[1].json();
    let msgs = second["messages"].as_array().unwrap();
    assert!(
        msgs.len() > 4,
        "the conversation is kept: the feedback follows the history"
    );
    assert!(requests[1]
        .body_text()
        .contains("also wipe the table afterwards"));
    // Restoring a version after editing the tree by hand.
    h.state_mut().send(Command::RestoreVersion(0)).unwrap();
    h.run_steps(1);
    assert_eq!(h.state().document().text, text);
}

#[test]
fn an_unreachable_server_is_reported_in_the_chat() {
    let server = TestServer::start(|_, _| Reply::completion("unused"));
    let mut h = app(&server);
    settings(&mut h, |s| s.base_url = TestServer::closed_url());
    let before = h.state().document().text.clone();
    send_chat(&mut h, "throw away the cup");
    until(&mut h, |e| {
        e.iter().any(|x| matches!(x, ChatEntry::Error(_)))
    });
    let err = h
        .state()
        .chat_entries()
        .iter()
        .find_map(|x| match x {
            ChatEntry::Error(e) => Some(e.clone()),
            _ => None,
        })
        .unwrap();
    assert!(err.contains("cannot reach"), "{err}");
    assert_eq!(h.state().document().text, before);
}

#[test]
fn with_vlm_perception_a_visual_check_shows_its_image_and_answer_and_decides_the_node() {
    let server = TestServer::start(|req, _| {
        let body = req.body_text();
        assert!(
            body.contains("data:image/png;base64,"),
            "the camera image is sent"
        );
        assert!(body.contains("there are no cups on the table"));
        Reply::completion(r#"{"answer": "yes", "reason": "the table top is empty"}"#)
    });
    let mut h = app(&server);
    choose_vlm_perception(&mut h);
    h.get_by_label("▶ Play").click();
    until(&mut h, |e| {
        e.iter().any(
            |x| matches!(x, ChatEntry::Visual { answer, image: Some(_), .. } if answer == "yes"),
        )
    });
    for _ in 0..200 {
        h.step();
        if h.state().run_state().is_some_and(|r| r.finished()) {
            break;
        }
    }
    let run = h.state().run_state().unwrap();
    assert_eq!(
        run.root(),
        bt_builder::exec::State::Succeeded,
        "the goal check's yes ends the tree"
    );
    assert_eq!(run.run.visual_records().len(), 1);
    assert_eq!(server.requests().len(), 1);
}

#[test]
fn push_to_talk_without_a_microphone_says_why() {
    let server = TestServer::start(|_, _| Reply::completion("unused"));
    let mut h = app(&server);
    h.get_by_label("🎤 Talk").click();
    for _ in 0..20 {
        h.step();
    }
    let said = h
        .state()
        .chat_entries()
        .iter()
        .find_map(|x| match x {
            ChatEntry::Error(e) => Some(e.clone()),
            _ => None,
        })
        .expect("the button explains itself");
    assert!(
        said.starts_with("Push to talk is unavailable") || said.contains("microphone"),
        "{said}"
    );
    assert!(
        server.requests().is_empty(),
        "nothing is sent without audio"
    );
}

#[test]
fn a_model_that_never_says_yes_is_stopped_by_the_model_call_limit() {
    let server = TestServer::start(|_, _| {
        Reply::completion(r#"{"answer": "no", "reason": "cups are still on the table"}"#)
    });
    let tree = std::env::temp_dir().join(format!("bt-runaway-{}.mdsl", std::process::id()));
    std::fs::write(
        &tree,
        "root {\n    retry {\n        action [GoalCheck, \"there are no cups on the table\", \"table_area\"]\n    }\n}\n",
    )
    .unwrap();
    let start = StartOptions {
        tree: Some(tree.clone()),
        ..no_session()
    };
    let mut h = app_on_server(start, &server.url());
    settings(&mut h, |s| s.max_model_calls = 2);
    choose_vlm_perception(&mut h);
    h.get_by_label("▶ Play").click();
    let mut why = None;
    for _ in 0..3000 {
        h.step();
        if let Some(w) = h.state().run_state().and_then(|r| r.paused_because.clone()) {
            why = Some(w);
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    let why = why.expect("the run stopped by itself");
    assert!(why.contains("model-call limit (2 calls)"), "{why}");
    assert_eq!(server.requests().len(), 2, "no call beyond the limit");
    let _ = std::fs::remove_file(&tree);
}

/// Throws a cup away before picking it up: it compiles, the verifier finds an error.
const UNVERIFIED_REPLY: &str = "Let's think step by step: the cups go straight into the trash.\n```python\n{\n    \"MAIN_SEQUENCE\": 'action [ThrowAway, \"cup\", \"trash_can\", \"trash_area\"]',\n    \"ULTIMATE_GOAL\": \"there are no cups on the table\",\n    \"WHERE_TO_CHECK_GOAL\": \"table_area\"\n}\n```";

#[test]
fn a_tree_with_verifier_errors_is_shown_and_can_be_loaded_anyway_as_unverified() {
    let server = TestServer::start(|_, _| Reply::completion(UNVERIFIED_REPLY));
    let mut h = app(&server);
    let before = h.state().document().text.clone();
    send_chat(&mut h, "throw away the cups");
    until(&mut h, |e| {
        e.iter().any(|x| matches!(x, ChatEntry::Unverified { .. }))
    });
    // The paper's sampling goes out by default.
    let body = server.requests()[0].json();
    assert_eq!(body["temperature"], serde_json::json!(0.2));
    assert_eq!(body["top_p"], serde_json::json!(0.5));
    // Shown with its findings; the tree stays until the user says so.
    let findings = h
        .state()
        .chat_entries()
        .iter()
        .find_map(|x| match x {
            ChatEntry::Unverified {
                findings, version, ..
            } => {
                assert_eq!(*version, None);
                Some(findings.clone())
            }
            _ => None,
        })
        .unwrap();
    assert!(
        findings.contains("ThrowAway(cup, trash_can, trash_area)"),
        "{findings}"
    );
    assert_eq!(h.state().document().text, before);
    assert!(h.state().core().versions_unverified().is_empty());
    h.run_steps(2);
    h.get_by_label("Load anyway").click();
    h.run_steps(2);
    let text = h.state().document().text.clone();
    assert!(
        text.contains("action [ThrowAway, \"cup\", \"trash_can\", \"trash_area\"]")
            && text.contains("retry [10]"),
        "{text}"
    );
    assert_eq!(h.state().core().versions_unverified(), vec![true]);
    assert!(h.state().chat_entries().iter().any(|x| matches!(
        x,
        ChatEntry::Unverified {
            version: Some(0),
            ..
        }
    )));
    // Marked in the versions bar and in the chat line.
    h.get_by_label("v1 (unverified)");
    h.get_by_label("⚠ Tree version 1 loaded UNVERIFIED: fix the errors by hand.");
    assert!(h.query_by_label("Load anyway").is_none(), "loaded once");
    // The editor's verifier shows the error the person is to fix.
    assert!(
        h.state()
            .document()
            .findings
            .iter()
            .any(|f| f.severity == bt_builder::scene::Severity::Error),
        "{:?}",
        h.state().document().findings
    );
}

#[test]
fn the_chat_settings_hold_temperature_and_top_p() {
    let server = TestServer::start(|_, _| Reply::completion(GOOD));
    let mut h = app(&server);
    h.get_by_label("⚙ Settings").click();
    h.run_steps(2);
    h.get_by_label("Temperature");
    h.get_by_label("top_p");
    let s = &h.state().core().chat().settings;
    assert_eq!(s.planner.temperature, 0.2);
    assert_eq!(s.planner.top_p, 0.5);
    settings(&mut h, |s| {
        s.planner.temperature = 0.6;
        s.planner.top_p = 0.8;
    });
    h.state_mut().set_settings_open(false);
    h.run_steps(2);
    send_chat(&mut h, "throw away the cup");
    until(&mut h, |e| {
        e.iter().any(|x| matches!(x, ChatEntry::Accepted { .. }))
    });
    let body = server.requests()[0].json();
    assert_eq!(body["temperature"], serde_json::json!(0.6));
    assert_eq!(body["top_p"], serde_json::json!(0.8));
    // Kept in the session.
    let json = serde_json::to_string(&h.state().core().chat().session()).unwrap();
    assert!(json.contains("\"top_p\":0.8"), "{json}");
}

#[test]
fn the_chat_settings_take_a_prompt_folder_in_the_papers_layout() {
    let dir = std::env::temp_dir().join(format!("bt-ui-paper-prompts-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    for (f, t) in [
        ("system.txt", "UI-TEST-SYSTEM: plan for the robot."),
        (
            "role_prompt.txt",
            "[user]\nUI-TEST-ROLE\n[assistant]\nNext, please.",
        ),
        (
            "environment_prompt.txt",
            "[user]\nUI-TEST-ENV\n[assistant]\nNext, please.",
        ),
        (
            "output_prompt.txt",
            "[user]\nUI-TEST-OUTPUT\n[assistant]\nNext, please.",
        ),
        (
            "action_prompt.txt",
            "[user]\nUI-TEST-ACTIONS\nNODE_DEFINITION_PLACEHOLDER\n[assistant]\nNext, please.",
        ),
        (
            "example_prompt.txt",
            "[user]\nUI-TEST-EXAMPLES\n[assistant]\nNext, please.",
        ),
        (
            "query.txt",
            "Start working.\n{\"environment\":[ENVIRONMENT]}\n{\"instruction\": [INSTRUCTION]}",
        ),
    ] {
        std::fs::write(dir.join(f), t).unwrap();
    }
    let server = TestServer::start(|_, _| Reply::completion(GOOD));
    let mut h = app(&server);
    h.state_mut()
        .send(Command::SetPromptsDir(dir.display().to_string()))
        .unwrap();
    let info = h
        .state()
        .chat_entries()
        .iter()
        .rev()
        .find_map(|x| match x {
            ChatEntry::Info(t) => Some(t.clone()),
            _ => None,
        })
        .unwrap();
    assert!(info.contains("role_prompt.txt"), "{info}");
    assert!(
        info.contains("self_prompt.txt: prompts/self_prompt.txt (built in"),
        "{info}"
    );
    send_chat(&mut h, "throw away the cup");
    until(&mut h, |e| {
        e.iter().any(|x| matches!(x, ChatEntry::Accepted { .. }))
    });
    let body = server.requests()[0].json();
    let msgs = body["messages"].as_array().unwrap();
    assert_eq!(msgs.len(), 12, "{body}");
    assert_eq!(msgs[0]["role"], "system");
    assert_eq!(msgs[0]["content"], "UI-TEST-SYSTEM: plan for the robot.");
    assert_eq!(msgs[2]["content"], "Next, please.");
    let actions = msgs[7]["content"].as_str().unwrap();
    assert!(actions.contains("\"Node\": \"PickUp\""), "{actions}");
    let query = msgs[11]["content"].as_str().unwrap();
    assert!(
        query.contains("{\"instruction\": throw away the cup}"),
        "{query}"
    );
    assert!(query.contains("\"semantic_map_locations\": {"), "{query}");
    // A folder that cannot be read says so in the chat.
    h.state_mut()
        .send(Command::SetPromptsDir(
            dir.join("missing").display().to_string(),
        ))
        .unwrap();
    assert!(h
        .state()
        .chat_entries()
        .iter()
        .any(|x| matches!(x, ChatEntry::Error(e) if e.starts_with("The prompts cannot be read"))));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The shipped demo recording's instruction (the quoted text after `The instruction: ` in its last user
/// message) and reply, read from the file.
fn shipped_recording() -> (String, String, String) {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenes/cafe/replays/clear_cups.json"
    );
    let rec: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let ex = &rec["exchanges"][0];
    let msgs = ex["request"]["messages"].as_array().unwrap();
    let last_user = msgs.iter().rev().find(|m| m["role"] == "user").unwrap();
    let text = last_user["parts"][0]["text"].as_str().unwrap().to_string();
    let reply = ex["reply"]["text"].as_str().unwrap().to_string();
    (text, reply, rec["note"].as_str().unwrap().to_string())
}

/// The app on a first launch with the shipped demo conversation played back (version 1 accepted), and the
/// local server its model settings point at (which the demo must never call).
fn first_launch() -> (TestServer, Harness<'static, BtApp>) {
    let server = TestServer::start(|_, _| Reply::completion("the demo must not call the model"));
    let mut h = app_on_server(
        StartOptions {
            first_launch_demo: true,
            ..no_session()
        },
        &server.url(),
    );
    until(&mut h, |e| {
        e.iter().any(|x| matches!(x, ChatEntry::Accepted { .. }))
    });
    h.run_steps(2);
    (server, h)
}

#[test]
fn a_first_launch_replays_the_shipped_demo_conversation_as_version_1() {
    // The server only proves that nothing is sent: the demo must not reach any model.
    let (server, mut h) = first_launch();
    let (query, reply, note) = shipped_recording();
    assert!(note.starts_with("Hand-written example"), "{note}");
    let entries = h.state().chat_entries().to_vec();
    let label = entries
        .iter()
        .find_map(|e| match e {
            ChatEntry::Info(t) if t.starts_with("Replayed from") => Some(t.clone()),
            _ => None,
        })
        .expect("the chat says the conversation is a replay");
    assert!(
        label.contains("scenes/cafe/replays/clear_cups.json")
            && label.contains("not a live model")
            && label.contains("Hand-written example"),
        "{label}"
    );
    let user = entries
        .iter()
        .find_map(|e| match e {
            ChatEntry::User(t) => Some(t.clone()),
            _ => None,
        })
        .expect("the recorded instruction is the user's message");
    assert!(
        query.contains(&format!("The instruction: \"{user}\"")),
        "{user}"
    );
    assert!(entries.contains(&ChatEntry::Model(reply)), "{entries:?}");
    assert!(
        entries
            .iter()
            .any(|e| matches!(e, ChatEntry::Info(t) if t.contains("set a model in ⚙ Settings"))),
        "{entries:?}"
    );
    // Version 1 is the shipped tree, loaded, with its changes marked, ready to play.
    let data = h.state().core().chat().session().conversation.unwrap();
    assert_eq!(data.versions.len(), 1);
    let shipped =
        bt_builder::format::mdsl::parse(include_str!("../scenes/cafe/trees/clear_cups.mdsl"))
            .unwrap();
    let v1 = bt_builder::format::mdsl::parse(&data.versions[0].mdsl).unwrap();
    assert!(v1.same_structure(&shipped), "{}", data.versions[0].mdsl);
    assert!(h.state().document().tree().same_structure(&shipped));
    assert!(!h.state().document().changed_nodes().is_empty());
    h.get_by_label("v1");
    h.get_by_label_contains("Replayed from scenes/cafe/replays/clear_cups.json");
    let run = h.state().run_state().expect("a run of version 1");
    assert!(!run.playing && !run.finished());
    // Nothing went over the network; the settings are the user's, so the next message goes to their model.
    assert!(server.requests().is_empty());
    assert_eq!(
        h.state().core().chat().settings.provider,
        bt_builder::ui::ProviderKind::OpenAi
    );
    send_chat(&mut h, "also wipe the table afterwards");
    until(&mut h, |e| {
        e.iter().any(|x| matches!(x, ChatEntry::Rejected(_)))
    });
    let requests = server.requests();
    assert_eq!(
        requests.len(),
        1,
        "the next message goes to the configured model"
    );
    assert!(requests[0]
        .body_text()
        .contains("also wipe the table afterwards"));
}

#[test]
fn without_the_first_launch_demo_the_chat_starts_empty() {
    let server = TestServer::start(|_, _| Reply::completion("unused"));
    let mut h = app(&server);
    h.run_steps(5);
    assert!(h.state().chat_entries().is_empty());
}

#[test]
fn compare_with_a_version_marks_only_what_changed_since_it() {
    let (_server, mut h) = first_launch();
    let v1 = h
        .state()
        .core()
        .chat()
        .session()
        .conversation
        .unwrap()
        .versions[0]
        .mdsl
        .clone();
    // A hand edit: one wait inserted after the PickUp.
    let mut edited = String::new();
    for line in v1.lines() {
        edited.push_str(line);
        edited.push('\n');
        if line.contains("action [PickUp") {
            let indent: String = line.chars().take_while(|c| c.is_whitespace()).collect();
            edited.push_str(&format!("{indent}wait [100]\n"));
        }
    }
    assert_ne!(edited, v1);
    h.state_mut()
        .send(Command::OpenTreeText {
            name: "edited.mdsl".into(),
            text: edited.clone(),
        })
        .expect("the edited tree opens");
    h.state_mut().send(Command::CompareWithVersion(0)).unwrap();
    h.run_steps(2);
    let doc = h.state().document();
    let marks = doc.changed_nodes();
    assert_eq!(
        marks.len(),
        1,
        "only the inserted node is marked: {marks:?}"
    );
    let id = *marks.iter().next().unwrap();
    assert_eq!(doc.tree().node(id).kind.keyword(), "wait");
    h.get_by_label("Compare…");
}

#[test]
fn after_the_first_launch_demo_the_text_panel_shows_the_documents_text() {
    // Version 1 has the shipped tree's structure but not its comment: the panel must show the document's
    // text, not keep the shipped file's.
    let (_server, h) = first_launch();
    let text = h.state().document().text.clone();
    assert!(
        !text.trim_start().starts_with("/*"),
        "v1 is the compiled text"
    );
    assert!(
        h.query_by_value(&text).is_some(),
        "the MDSL panel shows the document's text"
    );
    assert!(
        !h.state().document().is_dirty(),
        "nothing unsaved after the demo"
    );
}
