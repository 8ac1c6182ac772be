//! Structured scene edits (`bt_builder::scene` edit functions) and the egui scene editor widget.

use bt_builder::scene::{
    self, validate, Catalog, Environment, ObjectState, Relation, SceneFinding, Severity,
};
use bt_builder::ui::scene_editor::{self, SceneEditorState, Section};
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use serde_json::{json, Value};
use std::cell::RefCell;
use std::rc::Rc;

const IDENTITY: [f64; 4] = [0.0, 0.0, 0.0, 1.0];

/// A wrapped environment with object-form catalogs, a state argument, a robot start location and members
/// the model does not know, at every level.
fn fixture() -> Environment {
    let v = json!({
        "environment": {
            "semantic_map_locations": {
                "table_area": {"position": [0.2, 0.2, 0.0], "orientation": [0, 0, 0, 1], "_note": "keep me"},
                "shelf_area": {"position": [1.0, -1.0, 0.0], "orientation": [0, 0, 0.6, 0.8]}
            },
            "objects_metadata": {
                "cup": {"right situation": {"grasp_type": "power", "hand_laterality": "right"}},
                "lid": {}
            },
            "assets_metadata": {"table": {"custom": 1}, "shelf": {}},
            "asset_object_relations": {
                "table": ["(on_something)cup", "lid"],
                "shelf": ["(on_something(table))cup"]
            },
            "location_asset_relations": {
                "table_area": ["table"],
                "shelf_area": ["shelf", "table"]
            },
            "x_custom": {"keep": true}
        },
        "simulation": {
            "assets": {
                "table": {"position": [0.8, 0.2, 0.0], "orientation": [0, 0, 0, 1], "shape": "box", "size": [0.6, 1.0, 0.75]},
                "shelf": {"position": [1.5, -1.0, 0.0], "orientation": [0, 0, 0, 1], "shape": "box", "size": [0.4, 0.8, 1.2], "x_body": "kept"}
            },
            "instances": {
                "cup_1": {
                    "type": "cup", "asset": "table", "state": "on_something",
                    "position": [0.7, 0.1, 0.75], "orientation": [0, 0, 0, 1],
                    "shape": "cylinder", "size": [0.08, 0.08, 0.1],
                    "hidden": {"contains_liquid": true, "liquid": "coffee", "stained": false}
                }
            },
            "robot": {"location": "table_area"},
            "x_sim": 5
        },
        "x_outer": "kept"
    });
    Environment::from_json_str(&v.to_string()).expect("fixture parses")
}

fn cafe() -> Environment {
    Environment::from_json_str(bt_builder::scene::builtin::BUILTIN_SCENES[0].environment)
        .expect("cafe parses")
}

fn value(env: &Environment) -> Value {
    env.to_value()
}

fn show(findings: &[SceneFinding]) -> String {
    findings
        .iter()
        .map(|f| f.to_string())
        .collect::<Vec<_>>()
        .join("\n")
}

fn assert_clean(env: &Environment) {
    let f = validate(env);
    assert!(f.is_empty(), "expected no findings, got:\n{}", show(&f));
}

fn assert_no_errors(env: &Environment) {
    let f: Vec<SceneFinding> = validate(env)
        .into_iter()
        .filter(|f| f.severity == Severity::Error)
        .collect();
    assert!(f.is_empty(), "expected no errors, got:\n{}", show(&f));
}

/// Runs an edit that must be refused: checks the message and that nothing changed, byte for byte.
fn refused(
    env: &mut Environment,
    what: &str,
    mentions: &str,
    edit: impl FnOnce(&mut Environment) -> Result<(), String>,
) {
    let before = env.to_json_string();
    let e = edit(env).expect_err(&format!("{what} must be refused"));
    assert!(
        e.contains(mentions),
        "{what}: the message {e:?} should mention {mentions:?}"
    );
    assert_eq!(
        env.to_json_string(),
        before,
        "{what} changed the environment"
    );
}

fn keys(v: &Value) -> Vec<&str> {
    v.as_object()
        .expect("an object")
        .keys()
        .map(String::as_str)
        .collect()
}

