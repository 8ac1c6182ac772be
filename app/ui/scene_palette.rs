//! The Scene tab's building tools, above the structured editor: the palette (add a box, a table, an open
//! container or a cabinet with a door at a location; a cup, a bottle, a cloth or a cookie on an asset, with
//! its size and hidden properties) and the selection's bar (rename in place, duplicate, delete). Each
//! action is one scene edit made with the functions of [`crate::scene`] on a copy, so a refusal changes
//! nothing and says why; the new or renamed thing becomes the selection.

use super::scene_view::{edits, SceneItem, SceneSelection};
use crate::scene::{self, Environment, Template};
use serde_json::{Map, Value};

const RED: egui::Color32 = egui::Color32::from_rgb(0xe5, 0x48, 0x48);

/// What the palette remembers between frames.
#[derive(Debug, Clone)]
pub struct PaletteState {
    /// The chosen template: `(is_asset, id)`.
    pub choice: (bool, String),
    /// Its size as typed, metres.
    pub size: [f64; 3],
    /// Where: a location for an asset, an asset for an object (empty: the first one).
    pub target: String,
    /// An object starts with liquid in it.
    pub liquid: bool,
    /// Which liquid.
    pub liquid_kind: String,
    /// An object starts stained (empty but used).
    pub stained: bool,
    /// An asset's dirt, 0 to 1.
    pub dirt: f64,
    /// The selection's name being typed: (item, text).
    pub rename: Option<(SceneItem, String)>,
    /// The last refusal.
    pub error: Option<String>,
}

impl Default for PaletteState {
    fn default() -> Self {
        let mut s = PaletteState {
            choice: (false, "cup".into()),
            size: [0.08, 0.08, 0.1],
            target: String::new(),
            liquid: false,
            liquid_kind: "coffee".into(),
            stained: false,
            dirt: 0.0,
            rename: None,
            error: None,
        };
        if let Some(t) = scene::palette().object("cup") {
            s.take_template(false, t);
        }
        s
    }
}

impl PaletteState {
    /// Chooses template `t` and takes its defaults (size, hidden properties, dirt).
    pub fn take_template(&mut self, is_asset: bool, t: &Template) {
        self.choice = (is_asset, t.id.clone());
        self.size = t.size;
        self.liquid = t.hidden.get("contains_liquid").and_then(Value::as_bool) == Some(true);
        if let Some(k) = t.hidden.get("liquid").and_then(Value::as_str) {
            self.liquid_kind = k.to_string();
        }
        self.stained = t.hidden.get("stained").and_then(Value::as_bool) == Some(true);
        self.dirt = t.dirt.unwrap_or(0.0);
    }

    fn template(&self) -> Option<&'static Template> {
        let p = scene::palette();
        if self.choice.0 {
            p.asset(&self.choice.1)
        } else {
            p.object(&self.choice.1)
        }
    }

    /// The hidden properties a new object gets: the template's, with liquid and stain as chosen.
    pub fn hidden(&self, t: &Template) -> Map<String, Value> {
        let mut h = t.hidden.clone();
        let liquid_known = h.contains_key("contains_liquid") || self.liquid;
        if liquid_known {
            h.insert("contains_liquid".into(), Value::Bool(self.liquid));
            if self.liquid {
                h.insert(
                    "liquid".into(),
                    Value::String(self.liquid_kind.trim().to_string()),
                );
            } else {
                h.shift_remove("liquid");
            }
        }
        if h.contains_key("stained") || self.stained {
            h.insert("stained".into(), Value::Bool(self.stained));
        }
        h
    }
}

