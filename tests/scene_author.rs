//! Building scenes (issue "Scene authoring in 3D", parts 3 and 4): the palette's assets and objects, new
//! scenes, duplicate / delete / rename, and the checks a run would hit (layout, the arm's reach), in the
//! library, in `bt-builder check` and in the app (pointer events).

use crate::support::app::{app_with, no_session};
use bt_builder::appcore::Command;
use bt_builder::scene::{
    self, builtin, layout_findings, validate, DuplicateKind, Environment, ObjectState, Scene,
    Severity,
};
use bt_builder::sim::{reach_findings, Setup, World};
use bt_builder::ui::scene_view::SceneItem;
use serde_json::Map;
use std::path::Path;

fn cafe() -> Scene {
    builtin::demo_scene()
}

fn errors(env: &Environment) -> Vec<String> {
    validate(env)
        .into_iter()
        .filter(|f| f.severity == Severity::Error)
        .map(|f| f.to_string())
        .collect()
}

fn builds(scene: &Scene, env: &Environment) {
    let s = Setup::with_cafe_bot(env.clone(), scene.actions.clone()).expect("setup");
    World::build(&s.env, s.robot.clone(), &s.skills).expect("the simulator builds the world");
}

fn body(env: &Environment, name: &str) -> scene::Body {
    env.sim()
        .and_then(|s| s.asset(name))
        .cloned()
        .unwrap_or_else(|| panic!("no body for {name}"))
}

#[test]
fn the_palette_holds_the_things_scene_authors_ask_for() {
    assert_eq!(scene::palette_error(), None);
    let p = scene::palette();
    let ids = |ts: &[scene::Template]| ts.iter().map(|t| t.id.clone()).collect::<Vec<_>>();
    assert_eq!(
        ids(&p.assets),
        ["box", "table", "open_container", "cabinet"]
    );
    assert_eq!(ids(&p.objects), ["cup", "bottle", "cloth", "cookie"]);
    assert!(p.asset("open_container").unwrap().container);
    let cab = p.asset("cabinet").unwrap();
    assert!(cab.container && cab.openable, "a cabinet has a door");
}

#[test]
fn every_palette_asset_added_at_a_location_stands_in_front_of_it_and_builds() {
    let scene = cafe();
    for t in &scene::palette().assets {
        let mut env = scene.environment.clone();
        let before = env.to_json_string();
        let name = scene::add_asset_at(&mut env, t, Some("trash_area"), t.size).expect("added");
        assert_ne!(env.to_json_string(), before);
        assert!(env.asset_names().contains(&name.as_str()), "{name} listed");
        assert!(env.locations_of_asset(&name).contains(&"trash_area"));
        let b = body(&env, &name);
        assert_eq!(b.size, Some(t.size));
        assert_eq!(
            b.extra.get("kind").and_then(|v| v.as_str()) == Some("container"),
            t.container,
            "{name}: container as the palette says"
        );
        assert_eq!(
            b.open,
            t.openable.then_some(false),
            "{name}: a door starts closed"
        );
        // It stands on the floor, clear of the trash can already at that location.
        assert_eq!(b.position.unwrap()[2], 0.0);
        assert!(errors(&env).is_empty(), "{name}: {:?}", errors(&env));
        let overlaps: Vec<_> = layout_findings(&env)
            .into_iter()
            .filter(|f| f.message.contains(&name))
            .collect();
        assert!(overlaps.is_empty(), "{name}: {overlaps:?}");
        builds(&scene, &env);
    }
}

