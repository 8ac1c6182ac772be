//! The panels drawn over the core: the MDSL text, the run timeline, the graph with its inspector, the
//! 3D viewport with the head-camera inset, and the Scene tab. Each reads the [`AppCore`] and sends
//! [`Command`]s; what a panel owns (a text being typed, the soft-wrap toggle) lives in its own state.

use super::graph::{GraphAction, GraphEditor, GraphInput};
use super::highlight::{layout, Mark};
use super::scene_editor::SceneEditorState;
use super::scene_view::{SceneSelection, SceneView, ViewResult};
use super::viewport::{self, Orbit};
use crate::appcore::{AppCore, Command, TreeEdit};
use crate::exec::State;
use crate::render::RenderScene;
use crate::scene::Severity;
use crate::sim::{head_camera_at, scene_of_snapshot};
use crate::tree::NodeId;
use std::sync::Arc;

/// The MDSL text panel's own state: the text as typed (the core's text is taken over whenever it differs
/// from what the panel last took or sent, unless the user is typing), and the soft-wrap toggle (kept in
/// egui's memory).
#[derive(Default)]
pub struct TextPanel {
    text: String,
    /// The core's text as the panel last took it or sent it.
    synced: Option<String>,
    editing: bool,
    /// Wrap long lines to the panel instead of scrolling sideways.
    pub wrap: bool,
}

impl TextPanel {
    pub fn show(&mut self, ui: &mut egui::Ui, core: &AppCore, out: &mut Vec<Command>) {
        let doc = core.document();
        if self.synced.as_deref() != Some(doc.text.as_str()) && !self.editing {
            self.text = doc.text.clone();
            self.synced = Some(doc.text.clone());
        }
        ui.horizontal(|ui| {
            ui.heading("Tree (MDSL)");
            if doc.is_dirty() {
                ui.label("● unsaved").on_hover_text(
                    "The tree differs from its file (the autosaved session keeps it)",
                );
            }
            ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                // Kept in egui's persisted memory with the panel sizes, so the layout survives a restart.
                let id = egui::Id::new("mdsl_soft_wrap");
                self.wrap = ui.data_mut(|d| d.get_persisted(id)).unwrap_or(self.wrap);
                if ui
                    .checkbox(&mut self.wrap, "Wrap")
                    .on_hover_text("Wrap long lines to the panel (otherwise they scroll sideways)")
                    .changed()
                {
                    let wrap = self.wrap;
                    ui.data_mut(|d| d.insert_persisted(id, wrap));
                }
            });
        });
        if let Some(e) = &doc.text_error {
            ui.colored_label(
                egui::Color32::from_rgb(0xe5, 0x48, 0x48),
                format!(
                    "{}:{}: {} — the graph shows the last valid tree",
                    e.line, e.col, e.message
                ),
            );
        }
        let mut marks: Vec<Mark> = doc
            .findings
            .iter()
            .filter(|f| f.line > 0)
            .map(|f| Mark {
                line: f.line,
                col: f.col.max(1),
                error: f.severity == Severity::Error,
            })
            .collect();
        if let Some(e) = &doc.text_error {
            marks.push(Mark {
                line: e.line,
                col: e.col,
                error: true,
            });
        }
        let dark = ui.visuals().dark_mode;
        let wrap_on = self.wrap;
        let font = egui::TextStyle::Monospace.resolve(ui.style());
        let mut layouter = |ui: &egui::Ui, buf: &dyn egui::TextBuffer, wrap: f32| {
            let mut job = layout(buf.as_str(), &marks, dark, font.clone());
            // Without soft wrap long lines scroll sideways; with it they wrap at the panel's width.
            job.wrap.max_width = if wrap_on { wrap } else { f32::INFINITY };
            ui.fonts_mut(|f| f.layout_job(job))
        };
        let findings_height = (doc.findings.len().min(6) as f32) * 18.0 + 8.0;
        let scroll = if self.wrap {
            egui::ScrollArea::vertical()
        } else {
            egui::ScrollArea::both()
        };
        scroll
            .id_salt("text")
            .max_height((ui.available_height() - findings_height).max(80.0))
            .show(ui, |ui| {
                let r = ui.add(
                    egui::TextEdit::multiline(&mut self.text)
                        .id_salt("mdsl")
                        .code_editor()
                        .desired_width(f32::INFINITY)
                        .desired_rows(24)
                        .layouter(&mut layouter),
                );
                self.editing = r.has_focus();
                if r.changed() {
                    self.synced = Some(self.text.clone());
                    out.push(Command::SetTreeText(self.text.clone()));
                }
            });
        for f in &doc.findings {
            let c = if f.severity == Severity::Error {
                egui::Color32::from_rgb(0xe5, 0x48, 0x48)
            } else {
                egui::Color32::from_rgb(0xe0, 0xa0, 0x20)
            };
            ui.colored_label(c, format!("{}:{} {}", f.line, f.col, f.message));
        }
    }
}

