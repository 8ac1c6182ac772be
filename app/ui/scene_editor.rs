//! The structured scene editor: collapsible Locations, Objects and Assets sections over an
//! [`Environment`], every change made through the edit functions of [`crate::scene`] (so references stay
//! consistent and a refused edit changes nothing), with the refusal shown in red and the validation
//! findings shown under the section they concern. Locations start open, Objects and Assets collapsed.
//!
//! Names are edited in text fields committed on Enter or when the field loses focus (Escape reverts);
//! poses are edited with drag values committed when the drag ends or the typed value is confirmed, so the
//! world is rebuilt once per edit, not once per frame of a drag.

use super::scene_view::{SceneItem, SceneSelection};
use crate::scene::{self, Environment, ObjectState, SceneFinding, Severity};
use serde_json::Value;
use std::collections::HashMap;

const RED: egui::Color32 = egui::Color32::from_rgb(0xe5, 0x48, 0x48);
const ORANGE: egui::Color32 = egui::Color32::from_rgb(0xe0, 0xa0, 0x20);

/// The sections of the editor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Section {
    /// `semantic_map_locations`, `location_asset_relations` and the robot's start.
    Locations,
    /// `objects_metadata` and the simulation's instances.
    Objects,
    /// `assets_metadata`, `asset_object_relations` and the simulation's asset bodies.
    Assets,
}

impl Section {
    /// The section an item of the scene is edited in.
    pub fn of_item(item: &SceneItem) -> Section {
        match item {
            SceneItem::Location(_) => Section::Locations,
            SceneItem::Instance(_) => Section::Objects,
            SceneItem::Asset(_) => Section::Assets,
        }
    }

    /// The section a validation finding belongs to, from its JSON path (`$.semantic_map_locations.x`,
    /// `$.environment.asset_object_relations.table[0]`, `$.simulation.instances.cup_1.type`, ...); `None`
    /// for findings about the file as a whole.
    pub fn of_path(path: &str) -> Option<Section> {
        let mut keys = path_keys(path);
        let mut first = keys.next()?;
        if first == scene::ENVIRONMENT_KEY {
            first = keys.next()?;
        }
        match first {
            "semantic_map_locations" | "location_asset_relations" => Some(Section::Locations),
            "objects_metadata" => Some(Section::Objects),
            "assets_metadata" | "asset_object_relations" => Some(Section::Assets),
            k if k == scene::SIMULATION_KEY => match keys.next()? {
                "robot" => Some(Section::Locations),
                "instances" => Some(Section::Objects),
                "assets" => Some(Section::Assets),
                _ => None,
            },
            _ => None,
        }
    }
}

/// The plain member names at the start of a JSON path such as `$.a.b[0]` (stops at the first index or
/// quoted key, which no section name needs).
fn path_keys(path: &str) -> impl Iterator<Item = &str> {
    let rest = path.strip_prefix('$').unwrap_or(path);
    let plain = rest.split('[').next().unwrap_or("");
    plain.split('.').skip(1).filter(|k| !k.is_empty())
}

/// What the editor remembers between frames: text being typed, poses being dragged, the last refusal.
#[derive(Debug, Default)]
pub struct SceneEditorState {
    /// Rename fields by widget key, while they differ from the name or have focus.
    names: HashMap<String, String>,
    /// Text fields of hidden properties by widget key.
    texts: HashMap<String, String>,
    /// Poses `[x, y, z, yaw°]` being dragged or typed, by widget key.
    poses: HashMap<String, [f64; 4]>,
    new_location: String,
    new_object: String,
    new_asset: String,
    /// Per asset: the object and state chosen in its "relate" row.
    new_relation: HashMap<String, (String, Option<ObjectState>)>,
    /// Per instance: the key and value typed in its "add property" row.
    new_hidden: HashMap<String, (String, String)>,
    /// The last refused edit: where and why.
    error: Option<(Section, String)>,
    /// The selection shared with the 3D viewport: a pick there opens and scrolls to the item here.
    pub selection: SceneSelection,
    /// The selected item's row was drawn (and scrolled to) this frame.
    revealed: bool,
    /// The palette and the selection's bar above the editor (`scene_palette.rs`).
    pub palette: super::scene_palette::PaletteState,
}

impl SceneEditorState {
    /// A fresh state: nothing typed, no error.
    pub fn new() -> Self {
        Self::default()
    }

