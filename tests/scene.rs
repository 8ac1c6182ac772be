//! Scenes: the shipped cafe scene, lossless round trips, validation findings, robustness.

use bt_builder::scene::{
    self, validate, Catalog, Entry, Environment, ObjectState, Relation, Scene, SceneFinding,
    Severity,
};
use serde_json::{json, Value};

fn cafe_dir() -> String {
    format!("{}/scenes/cafe", env!("CARGO_MANIFEST_DIR"))
}

fn env_of(v: Value) -> Environment {
    Environment::from_json_str(&v.to_string()).expect("valid JSON")
}

fn has(findings: &[SceneFinding], sev: Severity, path: &str, text: &str) -> bool {
    findings
        .iter()
        .any(|f| f.severity == sev && f.path == path && f.message.contains(text))
}

fn assert_finding(findings: &[SceneFinding], sev: Severity, path: &str, text: &str) {
    assert!(
        has(findings, sev, path, text),
        "expected {sev} at {path} containing {text:?}; got:\n{}",
        findings
            .iter()
            .map(|f| f.to_string())
            .collect::<Vec<_>>()
            .join("\n")
    );
}

#[test]
fn cafe_scene_loads_with_the_papers_names() {
    let scene = Scene::load_dir(cafe_dir()).expect("cafe scene loads");
    assert_eq!(scene.name, "cafe");
    let env = &scene.environment;
    assert!(!env.wrapped);
    assert_eq!(
        env.location_names(),
        ["table_area", "bucket_area", "trash_area"]
    );
    let table_area = env.location("table_area").unwrap();
    assert_eq!(table_area.position, Some([0.2, 0.2, 0.0]));
    let q = table_area.orientation.unwrap();
    assert!(scene::is_unit(q), "table_area orientation is normalised");
    assert!(
        !scene::is_unit([0.0, 0.0, -0.04, 1.0]),
        "the paper's value is not unit"
    );
    let paper = scene::normalize([0.0, 0.0, -0.04, 1.0]);
    for (a, b) in q.iter().zip(paper) {
        assert!(
            (a - b).abs() < 1e-6,
            "{q:?} is the paper's quaternion normalised"
        );
    }
    assert!(table_area.extra.contains_key("_note"));

    assert!(matches!(env.assets_metadata, Some(Catalog::List(_))));
    assert_eq!(env.asset_names(), ["table", "trash_can", "bucket"]);
    assert_eq!(env.object_names(), ["cup"]);
    let cup = env
        .objects_metadata
        .as_ref()
        .unwrap()
        .metadata("cup")
        .unwrap();
    let right = cup.situations.get("right situation").unwrap();
    assert_eq!(right.grasp_type.as_deref(), Some("power"));
    assert_eq!(right.hand_laterality.as_deref(), Some("right"));
    assert_eq!(right.approach_direction, Some([0.1, 0.5, 0.0]));
    assert_eq!(right.depart_direction, Some([-0.1, 0.0, 0.0]));
    assert_eq!(right.bring_orientation, Some([0.0, 0.0, -0.6, 0.8]));

    assert_eq!(
        env.relations_of("table"),
        [&Relation::with_state(ObjectState::OnSomething, "cup")]
    );
    assert!(env.relations_of("trash_can").is_empty());
    assert_eq!(env.assets_at("table_area"), ["table"]);
    assert_eq!(env.assets_at("trash_area"), ["trash_can"]);
    assert_eq!(env.assets_at("bucket_area"), ["bucket"]);

    let sim = env.sim().expect("simulation extension");
    assert_eq!(env.instance_names(), ["cup_1", "cup_2"]);
    let cup1 = sim.instance("cup_1").unwrap();
    assert_eq!(cup1.type_name.as_deref(), Some("cup"));
    assert_eq!(cup1.asset.as_deref(), Some("table"));
    assert_eq!(cup1.hidden_property("contains_liquid"), Some(&json!(true)));
    assert_eq!(cup1.hidden_property("liquid"), Some(&json!("coffee")));
    let cup2 = sim.instance("cup_2").unwrap();
    assert_eq!(cup2.hidden_property("contains_liquid"), Some(&json!(false)));
    assert_eq!(cup2.hidden_property("stained"), Some(&json!(true)));
    let table = sim.asset("table").unwrap();
    assert_eq!(table.size.unwrap()[2], 0.75, "the table is 0.75 m high");
    assert_eq!(
        cup1.body.position.unwrap()[2],
        0.75,
        "cups stand on the table top"
    );
    for a in ["table", "trash_can", "bucket"] {
        assert!(
            sim.asset(a).and_then(|b| b.size).is_some(),
            "{a} has a size"
        );
    }

    assert_eq!(validate(env), Vec::<SceneFinding>::new());
    assert_eq!(scene.actions.names().len(), 5);
    assert!(scene.tree("clear_cups").is_some());
}