/// Adds what the palette describes to `env`: the new environment, what changed and the new item.
pub fn add_from_palette(
    env: &Environment,
    p: &PaletteState,
) -> Result<(Environment, String, SceneItem), String> {
    let t = p
        .template()
        .ok_or_else(|| format!("no palette item '{}'", p.choice.1))?;
    let mut e = env.clone();
    if p.choice.0 {
        let loc = if p.target.is_empty() {
            env.location_names().first().map(|s| s.to_string())
        } else {
            Some(p.target.clone())
        };
        let mut t = t.clone();
        t.dirt = Some(p.dirt).filter(|d| *d > 0.0);
        let name = scene::add_asset_at(&mut e, &t, loc.as_deref(), p.size)?;
        let at = loc.map(|l| format!(" at '{l}'")).unwrap_or_default();
        Ok((
            e,
            format!("Added {} '{name}'{at}", t.label.to_lowercase()),
            SceneItem::Asset(name),
        ))
    } else {
        let asset = if p.target.is_empty() {
            env.asset_names()
                .first()
                .map(|s| s.to_string())
                .ok_or("add an asset first: objects stand on or in assets")?
        } else {
            p.target.clone()
        };
        let name = scene::add_object_from(&mut e, t, &asset, p.size, p.hidden(t))?;
        Ok((
            e,
            format!("Added {} '{name}' on '{asset}'", t.label.to_lowercase()),
            SceneItem::Instance(name),
        ))
    }
}

/// Draws the palette and the selection's bar; returns the edit made (new environment and what changed).
pub fn show(
    ui: &mut egui::Ui,
    env: &Environment,
    state: &mut PaletteState,
    sel: &mut SceneSelection,
) -> Option<(Environment, String)> {
    let mut result = None;
    egui::CollapsingHeader::new("Add to the scene")
        .id_salt("scene_palette")
        .default_open(true)
        .show(ui, |ui| {
            let palette = scene::palette();
            ui.horizontal_wrapped(|ui| {
                ui.label("Assets:");
                for t in &palette.assets {
                    let on = state.choice == (true, t.id.clone());
                    if ui.selectable_label(on, &t.label).clicked() && !on {
                        state.take_template(true, t);
                        state.target.clear();
                    }
                }
            });
            ui.horizontal_wrapped(|ui| {
                ui.label("Objects:");
                for t in &palette.objects {
                    let on = state.choice == (false, t.id.clone());
                    if ui.selectable_label(on, &t.label).clicked() && !on {
                        state.take_template(false, t);
                        state.target.clear();
                    }
                }
            });
            ui.horizontal_wrapped(|ui| {
                ui.label("size");
                for (i, a) in ["x ", "y ", "z "].into_iter().enumerate() {
                    ui.add(
                        egui::DragValue::new(&mut state.size[i])
                            .speed(0.005)
                            .range(0.005..=5.0)
                            .max_decimals(3)
                            .prefix(a)
                            .suffix(" m"),
                    );
                }
            });
            ui.horizontal_wrapped(|ui| {
                let (word, options): (&str, Vec<&str>) = if state.choice.0 {
                    ("at", env.location_names())
                } else {
                    ("on", env.asset_names())
                };
                ui.label(word);
                if !state.target.is_empty() && !options.contains(&state.target.as_str()) {
                    state.target.clear();
                }
                // Unless chosen here, the target is the selected location (for an asset) or asset
                // (for an object), else the first one.
                let selected = match (&sel.item, state.choice.0) {
                    (Some(SceneItem::Location(n)), true) | (Some(SceneItem::Asset(n)), false) => {
                        Some(n.clone())
                    }
                    _ => None,
                };
                let shown = if state.target.is_empty() {
                    selected
                        .clone()
                        .or_else(|| options.first().map(|o| o.to_string()))
                        .unwrap_or_else(|| "—".into())
                } else {
                    state.target.clone()
                };
                egui::ComboBox::from_id_salt("palette_target")
                    .selected_text(shown)
                    .width(110.0)
                    .show_ui(ui, |ui| {
                        for o in &options {
                            ui.selectable_value(&mut state.target, o.to_string(), *o);
                        }
                    });
                if state.choice.0 {
                    ui.label("dirt");
                    ui.add(egui::Slider::new(&mut state.dirt, 0.0..=1.0).max_decimals(2))
                        .on_hover_text(
                            "How dirty its top starts (what wiping removes); 0 is clean",
                        );
                } else {
                    ui.checkbox(&mut state.liquid, "liquid").on_hover_text(
                        "Starts with liquid in it (hidden: contains_liquid, liquid)",
                    );
                    if state.liquid {
                        ui.add(
                            egui::TextEdit::singleline(&mut state.liquid_kind)
                                .desired_width(60.0)
                                .id_salt("palette_liquid"),
                        );
                    }
                    ui.checkbox(&mut state.stained, "stained")
                        .on_hover_text("Starts empty but stained, as a used cup (hidden: stained)");
                }
                if ui.button("+ Add").clicked() {
                    let mut asked = state.clone();
                    if asked.target.is_empty() {
                        asked.target = selected.unwrap_or_default();
                    }
                    match add_from_palette(env, &asked) {
                        Ok((e, change, item)) => {
                            state.error = None;
                            sel.item = Some(item);
                            sel.reveal = true;
                            result = Some((e, change));
                        }
                        Err(e) => state.error = Some(e),
                    }
                }
            });
            if let Some(e) = &state.error {
                ui.colored_label(RED, format!("Refused: {e}"));
            }
        });
    if let Some(r) = selection_bar(ui, env, state, sel) {
        result = Some(r);
    }
    result
}