    /// Why the last edit was refused, if it was (cleared by the next edit that succeeds).
    pub fn error(&self) -> Option<&str> {
        self.error.as_ref().map(|(_, e)| e.as_str())
    }
}

type Op = Box<dyn FnOnce(&mut Environment) -> Result<(), String>>;
type After = Box<dyn FnOnce(&mut SceneEditorState)>;

/// An edit asked for during this frame, applied after drawing.
struct Pending {
    section: Section,
    what: String,
    op: Op,
    /// Run on success (e.g. to clear an "add" field).
    after: Option<After>,
}

#[derive(Default)]
struct Edits(Vec<Pending>);

impl Edits {
    fn push(
        &mut self,
        section: Section,
        what: String,
        op: impl FnOnce(&mut Environment) -> Result<(), String> + 'static,
    ) {
        self.0.push(Pending {
            section,
            what,
            op: Box::new(op),
            after: None,
        });
    }

    fn push_then(
        &mut self,
        section: Section,
        what: String,
        op: impl FnOnce(&mut Environment) -> Result<(), String> + 'static,
        after: impl FnOnce(&mut SceneEditorState) + 'static,
    ) {
        self.0.push(Pending {
            section,
            what,
            op: Box::new(op),
            after: Some(Box::new(after)),
        });
    }
}

/// Draws the editor over `env` and applies the edits made in it.
///
/// Returns a description of the change when the environment changed (so the caller can re-validate and
/// rebuild the world), `None` otherwise. A refused edit changes nothing and is shown in red in its section.
pub fn show(
    ui: &mut egui::Ui,
    env: &mut Environment,
    state: &mut SceneEditorState,
) -> Option<String> {
    let findings = scene::validate(env);
    let (edited, change) = show_with(ui, env, state, &findings)?;
    *env = edited;
    Some(change)
}

/// Like [`show`], over an environment whose validation `findings` are known (the app's document keeps
/// them): nothing is copied or validated while no edit is made. Returns the edited environment and what
/// changed.
pub fn show_with(
    ui: &mut egui::Ui,
    env: &Environment,
    state: &mut SceneEditorState,
    findings: &[SceneFinding],
) -> Option<(Environment, String)> {
    let mut edits = Edits::default();
    state.revealed = false;
    section(ui, state, findings, Section::Locations, env, &mut edits);
    section(ui, state, findings, Section::Objects, env, &mut edits);
    section(ui, state, findings, Section::Assets, env, &mut edits);
    if env.derives_world() {
        derived_world(ui, env, &mut edits);
    }
    // A pick in the viewport is revealed once its row was drawn (or at once when it is not in the file).
    if state.selection.reveal {
        let known = match &state.selection.item {
            Some(SceneItem::Location(n)) => env.is_location(n),
            Some(SceneItem::Asset(n)) => env.asset_names().contains(&n.as_str()),
            Some(SceneItem::Instance(n)) => env.instance_names().contains(&n.as_str()),
            None => false,
        };
        if state.revealed || !known {
            state.selection.reveal = false;
        }
    }
    if edits.0.is_empty() {
        return None;
    }
    let mut env = env.clone();
    let mut done = Vec::new();
    for p in edits.0 {
        match (p.op)(&mut env) {
            Ok(()) => {
                done.push(p.what);
                state.error = None;
                if let Some(after) = p.after {
                    after(state);
                }
            }
            Err(e) => {
                state.error = Some((p.section, e));
                break;
            }
        }
    }
    if done.is_empty() {
        None
    } else {
        ui.ctx().request_repaint();
        Some((env, done.join("; ")))
    }
}