#[test]
fn the_fixture_validates_clean() {
    assert_clean(&fixture());
    assert_clean(&cafe());
}

#[test]
fn renaming_a_location_renames_it_everywhere_in_place() {
    let mut env = fixture();
    scene::rename_location(&mut env, "table_area", "counter_area").unwrap();
    assert_eq!(env.location_names(), ["counter_area", "shelf_area"]);
    let v = value(&env);
    let e = &v["environment"];
    assert_eq!(
        e["semantic_map_locations"]["counter_area"]["_note"],
        "keep me"
    );
    assert_eq!(
        keys(&e["location_asset_relations"]),
        ["counter_area", "shelf_area"]
    );
    assert_eq!(
        e["location_asset_relations"]["counter_area"],
        json!(["table"])
    );
    assert_eq!(v["simulation"]["robot"]["location"], "counter_area");
    assert!(!env.to_json_string().contains("\"table_area\""));
    assert_clean(&env);
    // Renaming to itself changes nothing; unknown members are all still there.
    let before = env.to_json_string();
    scene::rename_location(&mut env, "counter_area", "counter_area").unwrap();
    assert_eq!(env.to_json_string(), before);
    assert_eq!(e["x_custom"], json!({"keep": true}));
    assert_eq!(v["x_outer"], "kept");
    assert_eq!(v["simulation"]["x_sim"], 5);
}

#[test]
fn renaming_an_asset_renames_it_everywhere_in_place() {
    let mut env = fixture();
    scene::rename_asset(&mut env, "table", "desk").unwrap();
    assert_eq!(env.asset_names(), ["desk", "shelf"]);
    let v = value(&env);
    let e = &v["environment"];
    assert_eq!(e["assets_metadata"]["desk"], json!({"custom": 1}));
    assert_eq!(keys(&e["asset_object_relations"]), ["desk", "shelf"]);
    assert_eq!(
        e["asset_object_relations"]["desk"],
        json!(["(on_something)cup", "lid"])
    );
    assert_eq!(
        e["asset_object_relations"]["shelf"],
        json!(["(on_something(desk))cup"]),
        "a state argument naming the asset is renamed too"
    );
    assert_eq!(e["location_asset_relations"]["table_area"], json!(["desk"]));
    assert_eq!(
        e["location_asset_relations"]["shelf_area"],
        json!(["shelf", "desk"])
    );
    assert_eq!(keys(&v["simulation"]["assets"]), ["desk", "shelf"]);
    assert_eq!(v["simulation"]["instances"]["cup_1"]["asset"], "desk");
    assert!(!env.to_json_string().contains("\"table\""));
    assert_clean(&env);

    // The paper's list form stays a list, the name in its place.
    let mut env = cafe();
    scene::rename_asset(&mut env, "trash_can", "bin").unwrap();
    assert!(matches!(env.assets_metadata, Some(Catalog::List(_))));
    assert_eq!(env.asset_names(), ["table", "bin", "bucket"]);
    assert_eq!(env.locations_of_asset("bin"), ["trash_area"]);
    assert!(env.sim().unwrap().asset("bin").is_some());
    assert_clean(&env);
}

#[test]
fn renaming_an_object_type_keeps_states_and_instances_consistent() {
    let mut env = fixture();
    scene::rename_object_type(&mut env, "cup", "mug").unwrap();
    assert_eq!(env.object_names(), ["mug", "lid"]);
    let v = value(&env);
    let e = &v["environment"];
    assert_eq!(
        e["objects_metadata"]["mug"]["right situation"]["grasp_type"],
        "power"
    );
    assert_eq!(
        e["asset_object_relations"]["table"],
        json!(["(on_something)mug", "lid"])
    );
    assert_eq!(
        e["asset_object_relations"]["shelf"],
        json!(["(on_something(table))mug"])
    );
    assert_eq!(v["simulation"]["instances"]["cup_1"]["type"], "mug");
    assert_eq!(
        env.relations_of("table")[0],
        &Relation::with_state(ObjectState::OnSomething, "mug")
    );
    assert_clean(&env);

    let mut env = cafe();
    scene::rename_object_type(&mut env, "cup", "mug").unwrap();
    assert_eq!(
        value(&env)["asset_object_relations"]["table"],
        json!(["(on_something)mug"])
    );
    assert_eq!(env.instance_type("cup_2"), Some("mug"));
    assert_clean(&env);
}

