//! The inspector of the selected node: its kind and, for actions and conditions, its call with each
//! argument edited through a choice of the scene's objects, assets or locations (free text otherwise).

use crate::actions::{ArgRole, DefKind};
use crate::scene::Scene;
use crate::tree::{Arg, Call, NodeId, NodeKind, Tree};

/// Draws the inspector for `id`; returns the new call when the user changed the name or an argument.
pub fn show(ui: &mut egui::Ui, tree: &Tree, id: NodeId, scene: &Scene) -> Option<Call> {
    let node = tree.get(id)?;
    ui.horizontal(|ui| {
        ui.strong(node.kind.label());
        if let Some(span) = node.span {
            ui.weak(format!("line {}, col {}", span.line, span.col));
        }
    });
    let call = match &node.kind {
        NodeKind::Action(c) | NodeKind::Condition(c) => c.clone(),
        _ => {
            ui.weak("Select an action or condition to edit its arguments; right-click a node for structure edits.");
            return None;
        }
    };
    let is_action = matches!(node.kind, NodeKind::Action(_));
    let env = &scene.environment;
    let mut new = call.clone();
    egui::Grid::new(("inspector", id.0))
        .num_columns(2)
        .striped(true)
        .show(ui, |ui| {
            ui.label("node");
            egui::ComboBox::from_id_salt(("node_name", id.0))
                .selected_text(&new.name)
                .show_ui(ui, |ui| {
                    for d in scene.actions.definitions() {
                        let usable = is_action || d.kind == DefKind::Condition;
                        if usable {
                            ui.selectable_value(&mut new.name, d.name.clone(), d.signature());
                        }
                    }
                });
            ui.end_row();
            let def = scene.actions.get(&new.name);
            if let Some(d) = def {
                if !d.description.is_empty() {
                    ui.label("");
                    ui.add(egui::Label::new(egui::RichText::new(&d.description).weak()).wrap());
                    ui.end_row();
                }
            }
            if new.name != call.name {
                // A different node: give it the arguments its definition takes, keeping those that fit.
                if let Some(d) = def {
                    new.args.resize(d.args.len(), Arg::Str(String::new()));
                }
            }
            for (i, arg) in new.args.iter_mut().enumerate() {
                let (name, role) = def
                    .and_then(|d| d.args.get(i))
                    .map(|a| (a.name.clone(), a.role))
                    .unwrap_or_else(|| (format!("arg {}", i + 1), ArgRole::Text));
                ui.label(format!("@{name}"));
                let choices: Vec<String> = match role {
                    ArgRole::Object => {
                        let mut v: Vec<String> =
                            env.object_names().iter().map(|s| s.to_string()).collect();
                        v.extend(env.instance_names().iter().map(|s| s.to_string()));
                        v
                    }
                    ArgRole::Asset => env.asset_names().iter().map(|s| s.to_string()).collect(),
                    ArgRole::Location => {
                        env.location_names().iter().map(|s| s.to_string()).collect()
                    }
                    ArgRole::Text => Vec::new(),
                };
                match arg {
                    Arg::Str(s) if !choices.is_empty() => {
                        egui::ComboBox::from_id_salt(("arg", id.0, i))
                            .selected_text(s.as_str())
                            .show_ui(ui, |ui| {
                                for c in &choices {
                                    ui.selectable_value(s, c.clone(), c);
                                }
                            });
                    }
                    Arg::Str(s) => {
                        ui.add(egui::TextEdit::singleline(s).desired_width(240.0));
                    }
                    Arg::Number(n) => {
                        ui.add(egui::DragValue::new(n));
                    }
                    Arg::Bool(b) => {
                        ui.checkbox(b, "");
                    }
                    other => {
                        ui.monospace(other.to_string());
                    }
                }
                ui.end_row();
            }
        });
    (new != call).then_some(new)
}
