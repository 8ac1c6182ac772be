//! The static verifier: the shipped tree has no error; each kind of mistake is found where it is written.

use bt_builder::actions::{ActionSet, Formula};
use bt_builder::format::mdsl;
use bt_builder::scene::{Environment, Scene};
use bt_builder::tree::{Arg, Call, Node, NodeKind, Tree};
use bt_builder::verify::{self, verify, verify_with, Finding, Options, Severity};

fn cafe() -> Scene {
    Scene::load_dir(format!("{}/scenes/cafe", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

fn general() -> ActionSet {
    let path = format!(
        "{}/assets/actions/cafe_general.json5",
        env!("CARGO_MANIFEST_DIR")
    );
    ActionSet::from_json5(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn check_with(text: &str, actions: &ActionSet, env: &Environment) -> Vec<Finding> {
    let tree = mdsl::parse(text).unwrap_or_else(|e| panic!("{e}\n{text}"));
    verify(&tree, actions, env)
}

fn check(text: &str) -> Vec<Finding> {
    let scene = cafe();
    check_with(text, &scene.actions, &scene.environment)
}

fn show(findings: &[Finding]) -> String {
    findings
        .iter()
        .map(|f| f.to_string())
        .collect::<Vec<_>>()
        .join("\n")
}

/// The one finding at `line:col` whose message contains `text`.
fn find<'a>(findings: &'a [Finding], line: u32, col: u32, text: &str) -> &'a Finding {
    findings
        .iter()
        .find(|f| f.line == line && f.col == col && f.message.contains(text))
        .unwrap_or_else(|| {
            panic!(
                "no finding at {line}:{col} with {text:?}; got:\n{}",
                show(findings)
            )
        })
}

/// The paper's template around a main sequence, with the main sequence's first line at line 6, col 13.
fn template(main: &str) -> String {
    format!(
        "root {{\n    selector {{\n        action [GoalCheck, \"there are no cups on the table\", \"table_area\"]\n        retry [10] {{\n            sequence {{\n{main}\n                action [GoalCheck, \"there are no cups on the table\", \"table_area\"]\n            }}\n        }}\n    }}\n}}\n"
    )
}

#[test]
fn shipped_tree_has_no_error_and_one_warning_naming_the_failed_throw() {
    let scene = cafe();
    let text = &scene.tree("clear_cups").expect("shipped tree").text;
    let tree = mdsl::parse(text).unwrap();
    let findings = verify(&tree, &scene.actions, &scene.environment);
    assert!(!verify::has_errors(&findings), "{}", show(&findings));
    assert_eq!(findings.len(), 1, "{}", show(&findings));
    let f = find(
        &findings,
        24,
        25,
        "ThrowAway(cup, trash_can, trash_area): holding(cup) holds unless ThrowAway(cup, trash_can, trash_area) \
         let go of 'cup' before failing",
    );
    assert_eq!(f.severity, Severity::Warning);
    assert_eq!(
        f.path.last().map(String::as_str),
        Some("ThrowAway(cup, trash_can, trash_area) failed")
    );
}

#[test]
fn shipped_tree_is_flagged_when_pickup_requires_an_empty_hand() {
    // Not vacuous: with a PickUp that must start with an empty hand, a retry that starts after a failed
    // PickUp or ThrowAway may find the cup in hand. Only a failure leads there, so it is a warning naming
    // the failed action.
    let scene = cafe();
    let mut actions = scene.actions.clone();
    let pick = actions
        .definitions
        .iter_mut()
        .find(|d| d.name == "PickUp")
        .unwrap();
    pick.preconditions = vec![bt_builder::actions::formula::parse_formula("hand_empty").unwrap()];
    assert!(matches!(pick.preconditions[0], Formula::Atom(_)));
    let text = scene.tree("clear_cups").unwrap().text.clone();
    let tree = mdsl::parse(&text).unwrap();
    let findings = verify(&tree, &actions, &scene.environment);
    assert!(!verify::has_errors(&findings), "{}", show(&findings));
    assert_eq!(findings.len(), 2, "{}", show(&findings));
    let f = find(
        &findings,
        17,
        21,
        "PickUp(cup, table, table_area): hand_empty holds unless PickUp(cup, table, table_area) grasped 'cup' \
         before failing",
    );
    assert_eq!(f.severity, Severity::Warning);
    assert!(f.path.contains(&"retry".to_string()), "{f}");
    // With the else case a second visual check, both checks can come out false with the cup certainly
    // in hand (nothing failed part-way): then the retry's PickUp is an error.
    let checked = text.replace(
        "                        action [ThrowAway, \"cup\", \"trash_can\", \"trash_area\"]\n                    }\n                }",
        "                        condition [VisualCheck, \"the cup is empty\"]\n                    }\n                }",
    );
    assert_ne!(checked, text);
    let findings = verify(
        &mdsl::parse(&checked).unwrap(),
        &actions,
        &scene.environment,
    );
    let f = find(
        &findings,
        17,
        21,
        "PickUp(cup, table, table_area): the hand may be full (it may hold 'cup')",
    );
    assert_eq!(f.severity, Severity::Error);
    assert!(f.path.contains(&"retry".to_string()), "{f}");
    assert!(
        f.path
            .contains(&"VisualCheck(the cup is empty) failed".to_string()),
        "{f}"
    );
}

#[test]
fn throw_away_before_pick_up_is_reported() {
    let text = "root {\n    sequence {\n        action [ThrowAway, \"cup\", \"trash_can\", \"trash_area\"]\n        action [PickUp, \"cup\", \"table\", \"table_area\"]\n    }\n}\n";
    let findings = check(text);
    assert_eq!(findings.len(), 1, "{}", show(&findings));
    assert_eq!(
        findings[0].to_string(),
        "3:9: error: ThrowAway(cup, trash_can, trash_area): 'cup' is not in hand (the hand is empty)"
    );
    assert_eq!(findings[0].severity, Severity::Error);
    assert!(findings[0].node.is_some());
}

#[test]
fn throw_away_before_pick_up_inside_the_template_is_reported() {
    let main = "                sequence {\n                    action [ThrowAway, \"cup\", \"trash_can\", \"trash_area\"]\n                    action [PickUp, \"cup\", \"table\", \"table_area\"]\n                }";
    let findings = check(&template(main));
    let f = find(&findings, 7, 21, "'cup' may not be in hand");
    assert_eq!(
        f.path[0],
        "GoalCheck(there are no cups on the table, table_area) failed"
    );
    assert_eq!(findings.len(), 1, "{}", show(&findings));
}

#[test]
fn second_pick_up_with_a_full_hand_is_reported() {
    let text = "root {\n    sequence {\n        action [PickUp, \"cup_1\", \"table\", \"table_area\"]\n        action [PickUp, \"cup_2\", \"table\", \"table_area\"]\n    }\n}\n";
    let findings = check(text);
    assert_eq!(findings.len(), 1, "{}", show(&findings));
    assert_eq!(
        findings[0].to_string(),
        "4:9: error: PickUp(cup_2, table, table_area): the hand is full (it holds 'cup_1') \
         (path: PickUp(cup_1, table, table_area) succeeded)"
    );
}

#[test]
fn picking_up_the_same_cup_again_is_fine() {
    let text = "root {\n    sequence {\n        action [PickUp, \"cup_1\", \"table\", \"table_area\"]\n        action [PickUp, \"cup_1\", \"table\", \"table_area\"]\n        action [PickUp, \"cup\", \"table\", \"table_area\"]\n        action [ThrowAway, \"cup\", \"trash_can\", \"trash_area\"]\n    }\n}\n";
    let findings = check(text);
    assert!(findings.is_empty(), "{}", show(&findings));
}

#[test]
fn a_path_where_the_cup_was_not_picked_up_is_reported_with_that_path() {
    let text = "root {
    sequence {
        selector {
            sequence {
                condition [VisualCheck, \"a cup is on the table\"]
                action [PickUp, \"cup\", \"table\", \"table_area\"]
            }
            condition [VisualCheck, \"the table is clear\"]
        }
        action [ThrowAway, \"cup\", \"trash_can\", \"trash_area\"]
    }
}
";
    let findings = check(text);
    assert_eq!(findings.len(), 1, "{}", show(&findings));
    assert_eq!(
        findings[0].to_string(),
        "10:9: error: ThrowAway(cup, trash_can, trash_area): 'cup' may not be in hand (the hand may be empty) \
         (path: VisualCheck(a cup is on the table) failed -> VisualCheck(the table is clear) succeeded)"
    );
}

#[test]
fn a_failed_action_is_followed_too() {
    // `succeed` hides PickUp's failure from the sequence, so ThrowAway runs after a failed PickUp. What
    // the failed PickUp did is unknown: a warning that names it.
    let text = "root {\n    sequence {\n        succeed {\n            action [PickUp, \"cup_1\", \"table\", \"table_area\"]\n        }\n        action [ThrowAway, \"cup_1\", \"trash_can\", \"trash_area\"]\n    }\n}\n";
    let findings = check(text);
    assert_eq!(findings.len(), 1, "{}", show(&findings));
    let f = find(
        &findings,
        6,
        9,
        "holding(cup_1) holds unless PickUp(cup_1, table, table_area) failed before grasping 'cup_1'",
    );
    assert_eq!(f.severity, Severity::Warning);
    assert_eq!(f.path, ["PickUp(cup_1, table, table_area) failed"]);
    // Throwing away a different cup after it is an error whatever the PickUp did.
    let other = text.replace("[ThrowAway, \"cup_1\"", "[ThrowAway, \"cup_2\"");
    let findings = check(&other);
    let f = find(&findings, 6, 9, "'cup_2' may not be in hand");
    assert_eq!(f.severity, Severity::Error);
}

#[test]
fn a_retry_that_restarts_with_something_in_hand_is_reported() {
    let text = "root {
    retry [2] {
        sequence {
            action [PickUp, \"cup_2\", \"table\", \"table_area\"]
            action [ThrowAway, \"cup_2\", \"trash_can\", \"trash_area\"]
            action [PickUp, \"cup_1\", \"table\", \"table_area\"]
            condition [VisualCheck, \"the table is clear\"]
        }
    }
}
";
    let findings = check(text);
    assert_eq!(findings.len(), 1, "{}", show(&findings));
    let f = find(
        &findings,
        4,
        13,
        "PickUp(cup_2, table, table_area): the hand may be full (it may hold 'cup_1')",
    );
    assert_eq!(f.path.last().map(String::as_str), Some("retry"));
    assert!(f
        .path
        .iter()
        .any(|s| s.starts_with("PickUp(cup_1, table, table_area)")));
}

#[test]
fn a_single_attempt_does_not_loop() {
    // retry [1] runs its child once: the restart hazard of the previous test cannot happen.
    let text = "root {
    retry [1] {
        sequence {
            action [PickUp, \"cup_2\", \"table\", \"table_area\"]
            action [ThrowAway, \"cup_2\", \"trash_can\", \"trash_area\"]
            action [PickUp, \"cup_1\", \"table\", \"table_area\"]
            condition [VisualCheck, \"the table is clear\"]
        }
    }
}
";
    assert!(check(text).is_empty());
}

#[test]
fn unknown_node_is_reported() {
    let text = "root {\n    sequence {\n        action [PickUpp, \"cup\", \"table\", \"table_area\"]\n        condition [IsRaining]\n    }\n}\n";
    let findings = check(text);
    let f = find(&findings, 3, 9, "unknown action 'PickUpp'");
    assert!(f.message.ends_with("did you mean 'PickUp'?"), "{f}");
    let f = find(&findings, 4, 9, "unknown condition 'IsRaining'");
    assert!(f.message.contains("defined: PickUp, PourIntoBucket"), "{f}");
    assert_eq!(findings.len(), 2, "{}", show(&findings));
}

#[test]
fn wrong_argument_count_is_reported() {
    let text = "root {\n    sequence {\n        action [PickUp, \"cup\", \"table\"]\n        condition [VisualCheck]\n    }\n}\n";
    let findings = check(text);
    find(
        &findings,
        3,
        9,
        "PickUp(cup, table): PickUp takes 3 arguments (PickUp [@object, @asset, @location]) but 2 were given",
    );
    find(&findings, 4, 9, "VisualCheck takes 1 argument");
}

#[test]
fn unknown_object_asset_and_location_are_reported() {
    let text = "root {\n    action [PickUp, \"mug\", \"shelf\", \"kitchen\"]\n}\n";
    let findings = check(text);
    find(
        &findings,
        2,
        5,
        "'mug' is not an object of the scene (objects: cup, cup_1, cup_2)",
    );
    find(
        &findings,
        2,
        5,
        "'shelf' is not an asset of the scene (assets: table, trash_can, bucket)",
    );
    find(
        &findings,
        2,
        5,
        "'kitchen' is not a location of the scene (locations: table_area, bucket_area, trash_area)",
    );
    assert_eq!(findings.len(), 3, "{}", show(&findings));
}

#[test]
fn instances_and_types_are_both_objects() {
    let text = "root {\n    sequence {\n        action [PickUp, \"cup_2\", \"table\", \"table_area\"]\n        action [ThrowAway, \"cup\", \"trash_can\", \"trash_area\"]\n    }\n}\n";
    // Holding cup_2 (a cup) satisfies holding(cup).
    assert!(check(text).is_empty());
    // Holding "a cup" does not prove holding cup_1.
    let text = "root {\n    sequence {\n        action [PickUp, \"cup\", \"table\", \"table_area\"]\n        action [ThrowAway, \"cup_1\", \"trash_can\", \"trash_area\"]\n    }\n}\n";
    let findings = check(text);
    find(
        &findings,
        4,
        9,
        "'cup_1' may not be in hand (it may hold 'cup')",
    );
}

#[test]
fn asset_at_the_wrong_location_is_reported() {
    let text = "root {\n    sequence {\n        action [PickUp, \"cup\", \"table\", \"table_area\"]\n        action [ThrowAway, \"cup\", \"trash_can\", \"table_area\"]\n    }\n}\n";
    let findings = check(text);
    assert_eq!(findings.len(), 1, "{}", show(&findings));
    find(
        &findings,
        4,
        9,
        "'trash_can' is not at 'table_area' (location_asset_relations: 'table_area' has table; 'trash_can' is at trash_area)",
    );
}

#[test]
fn action_and_condition_usage() {
    let text = "root {
    sequence {
        action [VisualCheck, \"the cup is empty\"]
        condition [PickUp, \"cup\", \"table\", \"table_area\"]
        condition [GoalCheck, \"no cups\", \"table_area\"]
        action [GoalCheck, \"no cups\", \"current_loc\"]
    }
}
";
    let findings = check(text);
    find(
        &findings,
        4,
        9,
        "PickUp is defined as an action; call it with action [PickUp, ...]",
    );
    find(
        &findings,
        5,
        9,
        "GoalCheck changes the world (robot_at(@where_to_check_goal))",
    );
    assert_eq!(findings.len(), 2, "{}", show(&findings));
}

#[test]
fn general_cafe_actions_need_the_robot_at_the_location() {
    let scene = cafe();
    let actions = general();
    let text = "root {\n    sequence {\n        action [PickUp, \"cup\", \"table\", \"table_area\"]\n    }\n}\n";
    let findings = check_with(text, &actions, &scene.environment);
    assert_eq!(findings.len(), 1, "{}", show(&findings));
    find(
        &findings,
        3,
        9,
        "the robot may not be at 'table_area' (where it is is unknown",
    );

    let text = "root {
    sequence {
        action [GoTo, \"table_area\"]
        action [PickUp, \"cup\", \"table\", \"table_area\"]
        action [GoTo, \"trash_area\"]
        action [ThrowAway, \"cup\", \"trash_can\", \"table_area\"]
        action [ThrowAway, \"cup\", \"trash_can\", \"trash_area\"]
    }
}
";
    let findings = check_with(text, &actions, &scene.environment);
    find(&findings, 6, 9, "'trash_can' is not at 'table_area'");
    find(
        &findings,
        6,
        9,
        "ThrowAway(cup, trash_can, table_area): the robot is not at 'table_area' (it is at 'trash_area')",
    );
    let f = find(&findings, 7, 9, "'cup' is not in hand (the hand is empty)");
    assert_eq!(f.path.len(), 4);
    assert_eq!(findings.len(), 3, "{}", show(&findings));

    // The start location can be given.
    let text = "root {\n    action [PickUp, \"cup\", \"table\", \"table_area\"]\n}\n";
    let tree = mdsl::parse(text).unwrap();
    let options = Options {
        initial_location: Some("table_area".into()),
        ..Options::default()
    };
    assert!(verify_with(&tree, &actions, &scene.environment, &options).is_empty());
}

#[test]
fn parallel_robot_actions_are_checked_in_every_order() {
    let text = "root {
    parallel {
        action [PickUp, \"cup_1\", \"table\", \"table_area\"]
        action [ThrowAway, \"cup_1\", \"trash_can\", \"trash_area\"]
    }
}
";
    let findings = check(text);
    let w = find(&findings, 2, 5, "parallel runs robot actions in 2 branches");
    assert_eq!(w.severity, Severity::Warning);
    find(&findings, 4, 9, "'cup_1' may not be in hand");
    assert_eq!(findings.len(), 2, "{}", show(&findings));
}

#[test]
fn branches_are_inlined() {
    let text = "root {
    sequence {
        branch [Grab]
        action [ThrowAway, \"cup\", \"trash_can\", \"trash_area\"]
        branch [Grab]
        branch [Missing]
    }
}
root [Grab] {
    action [PickUp, \"cup_1\", \"table\", \"table_area\"]
}
";
    // mistreevous rejects a branch to a missing root at parse time; build the same shape without it.
    let ok = text.replace("        branch [Missing]\n", "");
    let findings = check(&ok);
    assert!(findings.is_empty(), "{}", show(&findings));

    let mut tree = mdsl::parse(&ok).unwrap();
    let seq = tree.children(tree.main_root().unwrap())[0];
    let b = tree.alloc(Node::new(NodeKind::Branch {
        reference: "Missing".into(),
    }));
    tree.attach(seq, b);
    let scene = cafe();
    let findings = verify(&tree, &scene.actions, &scene.environment);
    assert_eq!(findings.len(), 1, "{}", show(&findings));
    assert!(findings[0]
        .message
        .contains("there is no root named 'Missing'"));
    assert_eq!(findings[0].line, 0, "a node built in code has no position");
    assert!(findings[0]
        .to_string()
        .starts_with("error: branch [Missing]"));
}

#[test]
fn circular_branches_terminate_and_are_reported() {
    // Built in code: the parser refuses circular references, an editor might not.
    let mut tree = Tree::new();
    let main = tree.alloc(Node::new(NodeKind::Root { name: None }));
    tree.add_root(main);
    let b0 = tree.alloc(Node::new(NodeKind::Branch {
        reference: "A".into(),
    }));
    tree.attach(main, b0);
    let a = tree.alloc(Node::new(NodeKind::Root {
        name: Some("A".into()),
    }));
    tree.add_root(a);
    let seq = tree.alloc(Node::new(NodeKind::Sequence));
    tree.attach(a, seq);
    let pick = tree.alloc(Node::new(NodeKind::Action(Call::new(
        "PickUp",
        vec![
            Arg::Str("cup_1".into()),
            Arg::Str("table".into()),
            Arg::Str("table_area".into()),
        ],
    ))));
    tree.attach(seq, pick);
    let b1 = tree.alloc(Node::new(NodeKind::Branch {
        reference: "A".into(),
    }));
    tree.attach(seq, b1);
    let scene = cafe();
    let findings = verify(&tree, &scene.actions, &scene.environment);
    assert!(
        findings
            .iter()
            .any(|f| f.node == Some(b1) && f.message.contains("circular reference A => A")),
        "{}",
        show(&findings)
    );
}

#[test]
fn loops_and_decorators_terminate() {
    let text = "root {
    repeat {
        selector {
            flip { condition [VisualCheck, \"a cup is on the table\"] }
            sequence {
                action [PickUp, \"cup\", \"table\", \"table_area\"]
                wait [100]
                lotto {
                    action [ThrowAway, \"cup\", \"trash_can\", \"trash_area\"]
                    action [PourIntoBucket, \"cup\", \"bucket\", \"bucket_area\"]
                }
            }
        }
    }
}
";
    let findings = check(text);
    // After PourIntoBucket the cup is still in hand and the next PickUp is of the same cup: fine. After
    // a lotto that poured, the loop continues with the cup in hand, which PickUp accepts.
    assert!(findings.is_empty(), "{}", show(&findings));
    assert!(!verify::has_errors(&findings));
}

#[test]
fn guards_may_abort_at_any_point() {
    let text = "root {
    sequence {
        sequence while(VisualCheck, \"the table has cups\") then succeed {
            action [PickUp, \"cup_1\", \"table\", \"table_area\"]
            action [ThrowAway, \"cup_1\", \"trash_can\", \"trash_area\"]
        }
        action [PickUp, \"cup_2\", \"table\", \"table_area\"]
    }
}
";
    let findings = check(text);
    let f = find(
        &findings,
        7,
        9,
        "the hand may be full (it may hold 'cup_1')",
    );
    assert!(
        f.path
            .iter()
            .any(|s| s.starts_with("guard VisualCheck aborted")),
        "{f}"
    );
}