#[test]
fn objects_from_the_palette_rest_on_or_in_their_asset_with_relations_and_hidden_properties() {
    let scene = cafe();
    let mut env = scene.environment.clone();
    let p = scene::palette();
    // A bottle on the table: a new object type, listed with the scene's (on_something) prefix.
    let bottle = p.object("bottle").unwrap();
    let n = scene::add_object_from(
        &mut env,
        bottle,
        "table",
        bottle.size,
        bottle.hidden.clone(),
    )
    .expect("bottle added");
    assert_eq!(n, "bottle_1");
    assert!(env.object_names().contains(&"bottle"));
    assert!(env
        .relations_of("table")
        .iter()
        .any(|r| r.object == "bottle" && r.state == Some(ObjectState::OnSomething)));
    let i = env.sim().unwrap().instance("bottle_1").unwrap().clone();
    assert_eq!(i.body.position.unwrap()[2], 0.75, "on the table's top");
    assert_eq!(
        i.hidden_property("liquid").and_then(|v| v.as_str()),
        Some("water")
    );
    // A third cup: the type is already listed on the table, so the relations do not change.
    let rel_before = format!("{:?}", env.relations_of("table"));
    let cup = p.object("cup").unwrap();
    let mut hidden = Map::new();
    hidden.insert("stained".into(), true.into());
    let c = scene::add_object_from(&mut env, cup, "table", cup.size, hidden).expect("cup");
    assert_eq!(c, "cup_3");
    assert_eq!(format!("{:?}", env.relations_of("table")), rel_before);
    // A cookie into the bucket: inside it, listed as (inside_something).
    let cookie = p.object("cookie").unwrap();
    let k = scene::add_object_from(&mut env, cookie, "bucket", cookie.size, Map::new()).unwrap();
    let ki = env.sim().unwrap().instance(&k).unwrap().clone();
    assert_eq!(ki.state, Some(ObjectState::InsideSomething));
    assert!(env
        .relations_of("bucket")
        .iter()
        .any(|r| r.object == "cookie" && r.state == Some(ObjectState::InsideSomething)));
    // No two objects overlap, nothing floats; the world builds.
    assert!(
        layout_findings(&env).is_empty(),
        "{:?}",
        layout_findings(&env)
    );
    assert!(errors(&env).is_empty(), "{:?}", errors(&env));
    builds(&scene, &env);
    // A full table refuses with the reason, changing nothing.
    let mut full = env.clone();
    let big = [0.6, 1.0, 0.1];
    let r = scene::add_object_from(&mut full, cup, "table", big, Map::new());
    assert!(r.unwrap_err().contains("no room"));
    assert_eq!(full.to_json_string(), env.to_json_string());
}

#[test]
fn duplicate_rename_and_delete_keep_references_consistent() {
    let scene = cafe();
    let mut env = scene.environment.clone();
    let copy = scene::duplicate(&mut env, DuplicateKind::Instance, "cup_1").unwrap();
    assert_eq!(copy, "cup_3");
    assert!(
        layout_findings(&env).is_empty(),
        "the copy stands on a free spot"
    );
    let t = scene::duplicate(&mut env, DuplicateKind::Asset, "table").unwrap();
    assert_eq!(t, "table_2");
    assert!(env.asset_names().contains(&"table_2"));
    let l = scene::duplicate(&mut env, DuplicateKind::Location, "table_area").unwrap();
    assert_eq!(l, "table_area_2");
    assert!(errors(&env).is_empty(), "{:?}", errors(&env));
    // Rename an instance the robot holds and a relation names: both follow.
    let mut held = env.clone();
    let mut v: serde_json::Value = serde_json::from_str(&held.to_json_string()).unwrap();
    v["simulation"]["robot"]["holding"] = "cup_3".into();
    v["asset_object_relations"]["table"]
        .as_array_mut()
        .unwrap()
        .push("cup_3".into());
    held = Environment::from_json_str(&v.to_string()).unwrap();
    scene::rename_instance(&mut held, "cup_3", "mug_1").unwrap();
    let text = held.to_json_string();
    assert!(!text.contains("cup_3"), "{text}");
    assert_eq!(
        held.sim()
            .unwrap()
            .robot
            .as_ref()
            .unwrap()
            .valid()
            .unwrap()
            .holding
            .as_deref(),
        Some("mug_1")
    );
    assert!(held
        .relations_of("table")
        .iter()
        .any(|r| r.object == "mug_1"));
    // Deleting what the robot holds is refused; so is an asset with objects on it.
    let before = held.to_json_string();
    let e = scene::remove_instance(&mut held, "mug_1").unwrap_err();
    assert!(e.contains("holding"), "{e}");
    assert!(scene::remove_asset(&mut held, "table")
        .unwrap_err()
        .contains("cup_1"));
    assert_eq!(held.to_json_string(), before);
    scene::remove_instance(&mut env, "cup_3").unwrap();
    assert!(env.sim().unwrap().instance("cup_3").is_none());
    // Names are checked as everywhere else.
    assert!(scene::rename_instance(&mut env, "cup_1", "cup 1").is_err());
    assert!(scene::rename_instance(&mut env, "cup_1", "table")
        .unwrap_err()
        .contains("asset"));
}

