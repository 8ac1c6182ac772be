//! Scene authoring in the 3D viewport, driven through the real app with pointer events (egui_kittest):
//! picking selects in the Scene tab, the gizmo moves the selection as one undoable scene edit, dropping
//! an object onto an asset changes `asset_object_relations`, refused edits change nothing. Screen
//! positions of world points come from the viewport's last frame (`SceneView::screen_of`, the orbit
//! camera's view-projection over the viewport's rectangle).

use crate::support::app::{app_with, no_session};
use bt_builder::appcore::Command;
use bt_builder::scene::Environment;
use bt_builder::ui::scene_view::{apply_move, Handle, Move, SceneItem};
use bt_builder::ui::BtApp;
use egui::{Event, Modifiers, PointerButton, Pos2};
use egui_kittest::kittest::{NodeT, Queryable};
use egui_kittest::Harness;

fn app() -> Harness<'static, BtApp> {
    let mut h = app_with(no_session());
    h.run_steps(3);
    h
}

fn env_json(h: &Harness<'static, BtApp>) -> String {
    h.state().document().scene.environment.to_json_string()
}

fn instance_pos(h: &Harness<'static, BtApp>, name: &str) -> [f64; 3] {
    h.state()
        .document()
        .scene
        .environment
        .sim()
        .and_then(|s| s.instance(name))
        .and_then(|i| i.body.position)
        .expect("instance position")
}

fn screen(h: &Harness<'static, BtApp>, p: [f64; 3]) -> Pos2 {
    let s = h
        .state()
        .scene_view()
        .screen_of(p)
        .expect("in front of the camera");
    let rect = h.state().scene_view().projector().expect("drawn").rect;
    assert!(
        rect.contains(s),
        "{p:?} at {s:?} is outside the viewport {rect:?}"
    );
    s
}

fn button(h: &mut Harness<'static, BtApp>, pos: Pos2, pressed: bool) {
    h.event(Event::PointerButton {
        pos,
        button: PointerButton::Primary,
        pressed,
        modifiers: Modifiers::NONE,
    });
}

fn click(h: &mut Harness<'static, BtApp>, pos: Pos2) {
    h.event(Event::PointerMoved(pos));
    h.run_steps(1);
    button(h, pos, true);
    h.run_steps(1);
    button(h, pos, false);
    h.run_steps(3);
}

/// Presses at `from`, moves to `to` in `n` steps (a frame each) and releases there.
fn drag(h: &mut Harness<'static, BtApp>, from: Pos2, to: Pos2, n: usize) {
    h.event(Event::PointerMoved(from));
    h.run_steps(1);
    button(h, from, true);
    h.run_steps(1);
    for k in 1..=n {
        let t = k as f32 / n as f32;
        h.event(Event::PointerMoved(from + (to - from) * t));
        h.run_steps(1);
    }
    button(h, to, false);
    h.run_steps(3);
}

fn select_cup(h: &mut Harness<'static, BtApp>) {
    let p = instance_pos(h, "cup_1");
    let at = screen(h, [p[0], p[1], p[2] + 0.05]);
    click(h, at);
    assert_eq!(
        h.state().scene_selection().item,
        Some(SceneItem::Instance("cup_1".into())),
        "a click on the cup selects it"
    );
}