#[test]
fn removing_cleans_every_reference() {
    // A location: its relations go with it.
    let mut env = fixture();
    scene::remove_location(&mut env, "shelf_area").unwrap();
    assert_eq!(env.location_names(), ["table_area"]);
    let v = value(&env);
    assert_eq!(
        keys(&v["environment"]["location_asset_relations"]),
        ["table_area"]
    );
    assert_no_errors(&env);

    // An asset nothing starts on: catalog, both relation tables, simulation body.
    let mut env = fixture();
    scene::remove_asset(&mut env, "shelf").unwrap();
    assert_eq!(env.asset_names(), ["table"]);
    let v = value(&env);
    let e = &v["environment"];
    assert_eq!(keys(&e["asset_object_relations"]), ["table"]);
    assert_eq!(
        e["location_asset_relations"]["shelf_area"],
        json!(["table"])
    );
    assert_eq!(keys(&v["simulation"]["assets"]), ["table"]);
    assert_clean(&env);

    // An asset named in another asset's list goes from that list too.
    let mut env = cafe();
    scene::relate_object_to_asset(&mut env, "table", "bucket", Some(ObjectState::OnSomething))
        .unwrap();
    scene::remove_asset(&mut env, "bucket").unwrap();
    assert_eq!(
        value(&env)["asset_object_relations"]["table"],
        json!(["(on_something)cup"])
    );
    assert!(env
        .location_asset_relations
        .as_ref()
        .unwrap()
        .get("bucket_area")
        .is_some());
    assert_eq!(env.assets_at("bucket_area"), Vec::<&str>::new());
    assert_no_errors(&env);

    // An object type without instances: its relation entries go.
    let mut env = fixture();
    scene::remove_object_type(&mut env, "lid").unwrap();
    assert_eq!(env.object_names(), ["cup"]);
    assert_eq!(
        value(&env)["environment"]["asset_object_relations"]["table"],
        json!(["(on_something)cup"])
    );
    assert_clean(&env);
}

#[test]
fn removals_that_would_leave_dangling_references_are_refused() {
    let mut env = fixture();
    refused(
        &mut env,
        "removing an asset an instance starts on",
        "cup_1",
        |e| scene::remove_asset(e, "table"),
    );
    refused(&mut env, "removing a type with instances", "cup_1", |e| {
        scene::remove_object_type(e, "cup")
    });
    refused(&mut env, "removing the robot's start", "robot", |e| {
        scene::remove_location(e, "table_area")
    });
    // Moving the instance and the robot first makes them possible.
    scene::set_instance_asset(&mut env, "cup_1", "shelf").unwrap();
    scene::remove_asset(&mut env, "table").unwrap();
    scene::set_robot_location(&mut env, Some("shelf_area")).unwrap();
    scene::remove_location(&mut env, "table_area").unwrap();
    assert_eq!(env.location_names(), ["shelf_area"]);
    assert_eq!(
        env.sim()
            .unwrap()
            .robot_start()
            .unwrap()
            .location
            .as_deref(),
        Some("shelf_area")
    );
    // The state argument that named the removed asset is dropped, the relation kept.
    assert_eq!(
        value(&env)["environment"]["asset_object_relations"]["shelf"],
        json!(["(on_something)cup"])
    );
    assert_no_errors(&env);
}