/// The selected node's history in the run: each change of its state with the tick (click to show that
/// tick), and for visual checks the question, the answer, who answered and the image they saw.
fn node_history(ui: &mut egui::Ui, core: &AppCore, id: NodeId, out: &mut Vec<Command>) {
    let Some(r) = core.run() else {
        return;
    };
    let tree = core.document().tree();
    let Some(node) = tree.get(id) else {
        return;
    };
    let mut changes: Vec<(usize, u64, State)> = Vec::new();
    let mut last: Option<State> = None;
    for (i, f) in r.frames.iter().enumerate() {
        let s = f.states.get(id.0 as usize).copied().flatten();
        if s != last {
            if let Some(s) = s {
                changes.push((i, f.tick, s));
            }
            last = s;
        }
    }
    let ran = changes.iter().filter(|c| c.2 == State::Running).count();
    let ok = changes.iter().filter(|c| c.2 == State::Succeeded).count();
    let failed = changes.iter().filter(|c| c.2 == State::Failed).count();
    egui::CollapsingHeader::new(format!("History: {ran} run(s)"))
        .id_salt(("history", id.0))
        .default_open(true)
        .show(ui, |ui| {
            ui.label(format!("{ok} succeeded, {failed} failed"));
            egui::ScrollArea::vertical()
                .id_salt(("history_list", id.0))
                .max_height(160.0)
                .show(ui, |ui| {
                    if changes.is_empty() {
                        ui.weak("Not run yet.");
                    }
                    for (i, tick, s) in changes.iter().rev().take(200) {
                        let color = match s {
                            State::Failed => egui::Color32::from_rgb(0xe5, 0x48, 0x48),
                            State::Succeeded => egui::Color32::from_rgb(0x3c, 0xa0, 0x50),
                            _ => ui.visuals().text_color(),
                        };
                        let link = ui.add(
                            egui::Label::new(
                                egui::RichText::new(format!("tick {tick}: {}", s.as_str()))
                                    .color(color),
                            )
                            .sense(egui::Sense::click()),
                        );
                        if link.on_hover_text("Show this tick").clicked() {
                            out.push(Command::ShowFrame(*i));
                        }
                    }
                });
        });
    // A visual check's answers: the records of its question (answered from outside), else ground truth.
    let question = node.kind.call().and_then(|c| {
        c.args.iter().find_map(|a| match a {
            crate::tree::Arg::Str(s) => Some(s.clone()),
            _ => None,
        })
    });
    let Some(question) =
        question.filter(|_| node.kind.call().is_some_and(|c| c.name.ends_with("Check")))
    else {
        return;
    };
    let records: Vec<_> = r
        .run
        .visual_records()
        .iter()
        .filter(|v| v.question == question)
        .collect();
    ui.add(egui::Label::new(format!("Asks: \u{201c}{question}\u{201d}")).wrap());
    if records.is_empty() {
        if ok + failed > 0 {
            ui.weak("Answered by the simulator's ground truth (no image is sent).");
        }
        return;
    }
    for v in records.iter().rev().take(5) {
        let (answer, reason) = match &v.judgement {
            crate::sim::Judgement::Yes(r) => ("yes", r.as_str()),
            crate::sim::Judgement::No(r) => ("no", r.as_str()),
            crate::sim::Judgement::CannotJudge(r) => ("cannot judge", r.as_str()),
            crate::sim::Judgement::Pending => ("pending", ""),
        };
        let by = v
            .evidence
            .as_ref()
            .map(|e| e.model.clone())
            .unwrap_or_else(|| "ground truth".into());
        ui.group(|ui| {
            ui.label(format!("tick {}: {answer} (by {by})", v.tick));
            if !reason.is_empty() {
                ui.label(egui::RichText::new(reason).small().weak());
            }
            if let Some(png) = v
                .evidence
                .as_ref()
                .map(|e| &e.image_png)
                .filter(|p| !p.is_empty())
            {
                let key = format!("history-{}-{}-{}", id.0, v.tick, png.len());
                let tex = ui
                    .ctx()
                    .data_mut(|d| d.get_temp::<egui::TextureHandle>(egui::Id::new(&key)));
                let tex = tex.or_else(|| {
                    let (w, h, rgba) = super::chat::decode_png(png)?;
                    let img = egui::ColorImage::from_rgba_unmultiplied([w, h], &rgba);
                    let t = ui
                        .ctx()
                        .load_texture(&key, img, egui::TextureOptions::LINEAR);
                    ui.ctx()
                        .data_mut(|d| d.insert_temp(egui::Id::new(&key), t.clone()));
                    Some(t)
                });
                if let Some(t) = tex {
                    ui.image((t.id(), egui::vec2(192.0, 144.0)));
                }
            }
        });
    }
}