#[test]
fn a_click_on_the_cup_selects_it_in_the_scene_editor() {
    let mut h = app();
    // The Chat tab shows: the scene editor (and its collapsed Objects section) is not drawn.
    assert!(h.query_by_label("cup_1").is_none());
    select_cup(&mut h);
    // The Scene tab opened with Objects expanded and the cup's row selected.
    let row = h.get_by_label("cup_1");
    assert_eq!(
        row.accesskit_node().toggled(),
        Some(egui::accesskit::Toggled::True),
        "the editor shows cup_1 selected"
    );
    assert_eq!(
        h.get_by_label("cup_2").accesskit_node().toggled(),
        Some(egui::accesskit::Toggled::False)
    );
    // Hovering the cup names it and what it stands on (the relation lists its type).
    let p = instance_pos(&h, "cup_2");
    h.event(Event::PointerMoved(screen(&h, [p[0], p[1], p[2] + 0.05])));
    h.run_steps(2);
    assert_eq!(
        h.state().scene_view().hover_label(),
        Some("cup_2 (cup): on table (on_something), as 'cup'")
    );
    // Hovering the bucket names it and what it holds.
    let bucket = screen(&h, [0.2, -1.25, 0.15]);
    h.event(Event::PointerMoved(bucket));
    h.run_steps(2);
    assert_eq!(
        h.state().scene_view().hovered(),
        Some(&SceneItem::Asset("bucket".into()))
    );
    assert_eq!(
        h.state().scene_view().hover_label(),
        Some("bucket: holds nothing; at bucket_area")
    );
    // A click on empty floor far away clears the selection.
    let rect = h.state().scene_view().projector().unwrap().rect;
    click(&mut h, rect.left_top() + egui::vec2(30.0, 60.0));
    assert_eq!(h.state().scene_selection().item, None);
    // Selecting in the editor outlines it in 3D: the gizmo sits on the selection.
    h.get_all_by_label("◎")
        .next()
        .expect("a select mark")
        .click();
    h.run_steps(3);
    assert!(matches!(
        h.state().scene_selection().item,
        Some(SceneItem::Location(_)) | Some(SceneItem::Asset(_))
    ));
    assert!(h.state().scene_view().handle_pos(Handle::Plane).is_some());
}

#[test]
fn a_drag_of_the_gizmo_moves_the_cup_and_ctrl_z_restores_it_exactly() {
    let mut h = app();
    let before = env_json(&h);
    let rev = h.state().core().scene_revision();
    select_cup(&mut h);
    let p0 = instance_pos(&h, "cup_1");
    // Grab the x arrow and drag it by what 0.10 m along x is on screen at the grab point.
    let grab = h
        .state()
        .scene_view()
        .handle_pos(Handle::X)
        .expect("x arrow");
    let proj = h.state().scene_view().projector().unwrap();
    let at = proj.ray(grab).unwrap().hit_plane_z(p0[2]).unwrap();
    let to = proj
        .project(&nalgebra::Point3::new(at.x + 0.10, at.y, at.z))
        .unwrap();
    drag(&mut h, grab, to, 8);
    let p1 = instance_pos(&h, "cup_1");
    assert!(
        (p1[0] - p0[0] - 0.10).abs() < 0.01,
        "moved about 0.10 m in x: {p0:?} -> {p1:?}"
    );
    assert!(
        (p1[1] - p0[1]).abs() < 1e-9,
        "y unchanged: {p0:?} -> {p1:?}"
    );
    assert!(
        (p1[2] - 0.75).abs() < 1e-9,
        "still resting on the table top"
    );
    assert_eq!(
        h.state().core().scene_revision(),
        rev + 1,
        "one scene edit for the whole drag"
    );
    let shown = h.state_mut().scene_json_mut().clone();
    assert_eq!(
        shown,
        env_json(&h),
        "the Scene tab's JSON text follows the edit"
    );
    assert_ne!(shown, before);
    assert!(h.state().core().status().contains("Moved instance 'cup_1'"));
    // The world was rebuilt from the edit.
    let world = h.state().run_state().unwrap().run.world();
    let i = world.object_index("cup_1").unwrap();
    assert!((world.object_pose(i).translation.x - p1[0]).abs() < 1e-3);
    // Ctrl+Z restores the environment byte for byte.
    h.key_press_modifiers(Modifiers::COMMAND, egui::Key::Z);
    h.run_steps(3);
    assert_eq!(
        env_json(&h),
        before,
        "undo restores the environment exactly"
    );
}