#[test]
fn refused_edits_leave_the_environment_byte_identical() {
    let mut env = fixture();
    let o = IDENTITY;
    refused(&mut env, "an empty name", "empty", |e| {
        scene::add_location(e, "", [0.0; 3], o)
    });
    refused(&mut env, "a name with a space", "space", |e| {
        scene::add_location(e, "two words", [0.0; 3], o)
    });
    refused(&mut env, "a name with brackets", "'('", |e| {
        scene::add_object_type(e, "cup(1)")
    });
    refused(
        &mut env,
        "a name starting with a digit",
        "start with",
        |e| scene::add_asset(e, "9lives"),
    );
    refused(
        &mut env,
        "a duplicate location",
        "already a location",
        |e| scene::add_location(e, "shelf_area", [0.0; 3], o),
    );
    refused(
        &mut env,
        "renaming onto another location",
        "shelf_area",
        |e| scene::rename_location(e, "table_area", "shelf_area"),
    );
    refused(
        &mut env,
        "renaming a location that is not there",
        "nowhere",
        |e| scene::rename_location(e, "nowhere", "somewhere"),
    );
    refused(
        &mut env,
        "an asset named like an object type",
        "object type",
        |e| scene::add_asset(e, "cup"),
    );
    refused(
        &mut env,
        "an object type named like an asset",
        "asset",
        |e| scene::add_object_type(e, "table"),
    );
    refused(
        &mut env,
        "an object type named like an instance",
        "instance",
        |e| scene::rename_object_type(e, "lid", "cup_1"),
    );
    refused(&mut env, "renaming an asset onto another", "shelf", |e| {
        scene::rename_asset(e, "table", "shelf")
    });
    refused(&mut env, "a bad new asset name", "space", |e| {
        scene::rename_asset(e, "table", "big table")
    });
    refused(&mut env, "relating an unknown asset", "dumpster", |e| {
        scene::relate_asset_to_location(e, "table_area", "dumpster")
    });
    refused(&mut env, "relating twice", "already", |e| {
        scene::relate_asset_to_location(e, "table_area", "table")
    });
    refused(&mut env, "relating an unknown object", "saucer", |e| {
        scene::relate_object_to_asset(e, "table", "saucer", None)
    });
    refused(
        &mut env,
        "relating an object twice",
        "(on_something)cup",
        |e| scene::relate_object_to_asset(e, "table", "cup", Some(ObjectState::InsideSomething)),
    );
    refused(&mut env, "an unknown state", "unknown state", |e| {
        scene::relate_object_to_asset(e, "shelf", "lid", Some(ObjectState::Other("x".into())))
    });
    refused(&mut env, "unrelating what is not listed", "lid", |e| {
        scene::unrelate_object_from_asset(e, "shelf", "lid")
    });
    refused(
        &mut env,
        "unrelating an asset not at the location",
        "shelf",
        |e| scene::unrelate_asset_from_location(e, "table_area", "shelf"),
    );
    refused(&mut env, "a non-unit quaternion", "unit quaternion", |e| {
        scene::set_location_pose(e, "table_area", [0.0; 3], [0.0, 0.0, -0.04, 1.0])
    });
    refused(&mut env, "a position that is not a number", "finite", |e| {
        scene::set_location_pose(e, "table_area", [f64::NAN, 0.0, 0.0], o)
    });
    refused(&mut env, "a pose for an unknown location", "nowhere", |e| {
        scene::set_location_pose(e, "nowhere", [0.0; 3], o)
    });
    refused(&mut env, "moving an unknown instance", "cup_9", |e| {
        scene::set_instance_pose(e, "cup_9", [0.0; 3])
    });
    refused(&mut env, "an infinite instance position", "finite", |e| {
        scene::set_instance_pose(e, "cup_1", [0.0, f64::INFINITY, 0.0])
    });
    refused(&mut env, "a hidden property without a name", "name", |e| {
        scene::set_instance_hidden(e, "cup_1", " ", json!(true))
    });
    refused(&mut env, "a null hidden property", "null", |e| {
        scene::set_instance_hidden(e, "cup_1", "stained", Value::Null)
    });
    refused(
        &mut env,
        "removing a hidden property that is not there",
        "dusty",
        |e| scene::remove_instance_hidden(e, "cup_1", "dusty"),
    );
    refused(&mut env, "an unknown instance type", "plate", |e| {
        scene::set_instance_type(e, "cup_1", "plate")
    });
    refused(&mut env, "an unknown start asset", "sofa", |e| {
        scene::set_instance_asset(e, "cup_1", "sofa")
    });
    refused(
        &mut env,
        "the robot at an unknown location",
        "nowhere",
        |e| scene::set_robot_location(e, Some("nowhere")),
    );
    assert_clean(&env);
}