/// Marks on a strip under the timeline's slider: red where an action failed, blue where a visual check
/// was answered; hovering names it, clicking shows that tick.
fn markers(
    ui: &mut egui::Ui,
    r: &crate::appcore::RunState,
    slider: egui::Rect,
    out: &mut Vec<Command>,
) {
    let n = r.frames.len();
    let (strip, _) = ui.allocate_exact_size(egui::vec2(slider.width(), 10.0), egui::Sense::hover());
    if n < 2 {
        return;
    }
    let strip = egui::Rect::from_min_size(egui::pos2(slider.left(), strip.top()), strip.size());
    // The handle's radius keeps the slider's ends inset; the marks follow the same span.
    let inset = slider.height() / 2.0;
    let x_of =
        |i: usize| strip.left() + inset + (strip.width() - 2.0 * inset) * i as f32 / (n - 1) as f32;
    let frame_of = |tick: u64| r.frames.partition_point(|f| f.tick < tick).min(n - 1);
    let red = egui::Color32::from_rgb(0xe5, 0x48, 0x48);
    let blue = egui::Color32::from_rgb(0x3b, 0x82, 0xf6);
    let mut marks: Vec<(usize, egui::Color32, String)> = Vec::new();
    for e in r.run.sim_events() {
        if e.what == "failed" {
            marks.push((
                frame_of(e.tick),
                red,
                format!("tick {}: {} failed: {}", e.tick, e.action, e.detail),
            ));
        } else if e.what.starts_with("perceived") {
            marks.push((
                frame_of(e.tick),
                blue,
                format!("tick {}: {} {}", e.tick, e.action, e.what),
            ));
        }
    }
    let painter = ui.painter_at(strip);
    let pointer = ui.input(|i| i.pointer.hover_pos());
    let mut hovered: Option<(usize, String)> = None;
    for (i, color, text) in marks {
        let x = x_of(i);
        let rect = egui::Rect::from_min_max(
            egui::pos2(x - 1.5, strip.top()),
            egui::pos2(x + 1.5, strip.bottom()),
        );
        painter.rect_filled(rect, 0.0, color);
        if pointer.is_some_and(|p| rect.expand2(egui::vec2(2.0, 0.0)).contains(p)) {
            hovered = Some((i, text));
        }
    }
    if let Some((i, text)) = hovered {
        egui::Tooltip::always_open(
            ui.ctx().clone(),
            ui.layer_id(),
            egui::Id::new("timeline_mark"),
            egui::PopupAnchor::Pointer,
        )
        .show(|ui| ui.label(text));
        if ui.input(|inp| inp.pointer.primary_clicked()) {
            out.push(Command::ShowFrame(i));
        }
    }
}