#[test]
fn dropping_the_cup_onto_the_bucket_changes_the_relations() {
    let mut h = app();
    select_cup(&mut h);
    let grab = h
        .state()
        .scene_view()
        .handle_pos(Handle::Plane)
        .expect("plane handle");
    let bucket_top = screen(&h, [0.2, -1.25, 0.3]);
    drag(&mut h, grab, bucket_top, 12);
    let env = &h.state().document().scene.environment;
    let inst = env.sim().unwrap().instance("cup_1").unwrap();
    assert_eq!(
        inst.asset.as_deref(),
        Some("bucket"),
        "cup_1 now starts in the bucket"
    );
    let p = inst.body.position.unwrap();
    assert!(
        (p[0] - 0.2).hypot(p[1] + 1.25) < 0.15 && (p[2] - 0.015).abs() < 1e-9,
        "inside the bucket on its floor: {p:?}"
    );
    let bucket: Vec<String> = env
        .relations_of("bucket")
        .iter()
        .map(|r| r.to_string())
        .collect();
    assert_eq!(
        bucket,
        vec!["(inside_something)cup".to_string()],
        "the prefix style is kept"
    );
    // cup_2 still stands on the table, so the table keeps listing the type.
    let table: Vec<String> = env
        .relations_of("table")
        .iter()
        .map(|r| r.to_string())
        .collect();
    assert_eq!(table, vec!["(on_something)cup".to_string()]);
    // Dropping cup_2 there too leaves no cup on the table.
    let p2 = instance_pos(&h, "cup_2");
    let at = screen(&h, [p2[0], p2[1], p2[2] + 0.05]);
    click(&mut h, at);
    let grab = h.state().scene_view().handle_pos(Handle::Plane).unwrap();
    drag(&mut h, grab, bucket_top + egui::vec2(4.0, 2.0), 12);
    let env = &h.state().document().scene.environment;
    assert!(
        env.relations_of("table").is_empty(),
        "{:?}",
        env.relations_of("table")
    );
    assert_eq!(
        env.relations_of("bucket").len(),
        1,
        "the type is listed once"
    );
}

#[test]
fn moving_an_asset_asks_before_changing_location_relations() {
    let mut h = app();
    // Select the bucket and drag it (x arrow) next to the table area; the question appears.
    let at = screen(&h, [0.2, -1.25, 0.15]);
    click(&mut h, at);
    assert_eq!(
        h.state().scene_selection().item,
        Some(SceneItem::Asset("bucket".into()))
    );
    let grab = h
        .state()
        .scene_view()
        .handle_pos(Handle::Y)
        .expect("y arrow");
    let proj = h.state().scene_view().projector().unwrap();
    let start = proj.ray(grab).unwrap().hit_plane_z(0.0).unwrap();
    let to = proj
        .project(&nalgebra::Point3::new(start.x, start.y + 1.3, 0.0))
        .unwrap();
    drag(&mut h, grab, to, 10);
    let env = &h.state().document().scene.environment;
    let p = env
        .sim()
        .unwrap()
        .asset("bucket")
        .unwrap()
        .position
        .unwrap();
    assert!(
        (p[1] + 1.25 - 1.3).abs() < 0.02,
        "moved about 1.3 m in y: {p:?}"
    );
    assert_eq!(
        env.locations_of_asset("bucket"),
        vec!["bucket_area"],
        "not yet"
    );
    assert_eq!(
        h.state().scene_view().pending_relate(),
        Some(("bucket", "table_area"))
    );
    h.get_by_label("Yes").click();
    h.run_steps(3);
    let env = &h.state().document().scene.environment;
    assert_eq!(env.locations_of_asset("bucket"), vec!["table_area"]);
    assert!(env.assets_at("bucket_area").is_empty());
}

#[test]
fn a_refused_scene_edit_says_why_and_changes_nothing() {
    let mut h = app();
    let before = env_json(&h);
    let rev = h.state().core().scene_revision();
    // A structured edit that adds a validation error: a location relation naming no asset.
    let mut v: serde_json::Value = serde_json::from_str(&before).unwrap();
    v["location_asset_relations"]["trash_area"] = serde_json::json!(["dumpster"]);
    let bad = Environment::from_json_str(&v.to_string()).unwrap();
    let r = h.state_mut().send(Command::SetEnvironment {
        environment: Box::new(bad),
        change: "test".into(),
    });
    let e = r.expect_err("refused");
    assert!(e.contains("dumpster"), "{e}");
    assert_eq!(env_json(&h), before);
    assert_eq!(h.state().core().scene_revision(), rev);
    // A move to a non-finite pose is refused before any command.
    let env = h.state().document().scene.environment.clone();
    let m = Move {
        item: SceneItem::Instance("cup_1".into()),
        position: [f64::NAN, 0.0, 0.75],
        yaw: None,
        drop: None,
    };
    assert!(apply_move(&env, &m).is_err());
    let m = Move {
        item: SceneItem::Instance("no_such_cup".into()),
        position: [0.0, 0.0, 0.0],
        yaw: Some(1.0),
        drop: None,
    };
    assert!(apply_move(&env, &m).unwrap_err().contains("no_such_cup"));
}