fn section(
    ui: &mut egui::Ui,
    state: &mut SceneEditorState,
    findings: &[SceneFinding],
    which: Section,
    env: &Environment,
    edits: &mut Edits,
) {
    let (title, count, salt) = match which {
        Section::Locations => ("Locations", env.location_names().len(), "scene_locations"),
        Section::Objects => ("Objects", env.object_names().len(), "scene_objects"),
        Section::Assets => ("Assets", env.asset_names().len(), "scene_assets"),
    };
    let mine: Vec<&SceneFinding> = findings
        .iter()
        .filter(|f| Section::of_path(&f.path) == Some(which))
        .collect();
    let mut header = format!("{title} ({count})");
    if !mine.is_empty() {
        header.push_str(&format!(
            " · {} finding{}",
            mine.len(),
            if mine.len() == 1 { "" } else { "s" }
        ));
    }
    let reveal = state.selection.reveal
        && state.selection.item.as_ref().map(Section::of_item) == Some(which);
    egui::CollapsingHeader::new(header)
        .id_salt(salt)
        .default_open(which == Section::Locations)
        .open(reveal.then_some(true))
        .show(ui, |ui| {
            if let Some((s, e)) = &state.error {
                if *s == which {
                    ui.colored_label(RED, format!("Refused: {e}"));
                }
            }
            match which {
                Section::Locations => locations(ui, state, env, edits),
                Section::Objects => objects(ui, state, env, edits),
                Section::Assets => assets(ui, state, env, edits),
            }
            for f in mine {
                let c = if f.severity == Severity::Error {
                    RED
                } else {
                    ORANGE
                };
                ui.colored_label(c, format!("{}: {}", f.path, f.message));
            }
        });
}

/// A rename field: returns the new (trimmed) name when it is committed with Enter or focus loss and
/// differs from `name`. Escape reverts.
fn name_field(
    ui: &mut egui::Ui,
    bufs: &mut HashMap<String, String>,
    key: &str,
    name: &str,
    hover: &str,
) -> Option<String> {
    let buf = bufs
        .entry(key.to_string())
        .or_insert_with(|| name.to_string());
    let r = ui
        .add(
            egui::TextEdit::singleline(buf)
                .id_salt(key)
                .desired_width(130.0),
        )
        .on_hover_text(hover);
    if r.lost_focus() {
        let escape = ui.input(|i| i.key_pressed(egui::Key::Escape));
        let new = buf.trim().to_string();
        bufs.remove(key);
        if !escape && new != name {
            return Some(new);
        }
    } else if !r.has_focus() && buf != name {
        *buf = name.to_string();
    }
    None
}

/// An "add" row: a text field and a button; returns the trimmed text when the button is clicked or Enter
/// is pressed in the field.
fn add_row(
    ui: &mut egui::Ui,
    text: &mut String,
    salt: &str,
    hint: &str,
    button: &str,
) -> Option<String> {
    ui.horizontal(|ui| {
        let r = ui.add(
            egui::TextEdit::singleline(text)
                .id_salt(salt)
                .hint_text(hint.to_string())
                .desired_width(130.0),
        );
        let enter = r.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
        (ui.button(button).clicked() || enter).then(|| text.trim().to_string())
    })
    .inner
}

/// Drag values for `[x, y, z]` (and a yaw in degrees when `with_yaw`); returns the new values once the
/// edit is finished (drag released, typed value confirmed) and they differ from `cur`.
fn pose_editor(
    ui: &mut egui::Ui,
    poses: &mut HashMap<String, [f64; 4]>,
    key: &str,
    cur: [f64; 4],
    with_yaw: bool,
) -> Option<[f64; 4]> {
    let mut v = poses.get(key).copied().unwrap_or(cur);
    let mut busy = false;
    let mut touched = false;
    for (i, axis) in ["x ", "y ", "z "].into_iter().enumerate() {
        let r = ui
            .add(
                egui::DragValue::new(&mut v[i])
                    .speed(0.01)
                    .max_decimals(3)
                    .prefix(axis)
                    .suffix(" m"),
            )
            .on_hover_text("metres, map frame");
        busy |= r.dragged() || r.has_focus();
        touched |= r.changed();
    }
    if with_yaw {
        let r = ui
            .add(
                egui::DragValue::new(&mut v[3])
                    .speed(1.0)
                    .range(-180.0..=180.0)
                    .max_decimals(1)
                    .prefix("yaw ")
                    .suffix("°"),
            )
            .on_hover_text("heading about z, degrees (stored as a unit quaternion)");
        busy |= r.dragged() || r.has_focus();
        touched |= r.changed();
    }
    if !(touched || poses.contains_key(key)) {
        return None;
    }
    if busy {
        poses.insert(key.to_string(), v);
        None
    } else {
        poses.remove(key);
        (v != cur).then_some(v)
    }
}