#[test]
fn planner_view_hides_the_simulation() {
    let scene = Scene::load_dir(cafe_dir()).unwrap();
    let view = scene.environment.planner_view();
    let keys: Vec<&String> = view.as_object().unwrap().keys().collect();
    assert_eq!(keys, scene::SECTIONS.iter().collect::<Vec<_>>());
    assert!(!view.to_string().contains("contains_liquid"));
}

#[test]
fn round_trip_preserves_unknown_keys_everywhere() {
    let original = json!({
        "environment": {
            "semantic_map_locations": {
                "table_area": {"position": [0.2, 0.2, 0.0], "orientation": [0, 0, 0, 1], "frame": "map"},
                "odd": {"position": "somewhere", "orientation": [0, 0, 0, 1]}
            },
            "objects_metadata": {
                "cup": {
                    "right situation": {"grasp_type": "power", "nav_position": null, "pour_frame": "todo",
                                        "approach_direction": [1, 2]},
                    "mass_kg": 0.3
                },
                "broken": "not an object"
            },
            "assets_metadata": {
                "table": {"default situation": {"bring_frame": "{find_result}", "TODO": "later"}}
            },
            "asset_object_relations": {"table": ["(on_something)cup", 7, "(open"]},
            "location_asset_relations": {"table_area": ["table"], "nowhere": "table"},
            "future_section": {"anything": [1, 2, 3]}
        },
        "version": 3,
        "simulation": {
            "instances": {"cup_1": {"type": "cup", "asset": "table", "colour": "white",
                                    "hidden": {"contains_liquid": true}, "size": "big"}},
            "assets": {"table": {"shape": "box", "size": [1, 1, 0.75], "material": "wood"}},
            "robot": {"location": "table_area", "battery": 0.9},
            "physics": {"gravity": -9.81}
        }
    });
    let env = env_of(original.clone());
    assert!(env.wrapped);
    assert!(
        scene::same_meaning(&env.to_value(), &original),
        "{}",
        env.to_json_string()
    );
    let again = Environment::from_json_str(&env.to_json_string()).unwrap();
    assert_eq!(again, env);
    assert!(scene::same_meaning(&again.to_value(), &original));
    // Not vacuous: a changed value is noticed.
    let mut changed = original.clone();
    changed["simulation"]["physics"]["gravity"] = json!(-9.8);
    assert!(!scene::same_meaning(&env.to_value(), &changed));
}

#[test]
fn simulation_nested_inside_environment_stays_there() {
    let original = json!({
        "environment": {
            "semantic_map_locations": {"a": {"position": [0, 0, 0], "orientation": [0, 0, 0, 1]}},
            "simulation": {"instances": {}}
        }
    });
    let env = env_of(original.clone());
    assert!(env.simulation_nested);
    assert!(env.sim().is_some());
    assert!(scene::same_meaning(&env.to_value(), &original));
    assert!(env.planner_view().get("simulation").is_none());
}