#[test]
fn a_new_scene_is_the_floor_and_the_robot_saved_as_a_folder() {
    let dir = tempdir("new_scene");
    let d = dir.join("my_cafe");
    let s = builtin::write_new_scene(&d, "cafe_general").expect("written");
    assert!(d.join("environment.json").is_file());
    assert!(d.join("trees").is_dir());
    assert_eq!(
        std::fs::read_to_string(d.join("actions.json5")).unwrap(),
        builtin::action_set_text("cafe_general").unwrap(),
        "the chosen action set is copied as is"
    );
    let loaded = Scene::load_dir(&d).expect("opens as a scene");
    assert_eq!(loaded.name, "my_cafe");
    assert_eq!(loaded.environment.location_names(), ["start_area"]);
    assert!(loaded.environment.asset_names().is_empty());
    assert!(loaded.environment.instance_names().is_empty());
    assert_eq!(
        loaded
            .environment
            .sim()
            .and_then(|s| s.robot.as_ref())
            .and_then(|r| r.valid())
            .and_then(|r| r.location.clone())
            .as_deref(),
        Some("start_area")
    );
    assert!(errors(&loaded.environment).is_empty());
    assert!(!s.actions.names().is_empty());
    let setup = Setup::with_cafe_bot(loaded.environment.clone(), loaded.actions.clone()).unwrap();
    let w = World::build(&setup.env, setup.robot.clone(), &setup.skills).unwrap();
    assert!(w.assets.is_empty() && w.objects.is_empty());
    // A folder that already holds a scene is not overwritten.
    let e = builtin::write_new_scene(&d, "cafe_general").unwrap_err();
    assert!(e.contains("already exists"), "{e}");
    assert!(builtin::new_scene("x", "no_such_set").is_err());
    // Then built up with the palette: a table at the start, a cup on it, within reach.
    let mut env = loaded.environment.clone();
    let p = scene::palette();
    let table = p.asset("table").unwrap();
    scene::add_asset_at(&mut env, table, Some("start_area"), table.size).unwrap();
    let cup = p.object("cup").unwrap();
    scene::add_object_from(&mut env, cup, "table", cup.size, Map::new()).unwrap();
    assert!(
        env.relations_of("table")
            .iter()
            .any(|r| r.object == "cup" && r.state == Some(ObjectState::OnSomething)),
        "a new scene writes relations as the paper's examples do: (on_something)cup"
    );
    assert!(
        layout_findings(&env).is_empty(),
        "{:?}",
        layout_findings(&env)
    );
    let setup = Setup::with_cafe_bot(env, loaded.actions.clone()).unwrap();
    assert_eq!(
        reach_findings(&setup),
        vec![],
        "the cup at the table's centre is in reach"
    );
}

/// The cafe scene with `edit` applied to its JSON.
fn cafe_with(edit: impl FnOnce(&mut serde_json::Value)) -> Environment {
    let mut v: serde_json::Value =
        serde_json::from_str(&cafe().environment.to_json_string()).unwrap();
    edit(&mut v);
    Environment::from_json_str(&v.to_string()).unwrap()
}

#[test]
fn the_shipped_scenes_have_no_layout_or_reach_findings() {
    for b in builtin::BUILTIN_SCENES {
        let s = b.scene().unwrap();
        assert_eq!(layout_findings(&s.environment), vec![], "{}", b.name);
        let setup = Setup::with_cafe_bot(s.environment.clone(), s.actions.clone()).unwrap();
        assert_eq!(reach_findings(&setup), vec![], "{}", b.name);
    }
}