/// A selectable mark or name for `item`: highlighted while it is the shared selection, scrolled to when
/// the viewport just picked it; clicking selects it (and outlines it in the 3D view).
fn select_label(ui: &mut egui::Ui, state: &mut SceneEditorState, item: SceneItem, text: &str) {
    let selected = state.selection.is(&item);
    let r = ui.selectable_label(selected, text).on_hover_text(format!(
        "Select {} {} (outlined in the 3D view, with a gizmo to move it)",
        item.kind(),
        item.name()
    ));
    if selected && state.selection.reveal {
        r.scroll_to_me(Some(egui::Align::Center));
        state.revealed = true;
    }
    if r.clicked() {
        state.selection.item = if selected { None } else { Some(item) };
        state.selection.reveal = false;
    }
}

fn remove_button(ui: &mut egui::Ui, hover: String) -> bool {
    ui.small_button("✖").on_hover_text(hover).clicked()
}

fn locations(
    ui: &mut egui::Ui,
    state: &mut SceneEditorState,
    env: &Environment,
    edits: &mut Edits,
) {
    let all_assets = env.asset_names();
    for name in env.location_names() {
        ui.push_id(("location", name), |ui| {
            ui.horizontal(|ui| {
                select_label(ui, state, SceneItem::Location(name.to_string()), "◎");
                let key = format!("location:{name}");
                if let Some(new) = name_field(ui, &mut state.names, &key, name, "Rename (Enter)") {
                    let old = name.to_string();
                    edits.push(
                        Section::Locations,
                        format!("Renamed location '{old}' to '{new}'"),
                        move |env| scene::rename_location(env, &old, &new),
                    );
                }
                if remove_button(ui, format!("Remove location {name}")) {
                    let old = name.to_string();
                    edits.push(
                        Section::Locations,
                        format!("Removed location '{old}'"),
                        move |env| scene::remove_location(env, &old),
                    );
                }
            });
            match env.location(name) {
                Some(loc) => {
                    let p = loc.position.unwrap_or([0.0; 3]);
                    let q = loc.orientation.unwrap_or([0.0, 0.0, 0.0, 1.0]);
                    let yaw = scene::yaw_of(q).to_degrees();
                    let cur = [p[0], p[1], p[2], yaw];
                    let key = format!("location_pose:{name}");
                    let edited =
                        ui.horizontal(|ui| pose_editor(ui, &mut state.poses, &key, cur, true));
                    if let Some(v) = edited.inner {
                        let orientation = if v[3] != yaw {
                            scene::quat_of_yaw(v[3].to_radians())
                        } else {
                            q
                        };
                        let n = name.to_string();
                        edits.push(
                            Section::Locations,
                            format!("Moved location '{n}'"),
                            move |env| {
                                scene::set_location_pose(env, &n, [v[0], v[1], v[2]], orientation)
                            },
                        );
                    }
                }
                None => {
                    ui.colored_label(RED, "not an object in the file; fix it in the JSON below");
                }
            }
            ui.horizontal_wrapped(|ui| {
                ui.label("assets:");
                let here = env.assets_at(name);
                for a in &here {
                    if ui
                        .button(format!("{a} ✖"))
                        .on_hover_text(format!("Remove {a} from {name}"))
                        .clicked()
                    {
                        let (l, a) = (name.to_string(), a.to_string());
                        edits.push(
                            Section::Locations,
                            format!("Removed asset '{a}' from location '{l}'"),
                            move |env| scene::unrelate_asset_from_location(env, &l, &a),
                        );
                    }
                }
                let free: Vec<&str> = all_assets
                    .iter()
                    .copied()
                    .filter(|a| !here.contains(a))
                    .collect();
                if !free.is_empty() {
                    egui::ComboBox::from_id_salt(("add_asset_at", name))
                        .selected_text("+ asset")
                        .width(90.0)
                        .show_ui(ui, |ui| {
                            for a in free {
                                if ui.selectable_label(false, a).clicked() {
                                    let (l, a) = (name.to_string(), a.to_string());
                                    edits.push(
                                        Section::Locations,
                                        format!("Put asset '{a}' at location '{l}'"),
                                        move |env| scene::relate_asset_to_location(env, &l, &a),
                                    );
                                }
                            }
                        });
                }
            });
        });
        ui.add_space(4.0);
    }
    if let Some(sim) = env.sim() {
        let at = sim.robot_start().and_then(|r| r.location.clone());
        ui.horizontal(|ui| {
            ui.label("Robot starts at");
            egui::ComboBox::from_id_salt("robot_start_location")
                .selected_text(at.clone().unwrap_or_else(|| "its position".into()))
                .show_ui(ui, |ui| {
                    if ui.selectable_label(at.is_none(), "its position").clicked() && at.is_some() {
                        edits.push(
                            Section::Locations,
                            "The robot starts at its position".into(),
                            |env| scene::set_robot_location(env, None),
                        );
                    }
                    for l in env.location_names() {
                        let chosen = at.as_deref() == Some(l);
                        if ui.selectable_label(chosen, l).clicked() && !chosen {
                            let l = l.to_string();
                            edits.push(
                                Section::Locations,
                                format!("The robot starts at '{l}'"),
                                move |env| scene::set_robot_location(env, Some(&l)),
                            );
                        }
                    }
                });
        })
        .response
        .on_hover_text(
            "simulation.robot.location (used when the robot has no position of its own)",
        );
    }
    if let Some(n) = add_row(
        ui,
        &mut state.new_location,
        "new_location",
        "new location name",
        "+ add location",
    ) {
        edits.push_then(
            Section::Locations,
            format!("Added location '{n}'"),
            move |env| scene::add_location(env, &n, [0.0; 3], [0.0, 0.0, 0.0, 1.0]),
            |s| s.new_location.clear(),
        );
    }
}