/// The cafe environment with `n` cups on the table, in a grid.
pub fn many_cups(cafe: &str, n: usize) -> String {
    let mut v: serde_json::Value = serde_json::from_str(cafe).unwrap();
    let instances = v["simulation"]["instances"].as_object_mut().unwrap();
    let cup = instances["cup_2"].clone();
    instances.clear();
    for k in 0..n {
        let mut c = cup.clone();
        let (i, j) = ((k % 20) as f64, (k / 20) as f64);
        c["position"] = serde_json::json!([0.58 + 0.025 * j, -0.27 + 0.0245 * i, 0.75]);
        c["size"] = serde_json::json!([0.02, 0.02, 0.05]);
        instances.insert(format!("cup_{}", k + 1), c);
    }
    v.to_string()
}

#[test]
fn a_scene_with_200_objects_picks_and_draws_with_every_overlay() {
    let mut h = app();
    let text = many_cups(&env_json(&h), 200);
    h.state_mut()
        .send(Command::ApplySceneJson(text))
        .expect("200 cups apply");
    {
        let o = &mut h.state_mut().scene_view_mut().overlays;
        o.locations = true;
        o.relations = true;
        o.reach = true;
    }
    h.run_steps(2);
    let p = instance_pos(&h, "cup_200");
    let at = screen(&h, [p[0], p[1], p[2] + 0.045]);
    click(&mut h, at);
    assert!(matches!(
        &h.state().scene_selection().item,
        Some(SceneItem::Instance(n)) if n.starts_with("cup_")
    ));
    // Above 24 instances the editor lists them one line each, the selected one in full.
    h.get_by_label_contains("200 instances: select one");
    let picked = h.state().scene_selection().item.clone().unwrap();
    assert_eq!(
        h.get_by_label(picked.name()).accesskit_node().toggled(),
        Some(egui::accesskit::Toggled::True)
    );
    let t = std::time::Instant::now();
    for _ in 0..5 {
        h.event(Event::PointerMoved(at + egui::vec2(1.0, 0.0)));
        h.run_steps(1);
    }
    println!(
        "200 objects, Scene tab open, overlays on: {:.1} ms per frame (debug build)",
        t.elapsed().as_secs_f64() * 1e3 / 5.0
    );
}