/// The world-state tab: what is on or in each asset, what the robot holds, liquid, stains, dirt and doors
/// at the frame shown.
pub fn world_state(ui: &mut egui::Ui, core: &AppCore) {
    let Some(r) = core.run() else {
        ui.weak(core.run_error().unwrap_or("No run."));
        return;
    };
    let v = crate::appcore::world_view(r.run.world(), &r.shown().snapshot);
    ui.label(format!("At {:.1} s (tick {})", v.time, r.shown().tick));
    ui.label(match &v.held {
        Some(h) => format!("The robot holds {h}."),
        None => "The robot holds nothing.".into(),
    });
    egui::ScrollArea::vertical()
        .id_salt("world_state")
        .show(ui, |ui| {
            ui.strong("Assets");
            egui::Grid::new("world_assets")
                .striped(true)
                .num_columns(2)
                .show(ui, |ui| {
                    for a in &v.assets {
                        ui.label(&a.name);
                        let mut parts = Vec::new();
                        if !a.on.is_empty() {
                            parts.push(format!("on it: {}", a.on.join(", ")));
                        }
                        if !a.inside.is_empty() {
                            parts.push(format!("in it: {}", a.inside.join(", ")));
                        }
                        if a.liquid > 0.0 {
                            parts.push(format!("{:.0} ml liquid", a.liquid * 1000.0));
                        }
                        if a.dirt > 0.0 {
                            parts.push(format!("dirt {:.0}%", a.dirt * 100.0));
                        }
                        if let Some(open) = a.open {
                            parts.push(if open { "open" } else { "closed" }.into());
                        }
                        if parts.is_empty() {
                            parts.push("empty".into());
                        }
                        ui.label(parts.join("; "));
                        ui.end_row();
                    }
                });
            ui.separator();
            ui.strong("Objects");
            egui::Grid::new("world_objects")
                .striped(true)
                .num_columns(3)
                .show(ui, |ui| {
                    for o in &v.objects {
                        ui.label(&o.name);
                        ui.label(&o.place);
                        let mut parts = Vec::new();
                        if o.liquid > 0.0 {
                            parts.push(format!("{:.0} ml {}", o.liquid * 1000.0, o.liquid_kind));
                        } else {
                            parts.push("no liquid".into());
                        }
                        if let Some(s) = o.stain {
                            parts.push(format!("stained ({:.0}%)", s * 100.0));
                        }
                        ui.label(parts.join(", "));
                        ui.end_row();
                    }
                });
        });
}

/// The environment JSON being typed in the Scene tab: taken from the core whenever the scene changes.
#[derive(Default)]
pub struct SceneJson {
    text: String,
    revision: Option<u64>,
    /// Revert was pressed since the last Apply: the last refusal is not shown.
    reverted: bool,
}

impl SceneJson {
    /// The text, refreshed from the core's scene when it changed since.
    pub fn text_mut(&mut self, core: &AppCore) -> &mut String {
        if self.revision != Some(core.scene_revision()) {
            self.revision = Some(core.scene_revision());
            self.text = core.document().scene.environment.to_json_string();
            self.reverted = false;
        }
        &mut self.text
    }

    /// Drops what was typed: the scene's JSON again.
    pub fn revert(&mut self, core: &AppCore) {
        self.revision = None;
        self.text_mut(core);
        self.reverted = true;
    }
}

pub fn timeline(ui: &mut egui::Ui, core: &AppCore, out: &mut Vec<Command>) {
    let Some(r) = core.run() else {
        ui.colored_label(
            egui::Color32::from_rgb(0xe5, 0x48, 0x48),
            core.run_error().unwrap_or("No run."),
        );
        return;
    };
    let n = r.frames.len();
    ui.horizontal(|ui| {
        let root = r.root();
        ui.label(format!(
            "Tick {} / {} · {:.1} s simulated · tree {}",
            r.shown().tick,
            r.frames.last().map(|f| f.tick).unwrap_or(0),
            r.shown().snapshot.time,
            root.as_str()
        ));
        if let Some(why) = &r.paused_because {
            ui.label(format!("· paused: {why}"));
        }
        if !r.is_live() && ui.button("Back to live").clicked() {
            out.push(Command::ShowFrame(n - 1));
        }
    });
    let mut cursor = r.cursor;
    ui.spacing_mut().slider_width = ui.available_width() - 60.0;
    let slider = ui.add(egui::Slider::new(&mut cursor, 0..=n.saturating_sub(1)).show_value(false));
    if slider.changed() {
        out.push(Command::ShowFrame(cursor));
    }
    markers(ui, r, slider.rect, out);
    if let Some(step) = &r.shown().step {
        ui.label(format!("Now: {step}"));
    }
    let shown_tick = r.shown().tick;
    egui::ScrollArea::vertical()
        .id_salt("events")
        .stick_to_bottom(true)
        .show(ui, |ui| {
            for e in r
                .run
                .sim_events()
                .iter()
                .filter(|e| e.tick <= shown_tick && (e.what != "started"))
                .rev()
                .take(200)
                .collect::<Vec<_>>()
                .into_iter()
                .rev()
            {
                let failed = e.what == "failed";
                let text = format!(
                    "{:>5} {:6.1}s  {}  {}  {}  {}",
                    e.tick, e.time, e.action, e.step, e.what, e.detail
                );
                if failed {
                    ui.colored_label(egui::Color32::from_rgb(0xe5, 0x48, 0x48), text);
                } else {
                    ui.monospace(text);
                }
            }
        });
}