/// Above this many instances the Objects section lists them one line each (the selected one in full).
pub const COMPACT_INSTANCES: usize = 24;

fn objects(ui: &mut egui::Ui, state: &mut SceneEditorState, env: &Environment, edits: &mut Edits) {
    ui.label("Types");
    let types = env.object_names();
    for t in &types {
        ui.push_id(("object_type", *t), |ui| {
            ui.horizontal(|ui| {
                let key = format!("object:{t}");
                if let Some(new) = name_field(ui, &mut state.names, &key, t, "Rename (Enter)") {
                    let old = t.to_string();
                    edits.push(
                        Section::Objects,
                        format!("Renamed object type '{old}' to '{new}'"),
                        move |env| scene::rename_object_type(env, &old, &new),
                    );
                }
                if remove_button(ui, format!("Remove object type {t}")) {
                    let old = t.to_string();
                    edits.push(
                        Section::Objects,
                        format!("Removed object type '{old}'"),
                        move |env| scene::remove_object_type(env, &old),
                    );
                }
                let n = env
                    .instance_names()
                    .iter()
                    .filter(|i| env.instance_type(i) == Some(t))
                    .count();
                if n > 0 {
                    ui.weak(format!("{n} instance{}", if n == 1 { "" } else { "s" }));
                }
            });
        });
    }
    if let Some(n) = add_row(
        ui,
        &mut state.new_object,
        "new_object",
        "new object type",
        "+ add object type",
    ) {
        edits.push_then(
            Section::Objects,
            format!("Added object type '{n}'"),
            move |env| scene::add_object_type(env, &n),
            |s| s.new_object.clear(),
        );
    }
    let instances = env.instance_names();
    if instances.is_empty() {
        return;
    }
    ui.separator();
    ui.label("Instances (simulation)");
    let assets = env.asset_names();
    // Many instances: one line each, the full editor only for the selected one (pick it here or in 3D).
    let compact = instances.len() > COMPACT_INSTANCES;
    if compact {
        ui.weak(format!(
            "{} instances: select one (here or in the 3D view) to edit it",
            instances.len()
        ));
    }
    for name in instances {
        ui.push_id(("instance", name), |ui| {
            let Some(inst) = env.sim().and_then(|s| s.instance(name)) else {
                ui.horizontal(|ui| {
                    ui.strong(name);
                    ui.colored_label(RED, "not an object in the file; fix it in the JSON below");
                });
                return;
            };
            let item = SceneItem::Instance(name.to_string());
            if compact && !state.selection.is(&item) {
                ui.horizontal(|ui| {
                    select_label(ui, state, item, name);
                    let p = inst.body.position.unwrap_or([0.0; 3]);
                    ui.weak(format!(
                        "{} · {} · ({:.2}, {:.2}, {:.2})",
                        inst.type_name.as_deref().unwrap_or("?"),
                        inst.asset.as_deref().unwrap_or("?"),
                        p[0],
                        p[1],
                        p[2]
                    ));
                });
                return;
            }
            ui.horizontal_wrapped(|ui| {
                select_label(ui, state, SceneItem::Instance(name.to_string()), name);
                let ty = inst.type_name.as_deref().unwrap_or("?");
                egui::ComboBox::from_id_salt("type")
                    .selected_text(ty)
                    .width(80.0)
                    .show_ui(ui, |ui| {
                        for t in &types {
                            if ui.selectable_label(*t == ty, *t).clicked() && *t != ty {
                                let (i, t) = (name.to_string(), t.to_string());
                                edits.push(
                                    Section::Objects,
                                    format!("Instance '{i}' is now a '{t}'"),
                                    move |env| scene::set_instance_type(env, &i, &t),
                                );
                            }
                        }
                    });
                let how = inst.state.clone().unwrap_or(ObjectState::OnSomething);
                let word = match how {
                    ObjectState::InsideSomething => "in",
                    ObjectState::InsideHand => "held, from",
                    _ => "on",
                };
                ui.label(word)
                    .on_hover_text(format!("starts {how} (simulation.instances.{name}.asset)"));
                let on = inst.asset.as_deref().unwrap_or("?");
                egui::ComboBox::from_id_salt("asset")
                    .selected_text(on)
                    .width(80.0)
                    .show_ui(ui, |ui| {
                        for a in &assets {
                            if ui.selectable_label(*a == on, *a).clicked() && *a != on {
                                let (i, a) = (name.to_string(), a.to_string());
                                edits.push(
                                    Section::Objects,
                                    format!("Instance '{i}' now starts at '{a}'"),
                                    move |env| scene::set_instance_asset(env, &i, &a),
                                );
                            }
                        }
                    });
            });
            let p = inst.body.position.unwrap_or([0.0; 3]);
            let key = format!("instance_pose:{name}");
            let edited = ui.horizontal(|ui| {
                pose_editor(ui, &mut state.poses, &key, [p[0], p[1], p[2], 0.0], false)
            });
            if let Some(v) = edited.inner {
                let n = name.to_string();
                edits.push(
                    Section::Objects,
                    format!("Moved instance '{n}'"),
                    move |env| scene::set_instance_pose(env, &n, [v[0], v[1], v[2]]),
                );
            }
            hidden_properties(ui, state, name, inst.hidden.as_ref(), edits);
        });
        if !compact {
            ui.add_space(4.0);
        }
    }
}