#[test]
fn adding_keeps_the_catalog_form_and_appends_in_order() {
    let mut env = cafe();
    scene::add_asset(&mut env, "counter").unwrap();
    assert!(matches!(env.assets_metadata, Some(Catalog::List(_))));
    assert_eq!(
        env.asset_names(),
        ["table", "trash_can", "bucket", "counter"]
    );
    scene::add_location(&mut env, "counter_area", [1.0, 2.0, 0.0], IDENTITY).unwrap();
    scene::relate_asset_to_location(&mut env, "counter_area", "counter").unwrap();
    scene::add_object_type(&mut env, "saucer").unwrap();
    scene::relate_object_to_asset(
        &mut env,
        "counter",
        "saucer",
        Some(ObjectState::OnSomething),
    )
    .unwrap();
    let v = value(&env);
    assert_eq!(
        v["assets_metadata"],
        json!(["table", "trash_can", "bucket", "counter"])
    );
    assert_eq!(keys(&v["objects_metadata"]), ["cup", "saucer"]);
    assert_eq!(v["objects_metadata"]["saucer"], json!({}));
    assert_eq!(
        v["semantic_map_locations"]["counter_area"],
        json!({"position": [1, 2, 0], "orientation": [0, 0, 0, 1]})
    );
    assert_eq!(
        v["location_asset_relations"]["counter_area"],
        json!(["counter"])
    );
    assert_eq!(
        v["asset_object_relations"]["counter"],
        json!(["(on_something)saucer"])
    );
    assert_clean(&env);
    // Unrelating leaves an empty list, as the paper writes empty assets.
    scene::unrelate_object_from_asset(&mut env, "counter", "saucer").unwrap();
    assert_eq!(value(&env)["asset_object_relations"]["counter"], json!([]));
    scene::unrelate_asset_from_location(&mut env, "counter_area", "counter").unwrap();
    assert_eq!(
        value(&env)["location_asset_relations"]["counter_area"],
        json!([])
    );

    // Sections a file leaves out are created by the first edit that needs them.
    let mut env = Environment::default();
    scene::add_location(&mut env, "here", [0.0; 3], IDENTITY).unwrap();
    scene::add_asset(&mut env, "box").unwrap();
    scene::relate_asset_to_location(&mut env, "here", "box").unwrap();
    scene::relate_object_to_asset(&mut env, "box", "box", Some(ObjectState::Closed)).unwrap();
    let v = value(&env);
    assert_eq!(v["assets_metadata"], json!({"box": {}}));
    assert_eq!(v["asset_object_relations"], json!({"box": ["(closed)box"]}));
    assert_eq!(v["location_asset_relations"], json!({"here": ["box"]}));
    assert_clean(&env);
}