/// The 3D viewport: the run's world seen through the orbit camera with the scene-authoring layer
/// ([`super::scene_view`]: picking, overlays, the gizmo) and the head camera's inset.
#[allow(clippy::too_many_arguments)]
pub fn viewport(
    ui: &mut egui::Ui,
    core: &AppCore,
    orbit: &mut Orbit,
    has_gpu: bool,
    view: &mut SceneView,
    sel: &mut SceneSelection,
    out: &mut Vec<Command>,
) -> ViewResult {
    let rect = ui.available_rect_before_wrap();
    let response = ui.allocate_rect(rect, egui::Sense::click_and_drag());
    let Some(r) = core.run() else {
        let pan =
            response.dragged_by(egui::PointerButton::Secondary) || ui.input(|i| i.modifiers.shift);
        if response.dragged() {
            orbit.interact(response.drag_delta(), pan, 0.0);
        }
        ui.painter().text(
            rect.center(),
            egui::Align2::CENTER_CENTER,
            core.run_error().unwrap_or_default(),
            egui::FontId::proportional(14.0),
            egui::Color32::LIGHT_RED,
        );
        return ViewResult::default();
    };
    let frame = r.shown();
    let world = r.run.world();
    // The head camera inset, bottom right.
    let w = (rect.width() * 0.3).clamp(120.0, 360.0);
    let inset = egui::Rect::from_min_size(
        rect.right_bottom() - egui::vec2(w + 8.0, w * 0.75 + 8.0),
        egui::vec2(w, w * 0.75),
    );
    let mut shown: Option<Arc<RenderScene>> = None;
    let result = super::scene_view::show(
        ui,
        rect,
        inset,
        &response,
        core,
        orbit,
        view,
        sel,
        out,
        |ui, scene, camera| {
            let scene = Arc::new(scene);
            viewport::paint(ui, rect, 1, scene.clone(), camera, has_gpu);
            shown = Some(scene);
        },
    );
    // The inset shows the run as it is (without a drag's preview).
    let scene: Arc<RenderScene> = match shown {
        Some(s) if !view.dragging() => s,
        _ => Arc::new(scene_of_snapshot(
            world,
            &frame.snapshot,
            frame.focus.as_deref(),
        )),
    };
    viewport::paint(
        ui,
        inset,
        2,
        scene,
        head_camera_at(world, &frame.snapshot),
        has_gpu,
    );
    ui.painter().rect_stroke(
        inset,
        2.0,
        egui::Stroke::new(1.5, egui::Color32::WHITE),
        egui::StrokeKind::Outside,
    );
    ui.painter().text(
        inset.left_top() + egui::vec2(4.0, 2.0),
        egui::Align2::LEFT_TOP,
        "head camera",
        egui::FontId::proportional(12.0),
        egui::Color32::WHITE,
    );
    if let Some(f) = &frame.focus {
        ui.painter().text(
            rect.left_bottom() + egui::vec2(8.0, -8.0),
            egui::Align2::LEFT_BOTTOM,
            format!("target: {f}"),
            egui::FontId::proportional(13.0),
            egui::Color32::from_rgb(0xff, 0xa5, 0x20),
        );
    }
    result
}