fn hidden_properties(
    ui: &mut egui::Ui,
    state: &mut SceneEditorState,
    inst: &str,
    hidden: Option<&serde_json::Map<String, Value>>,
    edits: &mut Edits,
) {
    for (k, v) in hidden.into_iter().flatten() {
        ui.horizontal(|ui| {
            ui.add_space(12.0);
            match v {
                Value::Bool(b) => {
                    let mut b2 = *b;
                    if ui.checkbox(&mut b2, k.as_str()).changed() {
                        let (i, k) = (inst.to_string(), k.clone());
                        edits.push(
                            Section::Objects,
                            format!("Set {i}.{k} to {b2}"),
                            move |env| scene::set_instance_hidden(env, &i, &k, Value::Bool(b2)),
                        );
                    }
                }
                other => {
                    ui.label(k.as_str());
                    let shown = scene::hidden_value_text(other);
                    let key = format!("hidden:{inst}:{k}");
                    if let Some(text) = name_field(
                        ui,
                        &mut state.texts,
                        &key,
                        &shown,
                        "true, false, a number or text",
                    ) {
                        let value = scene::hidden_value_from_text(&text);
                        let (i, k) = (inst.to_string(), k.clone());
                        edits.push(
                            Section::Objects,
                            format!("Set {i}.{k} to {value}"),
                            move |env| scene::set_instance_hidden(env, &i, &k, value),
                        );
                    }
                }
            }
            if remove_button(ui, format!("Remove hidden property {k} of {inst}")) {
                let (i, k) = (inst.to_string(), k.clone());
                edits.push(Section::Objects, format!("Removed {i}.{k}"), move |env| {
                    scene::remove_instance_hidden(env, &i, &k)
                });
            }
        });
    }
    let (key, value) = state.new_hidden.entry(inst.to_string()).or_default();
    let add = ui
        .horizontal(|ui| {
            ui.add_space(12.0);
            ui.add(
                egui::TextEdit::singleline(key)
                    .id_salt("new_hidden_key")
                    .hint_text("property")
                    .desired_width(80.0),
            );
            ui.add(
                egui::TextEdit::singleline(value)
                    .id_salt("new_hidden_value")
                    .hint_text("value")
                    .desired_width(80.0),
            );
            ui.button("+ add property")
                .on_hover_text("A property only a visual check reveals")
                .clicked()
        })
        .inner;
    if add {
        let (i, k, v) = (
            inst.to_string(),
            key.trim().to_string(),
            scene::hidden_value_from_text(value),
        );
        let what = format!("Set {i}.{k} to {v}");
        let clear = i.clone();
        edits.push_then(
            Section::Objects,
            what,
            move |env| {
                if env
                    .sim()
                    .and_then(|s| s.instance(&i))
                    .is_some_and(|x| x.hidden_property(&k).is_some())
                {
                    return Err(format!(
                        "instance '{i}' already has a hidden property '{k}'"
                    ));
                }
                scene::set_instance_hidden(env, &i, &k, v)
            },
            move |s| {
                s.new_hidden.remove(&clear);
            },
        );
    }
}