#[test]
fn layout_checks_report_floating_sunk_overlapping_and_misplaced_bodies() {
    let env = cafe_with(|v| {
        let sim = &mut v["simulation"];
        sim["instances"]["cup_1"]["position"] = serde_json::json!([0.7, 0.08, 0.85]);
        sim["instances"]["cup_2"]["position"] = serde_json::json!([0.7, 0.32, 0.70]);
        sim["assets"]["bucket"]["position"] = serde_json::json!([0.2, -0.9, 0.0]);
        sim["assets"]["trash_can"]["position"] = serde_json::json!([0.2, 1.75, 0.4]);
    });
    let f = layout_findings(&env);
    let has = |path: &str, words: &str| {
        f.iter()
            .any(|x| x.path == path && x.message.contains(words) && x.severity == Severity::Warning)
    };
    assert!(
        has(
            "$.simulation.instances.cup_1",
            "floats 10 cm above the top of 'table'"
        ),
        "{f:#?}"
    );
    assert!(
        has(
            "$.simulation.instances.cup_2",
            "sinks 5 cm into the top of 'table'"
        ),
        "{f:#?}"
    );
    assert!(
        has(
            "$.semantic_map_locations.bucket_area",
            "overlaps asset 'bucket'"
        ),
        "{f:#?}"
    );
    assert!(
        has(
            "$.simulation.assets.trash_can",
            "floats 0.40 m above the floor"
        ),
        "{f:#?}"
    );
    // Two cups in one place, and a cup beside its table.
    let env = cafe_with(|v| {
        let sim = &mut v["simulation"];
        sim["instances"]["cup_2"]["position"] = serde_json::json!([0.72, 0.1, 0.75]);
    });
    assert!(layout_findings(&env)
        .iter()
        .any(|x| x.message.contains("'cup_1' overlaps 'cup_2'")));
    let env = cafe_with(|v| {
        v["simulation"]["instances"]["cup_2"]["position"] = serde_json::json!([0.4, 0.32, 0.75]);
    });
    assert!(layout_findings(&env)
        .iter()
        .any(|x| x.message.contains("stands beside it")));
    // A mounted oven may hang (the cookies scene says so).
    let cookies = builtin::builtin_scene("cookies").unwrap().scene().unwrap();
    assert!(layout_findings(&cookies.environment).is_empty());
}

#[test]
fn an_object_out_of_the_arms_reach_is_reported_with_the_reason() {
    let scene = cafe();
    let env = cafe_with(|v| {
        v["simulation"]["instances"]["cup_2"]["position"] = serde_json::json!([1.12, 0.65, 0.75]);
    });
    let setup = Setup::with_cafe_bot(env.clone(), scene.actions.clone()).unwrap();
    let f = reach_findings(&setup);
    assert_eq!(f.len(), 1, "{f:#?}");
    assert_eq!(f[0].path, "$.simulation.instances.cup_2");
    assert_eq!(f[0].severity, Severity::Warning);
    assert!(
        f[0].message
            .contains("out of the arm's reach from 'table_area'"),
        "{}",
        f[0].message
    );
    // The check judges as a run does: a cup the base must step closer for (0.30 m sideways, as a run of
    // the cafe tree does) is not reported.
    let stepped = cafe_with(|v| {
        v["simulation"]["instances"]["cup_2"]["position"] = serde_json::json!([0.7, 0.7, 0.75]);
    });
    let s2 = Setup::with_cafe_bot(stepped, scene.actions.clone()).unwrap();
    assert_eq!(reach_findings(&s2), vec![]);
    // An asset at no location leaves its objects unreachable.
    let lost = cafe_with(|v| {
        v["location_asset_relations"]["table_area"] = serde_json::json!([]);
    });
    let s3 = Setup::with_cafe_bot(lost, scene.actions.clone()).unwrap();
    let f3 = reach_findings(&s3);
    assert_eq!(f3.len(), 2, "{f3:#?}");
    assert!(f3[0].message.contains("nowhere to stand"));
}