pub fn graph(
    ui: &mut egui::Ui,
    core: &AppCore,
    graph: &mut GraphEditor,
    out: &mut Vec<Command>,
) -> Vec<GraphAction> {
    let doc = core.document();
    let states: Vec<Option<State>> = core
        .run()
        .map(|r| r.shown().states.clone())
        .unwrap_or_default();
    let state_of = |id: NodeId| states.get(id.0 as usize).copied().flatten();
    let changed = doc.changed_nodes();
    let findings = doc.findings_by_node();
    let names: Vec<String> = doc
        .scene
        .actions
        .names()
        .iter()
        .map(|s| s.to_string())
        .collect();
    let input = GraphInput {
        tree: doc.tree(),
        states: &state_of,
        changed: &changed,
        breakpoints: core.breakpoints(),
        findings: &findings,
        names: &names,
    };
    let selected = graph.selected();
    let mut edit = None;
    egui::Panel::right("inspector").resizable(true).default_size(230.0).max_size(320.0).show(ui, |ui| {
        ui.heading("Inspector");
        match selected {
            Some(id) => edit = super::inspector::show(ui, doc.tree(), id, &doc.scene).map(|c| (id, c)),
            None => {
                ui.weak("Click a node to inspect it; right-click for add, delete, wrap, unwrap, change kind and breakpoints; drag to reorder or move.");
            }
        }
        if let Some(id) = selected {
            ui.separator();
            node_history(ui, core, id, out);
        }
        if !core.breakpoints().is_empty() {
            ui.separator();
            ui.label(format!("{} breakpoint(s): the run pauses when such a node starts", core.breakpoints().len()));
        }
    });
    let actions = graph.show(ui, &input);
    if let Some((node, call)) = edit {
        out.push(Command::EditTree(TreeEdit::EditCall {
            node,
            name: call.name,
            args: call.args,
        }));
    }
    actions
}

pub fn scene(
    ui: &mut egui::Ui,
    core: &AppCore,
    editor: &mut SceneEditorState,
    json: &mut SceneJson,
    out: &mut Vec<Command>,
) {
    let doc = core.document();
    let checks = core.scene_checks();
    // The file's findings, then what a run would hit (layout, then the arm's reach).
    let mut findings = doc.scene_findings.clone();
    findings.extend(checks.layout.iter().cloned());
    findings.extend(checks.reach.iter().cloned());
    egui::ScrollArea::vertical().show(ui, |ui| {
        let env = &doc.scene.environment;
        let palette = &mut editor.palette;
        if let Some((environment, change)) =
            super::scene_palette::show(ui, env, palette, &mut editor.selection)
        {
            out.push(Command::SetEnvironment {
                environment: Box::new(environment),
                change,
            });
        }
        ui.separator();
        if let Some((environment, change)) =
            super::scene_editor::show_with(ui, env, editor, &findings)
        {
            out.push(Command::SetEnvironment {
                environment: Box::new(environment),
                change,
            });
        }
        ui.separator();
        let (checked, all) = checks.progress;
        match &checks.error {
            Some(e) => ui.colored_label(
                egui::Color32::from_rgb(0xe5, 0x48, 0x48),
                format!("The arm's reach was not checked: {e}"),
            ),
            None if checked < all => ui.weak(format!(
                "Checking the arm's reach: {checked} of {all} objects…"
            )),
            None => ui.weak(format!(
                "Checked: layout and the arm's reach for {all} object{} ({} warning{})",
                if all == 1 { "" } else { "s" },
                checks.layout.len() + checks.reach.len(),
                if checks.layout.len() + checks.reach.len() == 1 {
                    ""
                } else {
                    "s"
                }
            )),
        };
        for f in &findings {
            let c = if f.severity == Severity::Error {
                egui::Color32::from_rgb(0xe5, 0x48, 0x48)
            } else {
                egui::Color32::from_rgb(0xe0, 0xa0, 0x20)
            };
            ui.colored_label(c, format!("{}: {}", f.path, f.message));
        }
        ui.horizontal(|ui| {
            ui.label("Environment JSON");
            if ui.button("Apply").clicked() {
                out.push(Command::ApplySceneJson(json.text_mut(core).clone()));
            }
            if ui.button("Revert").clicked() {
                json.revert(core);
            }
        });
        if let Some(e) = core.scene_error().filter(|_| !json.reverted) {
            ui.colored_label(egui::Color32::from_rgb(0xe5, 0x48, 0x48), e);
        }
        egui::ScrollArea::both()
            .id_salt("scene_json")
            .max_height(360.0)
            .show(ui, |ui| {
                ui.add(
                    egui::TextEdit::multiline(json.text_mut(core))
                        .id_salt("scene_json_text")
                        .code_editor()
                        .desired_width(f32::INFINITY),
                );
            });
    });
}