/// The world the simulator derives when the file has no `simulation` block (see
/// [`crate::scene::derive_world`]), read-only, with a button that writes it into the file to edit.
fn derived_world(ui: &mut egui::Ui, env: &Environment, edits: &mut Edits) {
    let sim = scene::derive_simulation(env);
    let assets: Vec<(&str, &scene::Body)> = sim
        .assets
        .iter()
        .flat_map(|m| m.iter())
        .filter_map(|(k, e)| e.valid().map(|b| (k, b)))
        .collect();
    let instances: Vec<(&str, &scene::Instance)> = sim
        .instances
        .iter()
        .flat_map(|m| m.iter())
        .filter_map(|(k, e)| e.valid().map(|i| (k, i)))
        .collect();
    let fmt3 = |p: Option<[f64; 3]>| {
        p.map(|p| format!("({:.2}, {:.2}, {:.2})", p[0], p[1], p[2]))
            .unwrap_or_else(|| "?".into())
    };
    egui::CollapsingHeader::new(format!(
        "Derived world ({} assets, {} objects)",
        assets.len(),
        instances.len()
    ))
    .id_salt("scene_derived_world")
    .default_open(false)
    .show(ui, |ui| {
        ui.weak(
            "The file has no simulation block, so the simulator derives this world from the sections \
             above: assets in front of their locations, one empty, clean instance per object name.",
        );
        for (name, b) in &assets {
            let kind = if b.extra.get("kind").and_then(Value::as_str) == Some("container") {
                "container"
            } else {
                "surface"
            };
            let size = b
                .size
                .map(|s| format!("{:.2} × {:.2} × {:.2} m", s[0], s[1], s[2]))
                .unwrap_or_default();
            ui.label(format!(
                "{name}: {} {kind}, {size}, at {}",
                b.shape.as_ref().map(|s| s.name()).unwrap_or("box"),
                fmt3(b.position)
            ));
        }
        for (name, i) in &instances {
            ui.label(format!(
                "{name} ({}): {} {} at {}",
                i.type_name.as_deref().unwrap_or("?"),
                i.state.as_ref().map(|s| s.name()).unwrap_or("on_something"),
                i.asset.as_deref().unwrap_or("?"),
                fmt3(i.body.position)
            ));
        }
        if let Some(r) = sim.robot_start() {
            ui.label(format!(
                "robot starts at {}{}",
                r.location.as_deref().unwrap_or("the origin"),
                r.holding
                    .as_deref()
                    .map(|h| format!(", holding {h}"))
                    .unwrap_or_default()
            ));
        }
        if ui
            .button("Write derived world as simulation block")
            .on_hover_text(
                "Adds this world to the environment as an explicit simulation block, to edit poses \
                 and hidden properties (such as liquid in a cup); the run does not change",
            )
            .clicked()
        {
            edits.push(
                Section::Objects,
                "Wrote the derived world as a simulation block".into(),
                scene::write_derived_simulation,
            );
        }
    });
}

const STATES: [ObjectState; 5] = [
    ObjectState::OnSomething,
    ObjectState::InsideSomething,
    ObjectState::InsideHand,
    ObjectState::Closed,
    ObjectState::Open,
];