#[test]
fn check_reports_layout_and_reach_and_exits_zero_on_warnings_only() {
    let dir = tempdir("check_reach");
    let d = dir.join("far");
    std::fs::create_dir_all(d.join("trees")).unwrap();
    let env = cafe_with(|v| {
        v["simulation"]["instances"]["cup_2"]["position"] = serde_json::json!([1.12, 0.65, 0.75]);
        v["simulation"]["instances"]["cup_1"]["position"] = serde_json::json!([0.7, 0.08, 0.8]);
    });
    std::fs::write(d.join("environment.json"), env.to_json_string()).unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    std::fs::copy(
        root.join("scenes/cafe/actions.json5"),
        d.join("actions.json5"),
    )
    .unwrap();
    let tree = root.join("scenes/cafe/trees/clear_cups.mdsl");
    let (d_s, tree_s) = (d.display().to_string(), tree.display().to_string());
    let out = crate::support::cli::bt(&["check", "--json", "--scene", &d_s, &tree_s]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{text}");
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let at = |p: &str| lines.iter().find(|l| l["path"] == p).cloned();
    let reach = at("$.simulation.instances.cup_2").expect("reach finding");
    assert_eq!(reach["severity"], "warning");
    assert!(reach["message"]
        .as_str()
        .unwrap()
        .contains("out of the arm's reach"));
    let float = at("$.simulation.instances.cup_1").expect("layout finding");
    assert!(float["message"].as_str().unwrap().contains("floats 5 cm"));
}

fn tempdir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("bt_author_{tag}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

// --- the app, with pointer events

/// Writes the current frame to `$BT_SCENE_PNG_DIR/<name>.png` when that variable is set (for looking at
/// the app; nothing is compared).
fn save_png(h: &mut egui_kittest::Harness<'static, bt_builder::ui::BtApp>, name: &str) {
    if let Ok(dir) = std::env::var("BT_SCENE_PNG_DIR") {
        let img = h.render().expect("wgpu render");
        img.save(Path::new(&dir).join(format!("{name}.png")))
            .expect("write png");
    }
}

/// The instance names of the app's scene.
fn instances(h: &egui_kittest::Harness<'static, bt_builder::ui::BtApp>) -> Vec<String> {
    let env = &h.state().document().scene.environment;
    env.instance_names().iter().map(|s| s.to_string()).collect()
}

/// The app on the cafe demo with the Scene tab shown.
fn scene_tab() -> egui_kittest::Harness<'static, bt_builder::ui::BtApp> {
    use egui_kittest::kittest::Queryable;
    let mut h = app_with(no_session());
    h.run_steps(3);
    h.get_by_label("Scene").click();
    h.run_steps(3);
    h
}

fn run_checks(h: &mut egui_kittest::Harness<'static, bt_builder::ui::BtApp>) {
    for _ in 0..50 {
        h.run_steps(1);
        let (done, all) = h.state().core().scene_checks().progress;
        if done == all {
            break;
        }
    }
    h.run_steps(2);
}

#[test]
fn the_scene_tab_palette_adds_duplicates_and_deletes_with_undo() {
    use egui_kittest::kittest::Queryable;
    let mut h = scene_tab();
    let before = h.state().document().scene.environment.to_json_string();
    // The palette starts on Cup, on the first asset (the table): add one.
    h.get_by_label("+ Add").click();
    h.run_steps(3);
    assert!(
        instances(&h).contains(&"cup_3".into()),
        "{:?}",
        instances(&h)
    );
    assert_eq!(
        h.state().scene_selection().item,
        Some(SceneItem::Instance("cup_3".into())),
        "the new cup is selected"
    );
    // Duplicate it (the selection's bar), then delete the copy.
    h.get_all_by_label("Duplicate").next().unwrap().click();
    h.run_steps(3);
    assert!(instances(&h).contains(&"cup_4".into()));
    assert_eq!(
        h.state().scene_selection().item,
        Some(SceneItem::Instance("cup_4".into()))
    );
    h.get_all_by_label("Delete").next().unwrap().click();
    h.run_steps(3);
    assert!(!instances(&h).contains(&"cup_4".into()));
    // Choose a cabinet: added at the first location, clear of the table.
    h.get_by_label("Cabinet with a door").click();
    h.run_steps(2);
    h.get_by_label("+ Add").click();
    h.run_steps(3);
    let env = h.state().document().scene.environment.clone();
    assert!(
        env.asset_names().contains(&"cabinet"),
        "{:?}",
        env.asset_names()
    );
    run_checks(&mut h);
    let checks = h.state().core().scene_checks();
    assert!(checks.layout.is_empty(), "{:?}", checks.layout);
    save_png(&mut h, "palette_cabinet");
    // Ctrl+Z undoes each edit, back to the demo exactly.
    for _ in 0..4 {
        h.state_mut().send(Command::Undo).expect("undo");
        h.run_steps(2);
    }
    assert_eq!(
        h.state().document().scene.environment.to_json_string(),
        before
    );
}

#[test]
fn an_object_moved_out_of_reach_is_outlined_red_and_listed_in_the_editor() {
    use egui_kittest::kittest::Queryable;
    let mut h = scene_tab();
    let far = cafe_with(|v| {
        v["simulation"]["instances"]["cup_2"]["position"] = serde_json::json!([1.12, 0.65, 0.75]);
    });
    h.state_mut()
        .send(Command::SetEnvironment {
            environment: Box::new(far),
            change: "moved cup_2 to the far corner".into(),
        })
        .expect("applied");
    run_checks(&mut h);
    assert_eq!(
        h.state().scene_view().flagged(),
        [SceneItem::Instance("cup_2".into())],
        "outlined in 3D"
    );
    save_png(&mut h, "out_of_reach");
    let listed = h
        .query_all_by_label_contains("out of the arm's reach from 'table_area'")
        .count();
    assert!(listed >= 1, "the editor lists the reach finding");
    // Moving it back clears it.
    h.state_mut().send(Command::Undo).expect("undo");
    run_checks(&mut h);
    assert!(h.state().scene_view().flagged().is_empty());
}