#[test]
fn poses_and_hidden_properties_change_in_place() {
    let mut env = fixture();
    let q = scene::quat_of_yaw(std::f64::consts::FRAC_PI_2);
    assert!(scene::is_unit(q));
    assert!((scene::yaw_of(q) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    assert!((scene::yaw_of([0.0, 0.0, -0.04, 1.0]) + 0.08).abs() < 1e-3);
    scene::set_location_pose(&mut env, "table_area", [0.5, 0.25, 0.0], q).unwrap();
    let loc = env.location("table_area").unwrap();
    assert_eq!(loc.position, Some([0.5, 0.25, 0.0]));
    assert_eq!(loc.orientation, Some(q));
    assert!(loc.extra.contains_key("_note"), "other members are kept");

    scene::set_instance_pose(&mut env, "cup_1", [0.75, 0.0, 0.75]).unwrap();
    scene::set_instance_hidden(&mut env, "cup_1", "liquid", json!("tea")).unwrap();
    scene::set_instance_hidden(&mut env, "cup_1", "contains_liquid", json!(false)).unwrap();
    scene::set_instance_hidden(&mut env, "cup_1", "liquid_litres", json!(0.1)).unwrap();
    scene::remove_instance_hidden(&mut env, "cup_1", "stained").unwrap();
    let v = value(&env);
    let cup = &v["simulation"]["instances"]["cup_1"];
    assert_eq!(cup["position"], json!([0.75, 0, 0.75]));
    assert_eq!(
        keys(&cup["hidden"]),
        ["contains_liquid", "liquid", "liquid_litres"]
    );
    assert_eq!(
        cup["hidden"],
        json!({"contains_liquid": false, "liquid": "tea", "liquid_litres": 0.1})
    );
    assert_clean(&env);

    assert_eq!(scene::hidden_value_from_text("true"), json!(true));
    assert_eq!(scene::hidden_value_from_text(" false "), json!(false));
    assert_eq!(scene::hidden_value_from_text("0.25"), json!(0.25));
    assert_eq!(scene::hidden_value_from_text("3"), json!(3));
    assert_eq!(scene::hidden_value_from_text("coffee"), json!("coffee"));
    assert_eq!(scene::hidden_value_from_text("NaN"), json!("NaN"));
    assert_eq!(scene::hidden_value_text(&json!("tea")), "tea");
    assert_eq!(scene::hidden_value_text(&json!(0.5)), "0.5");
}

#[test]
fn edits_survive_a_save_and_load() {
    let mut env = fixture();
    scene::rename_location(&mut env, "table_area", "counter_area").unwrap();
    scene::rename_asset(&mut env, "table", "desk").unwrap();
    scene::rename_object_type(&mut env, "cup", "mug").unwrap();
    scene::add_asset(&mut env, "tray").unwrap();
    scene::relate_asset_to_location(&mut env, "counter_area", "tray").unwrap();
    scene::relate_object_to_asset(&mut env, "tray", "lid", None).unwrap();
    scene::set_location_pose(
        &mut env,
        "shelf_area",
        [1.0, -1.25, 0.0],
        scene::quat_of_yaw(0.3),
    )
    .unwrap();
    scene::set_instance_pose(&mut env, "cup_1", [0.7, 0.12, 0.75]).unwrap();
    scene::set_instance_hidden(&mut env, "cup_1", "stained", json!(true)).unwrap();
    assert_clean(&env);

    let text = env.to_json_string();
    let again = Environment::from_json_str(&text).unwrap();
    assert_eq!(again, env, "the text reads back to the same environment");
    assert_eq!(again.to_json_string(), text);

    let dir = std::env::temp_dir().join(format!("bt_scene_edit_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("environment.json");
    env.save(&path).unwrap();
    let loaded = Environment::load(&path).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(loaded, env);
    assert!(loaded.wrapped, "the wrapped form is kept");
    assert_eq!(loaded.to_value()["x_outer"], "kept");
    assert_clean(&loaded);
}

#[test]
fn findings_are_matched_to_sections_by_path() {
    let cases = [
        (
            "$.semantic_map_locations.a.orientation",
            Some(Section::Locations),
        ),
        (
            "$.environment.location_asset_relations.a[0]",
            Some(Section::Locations),
        ),
        ("$.simulation.robot.location", Some(Section::Locations)),
        ("$.objects_metadata.cup", Some(Section::Objects)),
        ("$.simulation.instances.cup_1.type", Some(Section::Objects)),
        (
            "$.environment.simulation.instances[\"a b\"]",
            Some(Section::Objects),
        ),
        ("$.assets_metadata[2]", Some(Section::Assets)),
        (
            "$.environment.asset_object_relations.table[0]",
            Some(Section::Assets),
        ),
        ("$.simulation.assets.table.size", Some(Section::Assets)),
        ("$.environment", None),
        ("$.simulation", None),
        ("$.semantic_map_locations_extra", None),
    ];
    for (path, want) in cases {
        assert_eq!(Section::of_path(path), want, "{path}");
    }
}

// ---------------------------------------------------------------------------------------------------
// The widget, driven headless.

type Changes = Rc<RefCell<Vec<String>>>;

fn editor(env: Environment) -> (Harness<'static, (Environment, SceneEditorState)>, Changes) {
    let changes: Changes = Rc::default();
    let log = changes.clone();
    let mut h = Harness::builder()
        .with_size([900.0, 2400.0])
        .build_ui_state(
            move |ui, s: &mut (Environment, SceneEditorState)| {
                if let Some(c) = scene_editor::show(ui, &mut s.0, &mut s.1) {
                    log.borrow_mut().push(c);
                }
            },
            (env, SceneEditorState::new()),
        );
    // Objects and Assets start collapsed: open them.
    h.get_by_label_contains("Objects (").click();
    h.run_steps(1);
    h.get_by_label_contains("Assets (").click();
    h.run();
    (h, changes)
}

/// The single-line text field showing `text` (not its text run, which has the same value).
fn field<'h>(
    h: &'h Harness<'static, (Environment, SceneEditorState)>,
    text: &str,
) -> egui_kittest::Node<'h> {
    let text = text.to_string();
    h.get_by(move |n| {
        n.role() == egui::accesskit::Role::TextInput && n.value().as_deref() == Some(text.as_str())
    })
}

/// Focuses the text field showing `old`, replaces its text with `new` and presses Enter.
fn retype(h: &mut Harness<'static, (Environment, SceneEditorState)>, old: &str, new: &str) {
    field(h, old).focus();
    h.run_steps(1);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.run_steps(1);
    field(h, old).type_text(new);
    h.run_steps(1);
    h.key_press(egui::Key::Enter);
    h.run_steps(2);
}

#[test]
fn typing_a_new_location_name_and_enter_renames_it_everywhere() {
    let (mut h, changes) = editor(cafe());
    h.run_steps(2);
    h.get_by_label_contains("Locations (3)");
    h.get_by_label_contains("Objects (1)");
    h.get_by_label_contains("Assets (3)");
    assert!(changes.borrow().is_empty(), "drawing alone changes nothing");
    retype(&mut h, "table_area", "counter_area");
    let env = &h.state().0;
    assert_eq!(
        env.location_names(),
        ["counter_area", "bucket_area", "trash_area"]
    );
    assert_eq!(env.assets_at("counter_area"), ["table"]);
    assert!(!env.to_json_string().contains("\"table_area\""));
    assert_clean(env);
    assert_eq!(
        changes.borrow().as_slice(),
        ["Renamed location 'table_area' to 'counter_area'"]
    );
    field(&h, "counter_area");
}

#[test]
fn a_refused_rename_is_shown_in_red_and_changes_nothing() {
    let (mut h, changes) = editor(cafe());
    h.run_steps(2);
    let before = h.state().0.to_json_string();
    retype(&mut h, "trash_can", "bucket");
    assert_eq!(h.state().0.to_json_string(), before);
    assert!(changes.borrow().is_empty());
    let e = h.state().1.error().expect("an error").to_string();
    assert!(e.contains("already an asset"), "{e}");
    h.get_by_label_contains("Refused: 'bucket' is already an asset");
    // The field shows the old name again.
    field(&h, "trash_can");
    // The next edit that succeeds clears the message.
    retype(&mut h, "trash_can", "bin");
    assert!(h.state().1.error().is_none());
    assert_eq!(h.state().0.asset_names(), ["table", "bin", "bucket"]);
    assert!(h.query_by_label_contains("Refused").is_none());
}

#[test]
fn add_rows_and_chips_edit_through_the_core() {
    let (mut h, changes) = editor(cafe());
    h.run_steps(2);
    // Add a location by name.
    h.get_by_label("+ add location").click();
    h.run_steps(2);
    assert!(
        h.state().1.error().is_some_and(|e| e.contains("empty")),
        "an empty name is refused"
    );
    assert_eq!(h.state().0.location_names().len(), 3);
    let hint =
        |n: &egui_kittest::kittest::AccessKitNode<'_>| n.placeholder() == Some("new location name");
    h.get_by(hint).focus();
    h.run_steps(1);
    h.get_by(hint).type_text("counter_area");
    h.run_steps(1);
    h.get_by_label("+ add location").click();
    h.run_steps(2);
    let env = &h.state().0;
    assert_eq!(
        env.location_names(),
        ["table_area", "bucket_area", "trash_area", "counter_area"]
    );
    assert_eq!(
        env.location("counter_area").unwrap().orientation,
        Some(IDENTITY)
    );
    assert!(h.state().1.error().is_none());
    // Remove the table from its location with its chip.
    h.get_by_label("table ✖").click();
    h.run_steps(2);
    assert!(h.state().0.assets_at("table_area").is_empty());
    assert_eq!(
        changes.borrow().as_slice(),
        [
            "Added location 'counter_area'",
            "Removed asset 'table' from location 'table_area'"
        ]
    );
    // The validation finding this causes shows under the Assets section.
    h.get_by_label_contains("asset 'table' is at no location");
    h.get_by_label_contains("Assets (3) · 1 finding");
    // A hidden boolean toggles with its checkbox.
    h.get_all_by_label("stained").next().unwrap().click();
    h.run_steps(2);
    assert_eq!(
        h.state()
            .0
            .sim()
            .unwrap()
            .instance("cup_1")
            .unwrap()
            .hidden_property("stained"),
        Some(&json!(true))
    );
}

#[test]
fn dragging_a_position_changes_the_scene_once_when_released() {
    let (mut h, changes) = editor(cafe());
    h.run_steps(2);
    let before = h.state().0.location("table_area").unwrap().clone();
    // The first spin button is table_area's x.
    let rect = h
        .get_all_by_role(egui::accesskit::Role::SpinButton)
        .next()
        .expect("a drag value")
        .rect();
    let start = rect.center();
    h.hover_at(start);
    h.run_steps(1);
    h.drag_at(start);
    h.run_steps(1);
    for i in 1..=5 {
        h.hover_at(start + egui::vec2(10.0 * i as f32, 0.0));
        h.run_steps(1);
    }
    assert_eq!(
        h.state().0.location("table_area"),
        Some(&before),
        "nothing changes while dragging"
    );
    assert!(changes.borrow().is_empty());
    h.drop_at(start + egui::vec2(50.0, 0.0));
    h.run_steps(2);
    let after = h.state().0.location("table_area").unwrap();
    let x = after.position.unwrap()[0];
    assert!(x > before.position.unwrap()[0], "x grew: {x}");
    assert_eq!(after.position.unwrap()[1..], before.position.unwrap()[1..]);
    assert_eq!(
        after.orientation, before.orientation,
        "the orientation is kept exactly when only the position changes"
    );
    assert_eq!(after.extra, before.extra);
    assert_eq!(changes.borrow().as_slice(), ["Moved location 'table_area'"]);
    assert_clean(&h.state().0);
}

#[test]
fn the_apps_scene_panel_applies_widget_edits_and_rebuilds() {
    use bt_builder::ui::{BtApp, StartOptions};
    let mut h = Harness::builder()
        .with_size([1600.0, 960.0])
        .build_eframe(|cc| {
            BtApp::new(
                cc,
                StartOptions {
                    no_session: true,
                    ..Default::default()
                },
            )
        });
    h.run_steps(2);
    h.get_by_label("Scene").click();
    h.run_steps(2);
    h.get_by_label_contains("Assets (3)").click();
    h.run_steps(2);
    let in_field = |n: &egui_kittest::kittest::AccessKitNode<'_>| {
        n.role() == egui::accesskit::Role::TextInput && n.value().as_deref() == Some("trash_can")
    };
    h.get_by(in_field).focus();
    h.run_steps(1);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.run_steps(1);
    h.get_by(in_field).type_text("bin");
    h.run_steps(1);
    h.key_press(egui::Key::Enter);
    h.run_steps(3);
    let doc = h.state().document();
    assert_eq!(
        doc.scene.environment.asset_names(),
        ["table", "bin", "bucket"]
    );
    assert_eq!(doc.scene.environment.assets_at("trash_area"), ["bin"]);
    assert!(
        doc.scene_findings.is_empty(),
        "re-validated: {:?}",
        doc.scene_findings
    );
    assert!(h.state().run_state().is_some(), "the world was rebuilt");
    assert!(h.state_mut().scene_json_mut().contains("\"bin\""));
    h.get_by_label_contains("Scene: Renamed asset 'trash_can' to 'bin'");
}