#[test]
fn the_ring_turns_a_location_and_the_overlay_menu_has_the_toggles() {
    let mut h = app();
    // The footprint and the reach come from cafe_bot's URDF.
    let reach = bt_builder::ui::scene_view::model::RobotReach::of(
        h.state().run_state().unwrap().run.world(),
    );
    assert!((reach.footprint - 0.28).abs() < 1e-9, "{reach:?}");
    assert!(reach.arm > 0.5 && reach.arm < 1.0, "{reach:?}");
    println!(
        "cafe_bot footprint {:.2} m, arm {:.3} m from the shoulder at {:?}",
        reach.footprint, reach.arm, reach.shoulder
    );
    // Pick the bucket area's footprint (the robot stands elsewhere).
    let loc = h
        .state()
        .document()
        .scene
        .environment
        .location("bucket_area")
        .unwrap()
        .position
        .unwrap();
    let at = screen(&h, [loc[0] + 0.2, loc[1], 0.0]);
    click(&mut h, at);
    assert_eq!(
        h.state().scene_selection().item,
        Some(SceneItem::Location("bucket_area".into()))
    );
    let yaw0 = bt_builder::scene::yaw_of(
        h.state()
            .document()
            .scene
            .environment
            .location("bucket_area")
            .unwrap()
            .orientation
            .unwrap(),
    );
    // Drag a quarter turn around the ring's screen centre.
    let c = h.state().scene_view().screen_of(loc).unwrap();
    let grab = h
        .state()
        .scene_view()
        .handle_pos(Handle::Yaw)
        .expect("ring");
    let v = grab - c;
    let path: Vec<Pos2> = (0..=8)
        .map(|k| {
            let a = -(k as f32) / 8.0 * std::f32::consts::FRAC_PI_4;
            c + egui::vec2(v.x * a.cos() - v.y * a.sin(), v.x * a.sin() + v.y * a.cos())
        })
        .collect();
    h.event(Event::PointerMoved(path[0]));
    h.run_steps(1);
    button(&mut h, path[0], true);
    h.run_steps(1);
    for p in &path[1..] {
        h.event(Event::PointerMoved(*p));
        h.run_steps(1);
    }
    button(&mut h, path[8], false);
    h.run_steps(3);
    let q = h
        .state()
        .document()
        .scene
        .environment
        .location("bucket_area")
        .unwrap()
        .orientation
        .unwrap();
    let yaw1 = bt_builder::scene::yaw_of(q);
    assert!(bt_builder::scene::is_unit(q));
    let turned = (yaw1 - yaw0 + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
        - std::f64::consts::PI;
    // An eighth of a turn counter-clockwise on screen (seen from above) is +45° of yaw.
    assert!(
        (turned - std::f64::consts::FRAC_PI_4).abs() < 0.02,
        "turned by {turned} rad"
    );
    assert_eq!(
        h.state()
            .document()
            .scene
            .environment
            .location("bucket_area")
            .unwrap()
            .position
            .unwrap(),
        loc
    );
    // The overlay menu's toggles.
    h.get_by_label("Overlays ⏷").click();
    h.run_steps(2);
    for l in [
        "Locations",
        "Relations",
        "Reach",
        "Snap to surfaces",
        "Snap to grid (5 cm, 15°)",
    ] {
        h.get_by_label(l);
    }
    h.get_by_label("Reach").click();
    h.run_steps(2);
    assert!(h.state().scene_view().overlays.reach);
}

#[test]
fn moving_an_asset_of_a_derived_world_writes_the_simulation_block_first() {
    let h = app();
    let mut v: serde_json::Value = serde_json::from_str(&env_json(&h)).unwrap();
    v.as_object_mut().unwrap().remove("simulation");
    let env = Environment::from_json_str(&v.to_string()).unwrap();
    assert!(env.derives_world());
    let (p, _, _) =
        bt_builder::ui::scene_view::model::env_pose(&env, &SceneItem::Asset("table".into()))
            .expect("the derived table has a pose");
    let m = Move {
        item: SceneItem::Asset("table".into()),
        position: [p[0] + 0.3, p[1], p[2]],
        yaw: None,
        drop: None,
    };
    let (moved, change) = apply_move(&env, &m).expect("moves");
    assert!(change.contains("wrote the derived world"), "{change}");
    let body = moved.sim().unwrap().asset("table").unwrap();
    assert_eq!(body.position, Some([p[0] + 0.3, p[1], p[2]]));
    // The derived cup on the table came along.
    let cup = moved.sim().unwrap().instance("cup_1").unwrap();
    let before = env
        .effective_sim()
        .unwrap()
        .instance("cup_1")
        .unwrap()
        .body
        .position
        .unwrap();
    assert!((cup.body.position.unwrap()[0] - before[0] - 0.3).abs() < 1e-9);
}

#[test]
fn the_marks_the_viewport_and_the_editor_draw_are_in_the_fonts() {
    let h = app();
    // The select mark, the overlay menu's arrow and the degree sign.
    for s in ["◎", "⏷", "°"] {
        assert!(
            h.ctx
                .fonts_mut(|f| f.has_glyphs(&egui::FontId::proportional(14.0), s)),
            "{s} is not in egui's default fonts"
        );
    }
}

#[test]
fn typing_a_number_beside_the_gizmo_moves_the_selection_once() {
    let mut h = app();
    select_cup(&mut h);
    let rev = h.state().core().scene_revision();
    let p0 = instance_pos(&h, "cup_1");
    // The x field of the numeric entry (top left of the viewport): click it to type.
    let viewport = h.state().scene_view().projector().unwrap().rect;
    let x = h
        .get_all_by_role(egui::accesskit::Role::SpinButton)
        .find(|n| viewport.contains(n.rect().center()))
        .expect("the x field in the viewport");
    x.click();
    h.run_steps(2);
    h.key_press_modifiers(Modifiers::COMMAND, egui::Key::A);
    h.run_steps(1);
    h.event(Event::Text("0.55".into()));
    h.run_steps(1);
    h.key_press(egui::Key::Enter);
    h.run_steps(4);
    let p1 = instance_pos(&h, "cup_1");
    assert_eq!(p1, [0.55, p0[1], p0[2]], "x typed, y and z kept");
    assert_eq!(h.state().core().scene_revision(), rev + 1, "one edit");
}