fn assets(ui: &mut egui::Ui, state: &mut SceneEditorState, env: &Environment, edits: &mut Edits) {
    // What a relation may name: object types, instances and assets.
    let mut candidates: Vec<&str> = env.object_names();
    candidates.extend(env.instance_names());
    candidates.extend(env.asset_names());
    for a in env.asset_names() {
        ui.push_id(("asset", a), |ui| {
            ui.horizontal(|ui| {
                select_label(ui, state, SceneItem::Asset(a.to_string()), "◎");
                let key = format!("asset:{a}");
                if let Some(new) = name_field(ui, &mut state.names, &key, a, "Rename (Enter)") {
                    let old = a.to_string();
                    edits.push(
                        Section::Assets,
                        format!("Renamed asset '{old}' to '{new}'"),
                        move |env| scene::rename_asset(env, &old, &new),
                    );
                }
                if remove_button(ui, format!("Remove asset {a}")) {
                    let old = a.to_string();
                    edits.push(
                        Section::Assets,
                        format!("Removed asset '{old}'"),
                        move |env| scene::remove_asset(env, &old),
                    );
                }
                let at = env.locations_of_asset(a);
                if !at.is_empty() {
                    ui.weak(format!("at {}", at.join(", ")));
                }
            });
            let listed = env.relations_of(a);
            ui.horizontal_wrapped(|ui| {
                ui.label("holds:");
                if listed.is_empty() {
                    ui.weak("nothing");
                }
                for r in &listed {
                    if ui
                        .button(format!("{r} ✖"))
                        .on_hover_text(format!("Remove {} from {a}", r.object))
                        .clicked()
                    {
                        let (a, o) = (a.to_string(), r.object.clone());
                        edits.push(
                            Section::Assets,
                            format!("Removed '{o}' from asset '{a}'"),
                            move |env| scene::unrelate_object_from_asset(env, &a, &o),
                        );
                    }
                }
            });
            let free: Vec<&str> = candidates
                .iter()
                .copied()
                .filter(|c| !listed.iter().any(|r| r.object == *c))
                .collect();
            if free.is_empty() {
                return;
            }
            let (object, st) = state
                .new_relation
                .entry(a.to_string())
                .or_insert_with(|| (String::new(), Some(ObjectState::OnSomething)));
            if !free.contains(&object.as_str()) {
                object.clear();
            }
            let clicked = ui
                .horizontal(|ui| {
                    ui.add_space(12.0);
                    egui::ComboBox::from_id_salt("relate_object")
                        .selected_text(if object.is_empty() {
                            "object…"
                        } else {
                            object.as_str()
                        })
                        .width(90.0)
                        .show_ui(ui, |ui| {
                            for c in &free {
                                ui.selectable_value(object, c.to_string(), *c);
                            }
                        });
                    egui::ComboBox::from_id_salt("relate_state")
                        .selected_text(st.as_ref().map(|s| s.name()).unwrap_or("no state"))
                        .width(110.0)
                        .show_ui(ui, |ui| {
                            ui.selectable_value(st, None, "no state");
                            for s in STATES {
                                let label = s.name().to_string();
                                ui.selectable_value(st, Some(s), label);
                            }
                        });
                    ui.add_enabled(!object.is_empty(), egui::Button::new("+ relate"))
                        .on_hover_text("List it in asset_object_relations")
                        .clicked()
                })
                .inner;
            if clicked {
                let (a, o, s) = (a.to_string(), object.clone(), st.clone());
                let shown = scene::Relation {
                    state: s.clone(),
                    state_arg: None,
                    object: o.clone(),
                };
                let clear = a.clone();
                edits.push_then(
                    Section::Assets,
                    format!("Asset '{a}' now holds \"{shown}\""),
                    move |env| scene::relate_object_to_asset(env, &a, &o, s),
                    move |s| {
                        if let Some(e) = s.new_relation.get_mut(&clear) {
                            e.0.clear();
                        }
                    },
                );
            }
        });
        ui.add_space(4.0);
    }
    if let Some(n) = add_row(
        ui,
        &mut state.new_asset,
        "new_asset",
        "new asset name",
        "+ add asset",
    ) {
        edits.push_then(
            Section::Assets,
            format!("Added asset '{n}'"),
            move |env| scene::add_asset(env, &n),
            |s| s.new_asset.clear(),
        );
    }
}