/// The selection's bar: its name (renamed in place with Enter), Duplicate and Delete.
fn selection_bar(
    ui: &mut egui::Ui,
    env: &Environment,
    state: &mut PaletteState,
    sel: &mut SceneSelection,
) -> Option<(Environment, String)> {
    let item = sel.item.clone()?;
    let exists = match &item {
        SceneItem::Location(n) => env.is_location(n),
        SceneItem::Asset(n) => env.is_asset(n),
        SceneItem::Instance(n) => env.instance_names().contains(&n.as_str()),
    };
    if !exists {
        return None;
    }
    let mut out = None;
    ui.horizontal(|ui| {
        ui.label(format!("Selected {}:", item.kind()));
        match item_actions(ui, env, &mut state.rename, &item, "palette") {
            Some(Ok((e, change, new))) => {
                state.error = None;
                sel.item = new;
                out = Some((e, change));
            }
            Some(Err(e)) => state.error = Some(e),
            None => {}
        }
    });
    out
}

/// An edit of the selection: the new environment, what changed and the selection after it.
pub type ItemEdit = (Environment, String, Option<SceneItem>);

/// A rename field, Duplicate and Delete for `item` (the Scene tab's bar and the 3D viewport's row share
/// it). Returns the edit asked for: the new environment, what changed and the selection after it.
pub fn item_actions(
    ui: &mut egui::Ui,
    env: &Environment,
    rename: &mut Option<(SceneItem, String)>,
    item: &SceneItem,
    salt: &str,
) -> Option<Result<ItemEdit, String>> {
    let mut text = match rename {
        Some((it, t)) if it == item => t.clone(),
        _ => item.name().to_string(),
    };
    let r = ui
        .add(
            egui::TextEdit::singleline(&mut text)
                .id_salt((salt, "rename"))
                .desired_width(110.0),
        )
        .on_hover_text("Rename: type and press Enter (Escape reverts); references follow");
    let mut asked = None;
    if r.has_focus() || r.changed() {
        *rename = Some((item.clone(), text.clone()));
    }
    if r.lost_focus() {
        *rename = None;
        let escape = ui.input(|i| i.key_pressed(egui::Key::Escape));
        if !escape && text.trim() != item.name() {
            asked = Some(edits::rename_item(env, item, &text).map(|(e, c, n)| (e, c, Some(n))));
        }
    }
    if ui
        .button("Duplicate")
        .on_hover_text("A copy beside it, under the next free name")
        .clicked()
    {
        asked = Some(edits::duplicate_item(env, item).map(|(e, c, n)| (e, c, Some(n))));
    }
    if ui
        .button("Delete")
        .on_hover_text("Remove it and the references to it (refused while something depends on it)")
        .clicked()
    {
        asked = Some(edits::delete_item(env, item).map(|(e, c)| (e, c, None)));
    }
    asked
}