#[test]
fn save_is_atomic_and_loads_back() {
    let dir = std::env::temp_dir().join(format!("bt_builder_scene_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("environment.json");
    std::fs::write(&path, "old contents").unwrap();
    let scene = Scene::load_dir(cafe_dir()).unwrap();
    scene.environment.save(&path).unwrap();
    let back = Environment::load(&path).unwrap();
    assert_eq!(back, scene.environment);
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        leftovers,
        ["environment.json"],
        "no temporary file left behind"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bare_list_assets_metadata_is_accepted_and_kept() {
    let env = env_of(json!({
        "assets_metadata": ["table", "trash_can", "bucket"],
        "location_asset_relations": {"a": ["table", "trash_can", "bucket"]},
        "semantic_map_locations": {"a": {"position": [0, 0, 0], "orientation": [0, 0, 0, 1]}}
    }));
    assert_eq!(env.asset_names(), ["table", "trash_can", "bucket"]);
    assert!(env.is_asset("bucket"));
    assert!(env
        .assets_metadata
        .as_ref()
        .unwrap()
        .metadata("table")
        .is_none());
    assert_eq!(
        env.to_value()["assets_metadata"],
        json!(["table", "trash_can", "bucket"])
    );
    assert_eq!(validate(&env), Vec::<SceneFinding>::new());

    // The object form of the public sample loads too.
    let env = env_of(
        json!({"assets_metadata": {"table": {"default situation": {"nav_position": null}}}}),
    );
    assert!(matches!(env.assets_metadata, Some(Catalog::Map(_))));
    assert_eq!(env.asset_names(), ["table"]);
}

#[test]
fn relation_prefixes_parse_into_states() {
    let r = Relation::parse("(on_something)cup").unwrap();
    assert_eq!(r.state, Some(ObjectState::OnSomething));
    assert_eq!(r.object, "cup");
    assert_eq!(r.to_string(), "(on_something)cup");
    for (text, state) in [
        ("(inside_something)cookie", ObjectState::InsideSomething),
        ("(inside_hand)cup", ObjectState::InsideHand),
        ("(closed)oven", ObjectState::Closed),
        ("(open)oven", ObjectState::Open),
    ] {
        let r = Relation::parse(text).unwrap();
        assert_eq!(r.state, Some(state));
        assert_eq!(r.to_string(), text);
    }
    let r = Relation::parse("(on_something(table))cup").unwrap();
    assert_eq!(r.state, Some(ObjectState::OnSomething));
    assert_eq!(r.state_arg.as_deref(), Some("table"));
    assert_eq!(r.to_string(), "(on_something(table))cup");
    assert_eq!(Relation::parse("cup").unwrap(), Relation::plain("cup"));
    assert!(Relation::parse("(on_something cup").is_err());
    assert!(Relation::parse("(on_something)").is_err());
    assert!(Relation::parse("()cup").is_err());
}

fn broken_scene() -> Value {
    json!({
        "semantic_map_locations": {
            "table_area": {"position": [0.2, 0.2, 0.0], "orientation": [0, 0, -0.04, 1.0]},
            "bucket_area": {"orientation": [0, 0, 0, 1]},
            "trash_area": {"position": "over there", "orientation": [0, 0, 0, 1]},
            "door": [1, 2, 3]
        },
        "objects_metadata": {
            "cup": {"right situation": {"grasp_type": 5, "bring_orientation": [0, 0, 0.5, 0.5]}}
        },
        "assets_metadata": ["table", "trash_can", "bucket", 42],
        "asset_object_relations": {
            "table": ["(on_something)cup", "(on_something)mug", "(on_something cup", "(floating)cup"],
            "shelf": ["cup"],
            "bucket": "cup"
        },
        "location_asset_relations": {
            "table_area": ["table", "oven"],
            "trash_area": ["trash_can"],
            "garden": ["bucket"]
        },
        "simulation": {
            "instances": {
                "cup_1": {"type": "cup", "asset": "table", "size": [0.08, 0.08, 0]},
                "mug_1": {"type": "mug", "asset": "table"},
                "cup_3": {"type": "cup", "asset": "sofa"},
                "cup_4": {"asset": "table"},
                "cup_5": {"type": "cup", "asset": "bucket", "orientation": [0, 0, 0, 2], "shape": "blob"}
            },
            "assets": {"piano": {"shape": "box"}},
            "robot": {"location": "kitchen", "holding": "cup_9"}
        }
    })
}

#[test]
fn validation_reports_each_kind_of_problem_with_its_path() {
    let env = env_of(broken_scene());
    let f = validate(&env);
    use Severity::{Error, Warning};
    assert_finding(
        &f,
        Error,
        "$.semantic_map_locations.table_area.orientation",
        "not a unit quaternion",
    );
    assert_finding(
        &f,
        Error,
        "$.semantic_map_locations.bucket_area",
        "has no position",
    );
    assert_finding(
        &f,
        Error,
        "$.semantic_map_locations.trash_area.position",
        "expected [x, y, z]",
    );
    assert_finding(
        &f,
        Error,
        "$.semantic_map_locations.door",
        "expected an object",
    );
    assert_finding(
        &f,
        Error,
        "$.objects_metadata.cup[\"right situation\"].grasp_type",
        "expected a string",
    );
    assert_finding(
        &f,
        Error,
        "$.objects_metadata.cup[\"right situation\"].bring_orientation",
        "not a unit quaternion",
    );
    assert_finding(&f, Error, "$.assets_metadata[3]", "expected an asset name");
    assert_finding(&f, Error, "$.asset_object_relations.table[1]", "'mug'");
    assert_finding(&f, Error, "$.asset_object_relations.table[2]", "not closed");
    assert_finding(
        &f,
        Warning,
        "$.asset_object_relations.table[3]",
        "unknown state 'floating'",
    );
    assert_finding(
        &f,
        Error,
        "$.asset_object_relations.shelf",
        "'shelf' is not an asset",
    );
    assert_finding(
        &f,
        Error,
        "$.asset_object_relations.bucket",
        "expected a list",
    );
    assert_finding(
        &f,
        Error,
        "$.location_asset_relations.table_area[1]",
        "'oven' is not an asset",
    );
    assert_finding(
        &f,
        Error,
        "$.location_asset_relations.garden",
        "'garden' is not a location",
    );
    assert_finding(
        &f,
        Error,
        "$.simulation.instances.cup_1.size",
        "must be positive",
    );
    assert_finding(
        &f,
        Error,
        "$.simulation.instances.mug_1.type",
        "unknown type 'mug'",
    );
    assert_finding(
        &f,
        Error,
        "$.simulation.instances.cup_3.asset",
        "unknown asset 'sofa'",
    );
    assert_finding(&f, Error, "$.simulation.instances.cup_4", "has no type");
    assert_finding(
        &f,
        Error,
        "$.simulation.instances.cup_5.orientation",
        "not a unit quaternion",
    );
    assert_finding(
        &f,
        Warning,
        "$.simulation.instances.cup_5.shape",
        "unknown shape 'blob'",
    );
    assert_finding(
        &f,
        Warning,
        "$.simulation.instances.cup_5.asset",
        "does not list 'cup'",
    );
    assert_finding(
        &f,
        Error,
        "$.simulation.assets.piano",
        "'piano' is not an asset",
    );
    assert_finding(
        &f,
        Error,
        "$.simulation.robot.location",
        "'kitchen' is not a location",
    );
    assert_finding(
        &f,
        Error,
        "$.simulation.robot.holding",
        "'cup_9' is not an instance",
    );
    // Nothing valid is reported.
    assert!(!f
        .iter()
        .any(|x| x.path == "$.asset_object_relations.table[0]"));
    assert!(!f
        .iter()
        .any(|x| x.path.starts_with("$.location_asset_relations.trash_area")));
}

#[test]
fn wrapped_files_report_paths_under_environment() {
    let env = env_of(json!({"environment": broken_scene()}));
    assert!(env.wrapped);
    let f = validate(&env);
    assert_finding(
        &f,
        Severity::Error,
        "$.environment.asset_object_relations.table[1]",
        "'mug'",
    );
    // The simulation sits inside "environment" here, so its paths do too.
    assert_finding(
        &f,
        Severity::Error,
        "$.environment.simulation.instances.mug_1.type",
        "unknown type",
    );
}

#[test]
fn wrong_section_types_are_reported_and_kept() {
    let original = json!({"semantic_map_locations": [1, 2], "asset_object_relations": "none"});
    let env = env_of(original.clone());
    assert!(env.semantic_map_locations.is_none());
    let f = validate(&env);
    assert_finding(
        &f,
        Severity::Error,
        "$.semantic_map_locations",
        "found an array",
    );
    assert_finding(
        &f,
        Severity::Error,
        "$.asset_object_relations",
        "found a string",
    );
    assert!(scene::same_meaning(&env.to_value(), &original));

    let original = json!({"environment": 5, "assets_metadata": ["table"]});
    let env = env_of(original.clone());
    assert!(!env.wrapped);
    assert_eq!(env.asset_names(), ["table"]);
    assert_finding(
        &validate(&env),
        Severity::Error,
        "$.environment",
        "found a number",
    );
    assert!(scene::same_meaning(&env.to_value(), &original));
}

#[test]
fn malformed_json_gives_line_and_column() {
    let text =
        "{\n  \"semantic_map_locations\": {\n    \"a\": {\"position\": [0, 0,, 0]}\n  }\n}\n";
    let e = Environment::from_json_str(text).unwrap_err();
    assert_eq!(e.line, 3);
    assert_eq!(e.col, 29, "{e}");
    let e = Environment::from_json_str("{\"a\": 1").unwrap_err();
    assert_eq!(e.line, 1);
    let e = Environment::from_json_str("[1, 2]").unwrap_err();
    assert_eq!((e.line, e.col), (1, 1));
    assert!(e.message.contains("must be a JSON object"));
    let e = Scene::from_strs("x", "{", "{\"Actions\": []}").unwrap_err();
    assert!(e.to_string().starts_with("environment.json:1:"), "{e}");
}

#[test]
fn load_dir_reports_missing_files() {
    let e = Scene::load_dir("/nonexistent/scene").unwrap_err();
    assert!(matches!(e, scene::SceneError::Io { .. }));
}

/// A small deterministic generator, so the garbage is the same on every run.
fn lcg(seed: &mut u64) -> u64 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    *seed >> 33
}

#[test]
fn garbage_never_panics() {
    let mut inputs: Vec<String> = [
        "",
        " ",
        "null",
        "true",
        "42",
        "\"x\"",
        "[]",
        "{}",
        "{\"environment\": 5}",
        "{\"environment\": {\"semantic_map_locations\": null}}",
        "{\"simulation\": [1]}",
        "{\"simulation\": {\"instances\": 5, \"assets\": [], \"robot\": 1}}",
        "{\"objects_metadata\": {\"cup\": {\"s\": {\"bring_orientation\": [0,0,0,0]}}}}",
        "{\"assets_metadata\": [null, {}, []]}",
        "{\"asset_object_relations\": {\"t\": [\"(((\", \"))\", \"()\", \"(a)\", \"\"]}}",
        "\u{0}\u{1}\u{2}",
        "{\"a\":\"\\ud800\"}",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    inputs.push("[".repeat(10_000));
    inputs.push(format!("{}1{}", "{\"a\":".repeat(5000), "}".repeat(5000)));
    let cafe = std::fs::read_to_string(format!("{}/environment.json", cafe_dir())).unwrap();
    let mut seed = 7u64;
    for _ in 0..300 {
        let mut bytes = cafe.clone().into_bytes();
        let cut = (lcg(&mut seed) as usize) % bytes.len();
        if lcg(&mut seed).is_multiple_of(2) {
            bytes.truncate(cut);
        } else {
            bytes[cut] = b"{}[]\",:0a-"[(lcg(&mut seed) % 10) as usize];
        }
        inputs.push(String::from_utf8_lossy(&bytes).into_owned());
    }
    for text in &inputs {
        if let Ok(env) = Environment::from_json_str(text) {
            let _ = validate(&env);
            let _ = env.to_json_string();
            let _ = env.planner_view();
        }
    }
}

#[test]
fn entries_of_wrong_type_are_kept_as_invalid() {
    let env = env_of(json!({"location_asset_relations": {"a": ["table", 3]}}));
    let list = env
        .location_asset_relations
        .as_ref()
        .unwrap()
        .get("a")
        .unwrap()
        .valid()
        .unwrap();
    assert_eq!(list[0], Entry::Valid("table".to_string()));
    assert_eq!(list[1], Entry::Invalid(json!(3)));
    assert_eq!(env.assets_at("a"), ["table"]);
}
