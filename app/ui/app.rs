//! The app shell: one window with the 3D viewport, the tree graph, the MDSL text, the scene, the chat
//! and the run timeline. Data flows one way: files -> document -> run -> frames -> views; views send
//! edits back through the document's undoable editor.

use super::document::Document;
use super::graph::{GraphAction, GraphEditor, GraphInput};
use super::highlight::{layout, Mark};
use super::run_state::{PerceptionKind, RunState};
use super::viewport::{self, Orbit};
use crate::exec::State;
use crate::render::RenderScene;
use crate::scene::{Scene, Severity};
use crate::sim::{head_camera_at, scene_of_snapshot, Setup};
use crate::tree::NodeId;
use std::collections::HashSet;
use std::path::PathBuf;
use std::sync::Arc;

#[path = "chat.rs"]
mod chat;
pub use chat::{ChatSession, ChatState, Entry as ChatEntry, ModelSettings, ProviderKind};
#[path = "web.rs"]
mod web;
#[cfg(target_arch = "wasm32")]
#[path = "web_browser.rs"]
pub(super) mod web_browser;

/// The built-in cafe demo, embedded so the app opens on it anywhere (the files in `scenes/cafe`).
pub mod demo {
    /// The cafe environment.
    pub const ENVIRONMENT: &str = include_str!("../../scenes/cafe/environment.json");
    /// The cafe's action definitions.
    pub const ACTIONS: &str = include_str!("../../scenes/cafe/actions.json5");
    /// The paper's tree.
    pub const TREE: &str = include_str!("../../scenes/cafe/trees/clear_cups.mdsl");
}

/// How the app was asked to start.
#[derive(Debug, Clone, Default)]
pub struct StartOptions {
    /// A scene folder to open instead of the demo.
    pub scene: Option<PathBuf>,
    /// A tree file to open.
    pub tree: Option<PathBuf>,
    /// Take a screenshot of the whole window after a few frames, save it here, and exit.
    pub screenshot: Option<PathBuf>,
    /// With `screenshot`: also write where each panel and graph node was drawn (JSON, physical pixels).
    pub layout: Option<PathBuf>,
    /// Do not restore or write the autosaved session (tests, screenshots).
    pub no_session: bool,
    /// On a first launch (no session restored) on the built-in cafe demo, replay the shipped recording
    /// in the chat: its instruction, its reply, the tree it became as version 1 (the app binary sets this;
    /// tests that want an empty chat leave it off).
    pub first_launch_demo: bool,
}

/// A file dialog the app is waiting for.
#[cfg(not(target_arch = "wasm32"))]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum DialogKind {
    OpenScene,
    OpenTree,
    SaveTree,
}

/// Something that replaces the document, held back while the user decides about unsaved changes.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(target_arch = "wasm32", allow(dead_code))]
enum Pending {
    Demo,
    Open(PathBuf),
}

/// Which tab the left column shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum LeftTab {
    Chat,
    Scene,
}

/// The whole app.
pub struct BtApp {
    doc: Document,
    setup: Option<Setup>,
    run: Option<RunState>,
    run_error: Option<String>,
    graph: GraphEditor,
    breakpoints: HashSet<NodeId>,
    orbit: Orbit,
    has_gpu: bool,
    left: LeftTab,
    status: String,
    scene_json: String,
    scene_json_error: Option<String>,
    seed: u64,
    misjudge: f64,
    speed: f32,
    start: StartOptions,
    frames_drawn: u64,
    screenshot_requested: bool,
    last_autosave: f64,
    autosaved_text: String,
    autosaved_chat: ChatSession,
    chat: chat::ChatState,
    use_vlm: bool,
    /// "Ask me": a person answers visual checks (see `ask.rs`); not kept in the session.
    ask_person: bool,
    /// The "Evaluate" window (see `eval_panel.rs`).
    #[cfg(not(target_arch = "wasm32"))]
    eval: super::eval_panel::EvalPanel,
    scene_editor: super::scene_editor::SceneEditorState,
    recent: Vec<PathBuf>,
    pending_discard: Option<Pending>,
    #[cfg(not(target_arch = "wasm32"))]
    pending_dialog: Option<(DialogKind, std::sync::mpsc::Receiver<Option<PathBuf>>)>,
    #[cfg(target_arch = "wasm32")]
    web: web_browser::WebState,
}

fn demo_scene() -> Scene {
    let mut s = Scene::from_strs("cafe", demo::ENVIRONMENT, demo::ACTIONS)
        .expect("the built-in demo scene is valid");
    s.trees.push(crate::scene::TreeFile {
        name: "clear_cups".into(),
        text: demo::TREE.into(),
    });
    s
}

impl BtApp {
    /// The "Evaluate" window's state (tests fill in its fields as a user would type them).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn eval_panel_mut(&mut self) -> &mut super::eval_panel::EvalPanel {
        &mut self.eval
    }

    /// Builds the app from eframe's creation context (installs the 3D viewport's GPU objects).
    pub fn new(cc: &eframe::CreationContext<'_>, start: StartOptions) -> BtApp {
        let has_gpu = match cc.wgpu_render_state.as_ref() {
            Some(rs) => {
                viewport::install(rs);
                true
            }
            None => false,
        };
        if start.screenshot.is_some() {
            // A screenshot shows the first launch: no panel sizes or graph view from an earlier run.
            cc.egui_ctx.memory_mut(|m| *m = egui::Memory::default());
        }
        Self::with_gpu(has_gpu, start)
    }

    /// Builds the app state; `has_gpu` says whether the viewport's GPU objects were installed.
    pub fn with_gpu(has_gpu: bool, start: StartOptions) -> BtApp {
        let restored = if start.no_session || start.scene.is_some() || start.tree.is_some() {
            None
        } else {
            super::session::load()
        };
        let mut status = String::new();
        let scene_dir = start
            .scene
            .clone()
            .or_else(|| restored.as_ref().and_then(|s| s.scene_dir.clone()));
        let scene = match &scene_dir {
            Some(dir) => match load_scene(dir) {
                Ok(s) => s,
                Err(e) => {
                    status = format!(
                        "Could not open {}: {e}. Showing the cafe demo.",
                        dir.display()
                    );
                    demo_scene()
                }
            },
            None => demo_scene(),
        };
        let mut tree_text = restored.as_ref().and_then(|s| s.tree_text.clone());
        let mut tree_path = restored.as_ref().and_then(|s| s.tree_path.clone());
        if let Some(p) = &start.tree {
            match std::fs::read_to_string(p) {
                Ok(t) => {
                    tree_text = Some(t);
                    tree_path = Some(p.clone());
                }
                Err(e) => status = format!("Could not read {}: {e}", p.display()),
            }
        }
        if status.is_empty() {
            status = format!(
                "Ready: the {} scene. Press Play to run the tree.",
                scene.name
            );
        }
        let mut doc = Document::new(scene, scene_dir, tree_text);
        doc.tree_path = tree_path;
        if restored.is_some() {
            status = "Restored the last session.".into();
        }
        let scene_json = doc.scene.environment.to_json_string();
        let mut app = BtApp {
            doc,
            setup: None,
            run: None,
            run_error: None,
            graph: GraphEditor::new(),
            breakpoints: HashSet::new(),
            orbit: Orbit::default(),
            has_gpu,
            left: LeftTab::Chat,
            status,
            scene_json,
            scene_json_error: None,
            seed: restored.as_ref().map(|s| s.seed).unwrap_or(1),
            misjudge: restored.as_ref().map(|s| s.misjudge).unwrap_or(0.0),
            speed: restored.as_ref().map(|s| s.speed).unwrap_or(4.0),
            start,
            frames_drawn: 0,
            screenshot_requested: false,
            last_autosave: 0.0,
            autosaved_text: String::new(),
            autosaved_chat: ChatSession::default(),
            chat: chat::ChatState::new(restored.as_ref().and_then(|s| s.chat.clone())),
            use_vlm: restored.as_ref().is_some_and(|s| s.use_vlm),
            ask_person: false,
            #[cfg(not(target_arch = "wasm32"))]
            eval: Default::default(),
            scene_editor: Default::default(),
            recent: restored
                .as_ref()
                .map(|s| s.recent.clone())
                .unwrap_or_default(),
            pending_discard: None,
            #[cfg(not(target_arch = "wasm32"))]
            pending_dialog: None,
            #[cfg(target_arch = "wasm32")]
            web: Default::default(),
        };
        app.rebuild_world();
        if restored.is_none() && app.start.first_launch_demo {
            app.queue_first_launch_demo();
        }
        app
    }

    /// The document (for tests).
    pub fn document(&self) -> &Document {
        &self.doc
    }

    /// The run (for tests).
    pub fn run_state(&self) -> Option<&RunState> {
        self.run.as_ref()
    }

    /// Rebuilds the simulated world and a fresh run of the current tree.
    fn rebuild_world(&mut self) {
        self.setup = match Setup::with_cafe_bot(
            self.doc.scene.environment.clone(),
            self.doc.scene.actions.clone(),
        ) {
            Ok(s) => Some(s),
            Err(e) => {
                self.run_error = Some(e);
                None
            }
        };
        self.reset_run();
    }

    fn reset_run(&mut self) {
        let Some(setup) = &self.setup else {
            self.run = None;
            return;
        };
        self.chat.visual_error = None;
        let perception = if self.ask_person {
            PerceptionKind::Ask
        } else if self.use_vlm {
            PerceptionKind::Vlm
        } else if self.misjudge > 0.0 {
            PerceptionKind::Misjudging(self.misjudge)
        } else {
            PerceptionKind::Truth
        };
        match RunState::new(setup, self.doc.tree(), self.seed, perception) {
            Ok(mut r) => {
                r.speed = self.speed;
                self.run = Some(r);
                self.run_error = None;
            }
            Err(e) => {
                self.run = None;
                self.run_error = Some(e);
            }
        }
    }

    fn apply_graph_actions(&mut self, actions: Vec<GraphAction>) {
        let mut changed = false;
        for a in actions {
            let before = self.doc.tree().clone();
            let r = match a {
                GraphAction::Select(_) => Ok(()),
                GraphAction::Insert {
                    parent,
                    index,
                    kind,
                } => self.doc.editor.insert(parent, index, kind).map(|_| ()),
                GraphAction::Delete(n) => self.doc.editor.delete(n),
                GraphAction::Move {
                    node,
                    parent,
                    index,
                } => self.doc.editor.move_node(node, parent, index),
                GraphAction::Wrap { node, kind } => self.doc.editor.wrap(node, kind).map(|_| ()),
                GraphAction::Unwrap(n) => self.doc.editor.unwrap(n).map(|_| ()),
                GraphAction::ChangeKind { node, kind } => self.doc.editor.change_kind(node, kind),
                GraphAction::ToggleBreakpoint(n) => {
                    if !self.breakpoints.remove(&n) {
                        self.breakpoints.insert(n);
                    }
                    Ok(())
                }
            };
            match r {
                Ok(()) => {
                    if self.doc.tree() != &before {
                        self.doc.previous = Some(before);
                        changed = true;
                    }
                }
                Err(e) => self.status = format!("Edit refused: {e}"),
            }
        }
        if changed {
            self.doc.tree_changed();
            self.reset_run();
        }
    }

    fn toolbar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            ui.menu_button("File", |ui| {
                #[cfg(not(target_arch = "wasm32"))]
                {
                    if ui.button("Open scene folder…").clicked() {
                        ui.close();
                        self.dialog(DialogKind::OpenScene);
                    }
                    if ui.button("Open tree…").clicked() {
                        ui.close();
                        self.dialog(DialogKind::OpenTree);
                    }
                    if ui.button("Save tree").clicked() {
                        ui.close();
                        match self.doc.tree_path.clone() {
                            Some(p) => self.save_tree_to(p),
                            None => self.dialog(DialogKind::SaveTree),
                        }
                    }
                    if ui.button("Save tree as…").clicked() {
                        ui.close();
                        self.dialog(DialogKind::SaveTree);
                    }
                    ui.menu_button("Recent", |ui| {
                        if self.recent.is_empty() {
                            ui.weak("nothing yet");
                        }
                        for p in self.recent.clone() {
                            if ui.button(p.display().to_string()).clicked() {
                                ui.close();
                                self.request_open(p);
                            }
                        }
                    });
                }
                #[cfg(target_arch = "wasm32")]
                self.web_file_menu(ui);
                if ui.button("Open the cafe demo").clicked() {
                    ui.close();
                    self.guarded(Pending::Demo);
                }
            });
            ui.menu_button("Edit", |ui| {
                if ui
                    .add_enabled(self.doc.editor.can_undo(), egui::Button::new("Undo"))
                    .clicked()
                {
                    self.doc.undo();
                    self.reset_run();
                    ui.close();
                }
                if ui
                    .add_enabled(self.doc.editor.can_redo(), egui::Button::new("Redo"))
                    .clicked()
                {
                    self.doc.redo();
                    self.reset_run();
                    ui.close();
                }
            });
            #[cfg(not(target_arch = "wasm32"))]
            if ui.button("Evaluate…").clicked() {
                self.eval.open = true;
            }
            #[cfg(target_arch = "wasm32")]
            ui.menu_button("Evaluate…", |ui| {
                ui.label("Evaluation runs natively: use the desktop app or `bt-builder eval SUITE --out DIR`.");
            });
            ui.separator();
            let playing = self.run.as_ref().is_some_and(|r| r.playing);
            if ui
                .button(if playing { "⏸ Pause" } else { "▶ Play" })
                .clicked()
            {
                if let Some(r) = &mut self.run {
                    if r.finished() {
                        self.reset_run();
                    }
                }
                if let Some(r) = &mut self.run {
                    r.playing = !playing;
                    r.paused_because = None;
                }
            }
            if ui
                .button("Step")
                .on_hover_text("One tick of the tree (0.1 s)")
                .clicked()
            {
                if let Some(r) = &mut self.run {
                    r.playing = false;
                    r.step_tick();
                }
            }
            if ui
                .button("Step low-level")
                .on_hover_text("Run until the robot's low-level step changes")
                .clicked()
            {
                if let Some(r) = &mut self.run {
                    r.playing = false;
                    r.step_low_level(&self.breakpoints);
                }
            }
            if ui.button("⟲ Reset").clicked() {
                self.reset_run();
            }
            ui.label("Speed");
            if ui
                .add(
                    egui::Slider::new(&mut self.speed, 0.25..=64.0)
                        .logarithmic(true)
                        .suffix("×"),
                )
                .changed()
            {
                if let Some(r) = &mut self.run {
                    r.speed = self.speed;
                }
            }
            ui.label("Seed");
            if ui.add(egui::DragValue::new(&mut self.seed)).changed() {
                self.reset_run();
            }
            ui.label("Perception");
            let before = (self.misjudge, self.use_vlm, self.ask_person);
            egui::ComboBox::from_id_salt("perception")
                .selected_text(if self.ask_person {
                    "ask me".to_string()
                } else if self.use_vlm {
                    "VLM (model in chat settings)".to_string()
                } else if self.misjudge > 0.0 {
                    format!("truth, misjudge {:.0}%", self.misjudge * 100.0)
                } else {
                    "ground truth".into()
                })
                .show_ui(ui, |ui| {
                    if ui.selectable_label(!self.use_vlm && !self.ask_person && self.misjudge == 0.0, "ground truth").clicked() {
                        self.use_vlm = false;
                        self.ask_person = false;
                        self.misjudge = 0.0;
                    }
                    ui.selectable_value(
                        &mut self.misjudge,
                        0.2,
                        "truth, misjudge stained cups 20%",
                    );
                    ui.selectable_value(
                        &mut self.misjudge,
                        1.0,
                        "truth, always misjudge stained cups",
                    );
                    if ui
                        .selectable_label(self.use_vlm, "VLM (model in chat settings)")
                        .on_hover_text("Each visual check sends the head-camera image and the node's text to the model")
                        .clicked()
                    {
                        self.use_vlm = true;
                        self.ask_person = false;
                    }
                    if ui
                        .selectable_label(self.ask_person, "ask me")
                        .on_hover_text("Each visual check pauses the run and asks you, with the head-camera image")
                        .clicked()
                    {
                        self.ask_person = true;
                        self.use_vlm = false;
                    }
                });
            if (self.use_vlm || self.ask_person) && self.misjudge != before.0 {
                self.use_vlm = false;
                self.ask_person = false;
            }
            if (self.misjudge, self.use_vlm, self.ask_person) != before {
                self.reset_run();
            }
        });
    }

    #[cfg(not(target_arch = "wasm32"))]
    fn open_scene(&mut self, dir: PathBuf) {
        match load_scene(&dir) {
            Ok(scene) => {
                self.remember(&dir);
                self.doc = Document::new(scene, Some(dir.clone()), None);
                self.scene_json = self.doc.scene.environment.to_json_string();
                self.status = format!("Opened scene {}", dir.display());
                self.rebuild_world();
            }
            Err(e) => self.status = format!("Could not open {}: {e}", dir.display()),
        }
    }

    #[cfg(not(target_arch = "wasm32"))]
    fn open_tree(&mut self, p: PathBuf) {
        match std::fs::read_to_string(&p) {
            Ok(text) => {
                let name = p.file_name().and_then(|n| n.to_str());
                let fmt = crate::format::Format::detect(name, &text);
                let parsed = match fmt {
                    crate::format::Format::Mdsl => crate::format::mdsl::parse(&text),
                    crate::format::Format::Json => crate::format::json::import(&text),
                    crate::format::Format::BtCpp => crate::format::btcpp::import(&text),
                };
                match parsed {
                    Ok(t) => {
                        self.remember(&p);
                        self.doc.previous = Some(self.doc.tree().clone());
                        self.doc.editor.replace("open tree", t);
                        self.doc.tree_changed();
                        self.doc.tree_path = Some(p.clone());
                        self.doc.mark_saved();
                        self.status = format!("Opened {}", p.display());
                        self.reset_run();
                    }
                    Err(e) => {
                        self.status = format!("{}:{e} (the current tree is unchanged)", p.display())
                    }
                }
            }
            Err(e) => self.status = format!("Could not read {}: {e}", p.display()),
        }
    }

    #[cfg(not(target_arch = "wasm32"))]
    fn save_tree_to(&mut self, p: PathBuf) {
        match crate::scene::write_atomic(&p, self.doc.text.as_bytes()) {
            Ok(()) => {
                self.remember(&p);
                self.doc.tree_path = Some(p.clone());
                self.doc.mark_saved();
                self.status = format!("Saved {}", p.display());
            }
            Err(e) => self.status = format!("Could not save {}: {e}", p.display()),
        }
    }

    /// Keeps `p` at the top of the recent files.
    #[cfg_attr(target_arch = "wasm32", allow(dead_code))]
    fn remember(&mut self, p: &std::path::Path) {
        self.recent.retain(|r| r != p);
        self.recent.insert(0, p.to_path_buf());
        self.recent.truncate(8);
    }

    /// Opens a native file dialog on a worker thread so the UI keeps drawing; the answer is picked up by
    /// [`BtApp::poll_dialog`] on a later frame.
    #[cfg(not(target_arch = "wasm32"))]
    fn dialog(&mut self, kind: DialogKind) {
        if self.pending_dialog.is_some() {
            return;
        }
        let (tx, rx) = std::sync::mpsc::channel();
        let name = self
            .doc
            .tree_path
            .as_ref()
            .and_then(|p| p.file_name())
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "tree.mdsl".into());
        std::thread::spawn(move || {
            let picked = match kind {
                DialogKind::OpenScene => rfd::FileDialog::new()
                    .set_title("Open a scene folder")
                    .pick_folder(),
                DialogKind::OpenTree => rfd::FileDialog::new()
                    .set_title("Open a tree")
                    .add_filter("trees", &["mdsl", "json", "xml"])
                    .pick_file(),
                DialogKind::SaveTree => rfd::FileDialog::new()
                    .set_title("Save the tree")
                    .add_filter("MDSL", &["mdsl"])
                    .set_file_name(name)
                    .save_file(),
            };
            let _ = tx.send(picked);
        });
        self.pending_dialog = Some((kind, rx));
        self.status = "Waiting for the file dialog…".into();
    }

    #[cfg(not(target_arch = "wasm32"))]
    fn poll_dialog(&mut self) {
        let Some((kind, rx)) = &self.pending_dialog else {
            return;
        };
        let kind = *kind;
        match rx.try_recv() {
            Ok(picked) => {
                self.pending_dialog = None;
                self.status = "Ready.".into();
                match (kind, picked) {
                    (DialogKind::SaveTree, Some(p)) => self.save_tree_to(p),
                    (_, Some(p)) => self.request_open(p),
                    (_, None) => {}
                }
            }
            Err(std::sync::mpsc::TryRecvError::Empty) => {}
            Err(std::sync::mpsc::TryRecvError::Disconnected) => {
                self.pending_dialog = None;
                self.status = "The file dialog could not be shown on this system.".into();
            }
        }
    }

    /// Opens a file or folder, asking first when there are unsaved changes.
    #[cfg_attr(target_arch = "wasm32", allow(dead_code))]
    fn request_open(&mut self, p: PathBuf) {
        self.guarded(Pending::Open(p));
    }

    /// Runs `what` now, or after the user agrees to discard unsaved changes.
    fn guarded(&mut self, what: Pending) {
        if self.doc.is_dirty() {
            self.pending_discard = Some(what);
        } else {
            self.perform(what);
        }
    }

    fn perform(&mut self, what: Pending) {
        match what {
            Pending::Demo => {
                self.doc = Document::new(demo_scene(), None, None);
                self.scene_json = self.doc.scene.environment.to_json_string();
                self.rebuild_world();
            }
            #[cfg(not(target_arch = "wasm32"))]
            Pending::Open(p) => {
                if p.is_dir() {
                    self.open_scene(p);
                } else if is_scene_file(&p) {
                    // A scene's environment or node-definition file (dropped, say): open its folder.
                    let dir = p
                        .parent()
                        .filter(|d| !d.as_os_str().is_empty())
                        .map(std::path::Path::to_path_buf)
                        .unwrap_or_else(|| PathBuf::from("."));
                    self.open_scene(dir);
                } else {
                    self.open_tree(p);
                }
            }
            #[cfg(target_arch = "wasm32")]
            Pending::Open(p) => self.open_web_dir(&p),
        }
    }

    fn discard_prompt(&mut self, ctx: &egui::Context) {
        if self.pending_discard.is_none() {
            return;
        }
        let mut answer = None;
        egui::Modal::new(egui::Id::new("discard")).show(ctx, |ui| {
            ui.heading("Discard unsaved changes?");
            ui.label("The tree has changes that are not saved to a file (the autosaved session keeps them until then).");
            ui.horizontal(|ui| {
                if ui.button("Discard").clicked() {
                    answer = Some(true);
                }
                if ui.button("Cancel").clicked() {
                    answer = Some(false);
                }
            });
        });
        match answer {
            Some(true) => {
                if let Some(w) = self.pending_discard.take() {
                    self.perform(w);
                }
            }
            Some(false) => self.pending_discard = None,
            None => {}
        }
    }

    fn left_panel(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.selectable_value(&mut self.left, LeftTab::Chat, "Chat");
            ui.selectable_value(&mut self.left, LeftTab::Scene, "Scene");
        });
        ui.separator();
        match self.left {
            LeftTab::Chat => self.chat_panel(ui),
            LeftTab::Scene => self.scene_panel(ui),
        }
    }

    fn scene_panel(&mut self, ui: &mut egui::Ui) {
        egui::ScrollArea::vertical().show(ui, |ui| {
            let change = super::scene_editor::show(
                ui,
                &mut self.doc.scene.environment,
                &mut self.scene_editor,
            );
            if let Some(change) = change {
                self.status = format!("Scene: {change}; the world was rebuilt.");
                self.doc.recheck();
                self.scene_json = self.doc.scene.environment.to_json_string();
                self.scene_json_error = None;
                self.rebuild_world();
            }
            ui.separator();
            for f in &self.doc.scene_findings {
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
                    self.apply_scene_json();
                }
                if ui.button("Revert").clicked() {
                    self.scene_json = self.doc.scene.environment.to_json_string();
                    self.scene_json_error = None;
                }
            });
            if let Some(e) = &self.scene_json_error {
                ui.colored_label(egui::Color32::from_rgb(0xe5, 0x48, 0x48), e);
            }
            egui::ScrollArea::both()
                .id_salt("scene_json")
                .max_height(360.0)
                .show(ui, |ui| {
                    ui.add(
                        egui::TextEdit::multiline(&mut self.scene_json)
                            .id_salt("scene_json_text")
                            .code_editor()
                            .desired_width(f32::INFINITY),
                    );
                });
        });
    }

    /// Applies the raw environment JSON: a file that does not parse, or whose validation has errors, is
    /// refused with the reason and the old environment stays.
    pub fn apply_scene_json(&mut self) {
        match crate::scene::Environment::from_json_str(&self.scene_json) {
            Ok(env) => {
                let errors: Vec<String> = crate::scene::validate(&env)
                    .into_iter()
                    .filter(|f| f.severity == Severity::Error)
                    .map(|f| format!("{}: {}", f.path, f.message))
                    .collect();
                if !errors.is_empty() {
                    self.scene_json_error = Some(format!("Not applied: {}", errors.join("; ")));
                    return;
                }
                if let Err(e) = Setup::with_cafe_bot(env.clone(), self.doc.scene.actions.clone())
                    .and_then(|s| {
                        crate::sim::World::build(&s.env, s.robot.clone(), &s.skills)
                            .map(|_| ())
                            .map_err(|e| e.0)
                    })
                {
                    self.scene_json_error =
                        Some(format!("Not applied: the simulator cannot build it: {e}"));
                    return;
                }
                self.doc.scene.environment = env;
                self.doc.recheck();
                self.scene_json_error = None;
                self.status = "Scene updated; the world was rebuilt.".into();
                self.rebuild_world();
            }
            Err(e) => self.scene_json_error = Some(format!("Not applied: {e}")),
        }
    }

    /// Why the last scene edit was refused, if it was.
    pub fn scene_error(&self) -> Option<&str> {
        self.scene_json_error.as_deref()
    }

    /// The scene JSON buffer (for tests).
    pub fn scene_json_mut(&mut self) -> &mut String {
        &mut self.scene_json
    }

    fn text_panel(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.heading("Tree (MDSL)");
            if self.doc.is_dirty() {
                ui.label("● unsaved");
            }
        });
        if let Some(e) = &self.doc.text_error {
            ui.colored_label(
                egui::Color32::from_rgb(0xe5, 0x48, 0x48),
                format!(
                    "{}:{}: {} — the graph shows the last valid tree",
                    e.line, e.col, e.message
                ),
            );
        }
        let mut marks: Vec<Mark> = self
            .doc
            .findings
            .iter()
            .filter(|f| f.line > 0)
            .map(|f| Mark {
                line: f.line,
                col: f.col.max(1),
                error: f.severity == Severity::Error,
            })
            .collect();
        if let Some(e) = &self.doc.text_error {
            marks.push(Mark {
                line: e.line,
                col: e.col,
                error: true,
            });
        }
        let dark = ui.visuals().dark_mode;
        let font = egui::TextStyle::Monospace.resolve(ui.style());
        let mut layouter = |ui: &egui::Ui, buf: &dyn egui::TextBuffer, wrap: f32| {
            let mut job = layout(buf.as_str(), &marks, dark, font.clone());
            // Code does not wrap: long lines scroll sideways.
            let _ = wrap;
            job.wrap.max_width = f32::INFINITY;
            ui.fonts_mut(|f| f.layout_job(job))
        };
        let findings_height = (self.doc.findings.len().min(6) as f32) * 18.0 + 8.0;
        egui::ScrollArea::both()
            .id_salt("text")
            .max_height((ui.available_height() - findings_height).max(80.0))
            .show(ui, |ui| {
                let r = ui.add(
                    egui::TextEdit::multiline(&mut self.doc.text)
                        .id_salt("mdsl")
                        .code_editor()
                        .desired_width(f32::INFINITY)
                        .desired_rows(24)
                        .layouter(&mut layouter),
                );
                if r.changed() {
                    let before = self.doc.tree().clone();
                    self.doc.text_changed();
                    if self.doc.tree() != &before {
                        self.reset_run();
                    }
                }
            });
        for f in &self.doc.findings {
            let c = if f.severity == Severity::Error {
                egui::Color32::from_rgb(0xe5, 0x48, 0x48)
            } else {
                egui::Color32::from_rgb(0xe0, 0xa0, 0x20)
            };
            ui.colored_label(c, format!("{}:{} {}", f.line, f.col, f.message));
        }
    }

    fn timeline(&mut self, ui: &mut egui::Ui) {
        let Some(r) = &mut self.run else {
            ui.colored_label(
                egui::Color32::from_rgb(0xe5, 0x48, 0x48),
                self.run_error.clone().unwrap_or_else(|| "No run.".into()),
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
                r.cursor = n - 1;
            }
        });
        let mut cursor = r.cursor;
        ui.spacing_mut().slider_width = ui.available_width() - 60.0;
        if ui
            .add(egui::Slider::new(&mut cursor, 0..=n.saturating_sub(1)).show_value(false))
            .changed()
        {
            r.playing = false;
            r.cursor = cursor;
        }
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

    fn viewport(&mut self, ui: &mut egui::Ui) {
        let rect = ui.available_rect_before_wrap();
        let response = ui.allocate_rect(rect, egui::Sense::click_and_drag());
        let pan =
            response.dragged_by(egui::PointerButton::Secondary) || ui.input(|i| i.modifiers.shift);
        let scroll = if response.hovered() {
            ui.input(|i| i.smooth_scroll_delta.y)
        } else {
            0.0
        };
        if response.dragged() || scroll != 0.0 {
            self.orbit.interact(response.drag_delta(), pan, scroll);
        }
        let Some(r) = &self.run else {
            ui.painter().text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                self.run_error.clone().unwrap_or_default(),
                egui::FontId::proportional(14.0),
                egui::Color32::LIGHT_RED,
            );
            return;
        };
        let frame = r.shown();
        let world = r.run.world();
        let scene: Arc<RenderScene> = Arc::new(scene_of_snapshot(
            world,
            &frame.snapshot,
            frame.focus.as_deref(),
        ));
        viewport::paint(
            ui,
            rect,
            1,
            scene.clone(),
            self.orbit.camera(),
            self.has_gpu,
        );
        // The head camera inset, bottom right.
        let w = (rect.width() * 0.3).clamp(120.0, 360.0);
        let inset = egui::Rect::from_min_size(
            rect.right_bottom() - egui::vec2(w + 8.0, w * 0.75 + 8.0),
            egui::vec2(w, w * 0.75),
        );
        viewport::paint(
            ui,
            inset,
            2,
            scene,
            head_camera_at(world, &frame.snapshot),
            self.has_gpu,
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
                rect.left_top() + egui::vec2(8.0, 6.0),
                egui::Align2::LEFT_TOP,
                format!("target: {f}"),
                egui::FontId::proportional(13.0),
                egui::Color32::from_rgb(0xff, 0xa5, 0x20),
            );
        }
    }

    fn graph_panel(&mut self, ui: &mut egui::Ui) {
        let states: Vec<Option<State>> = self
            .run
            .as_ref()
            .map(|r| r.shown().states.clone())
            .unwrap_or_default();
        let state_of = |id: NodeId| states.get(id.0 as usize).copied().flatten();
        let changed = self.doc.changed_nodes();
        let findings = self.doc.findings_by_node();
        let names: Vec<String> = self
            .doc
            .scene
            .actions
            .names()
            .iter()
            .map(|s| s.to_string())
            .collect();
        let input = GraphInput {
            tree: self.doc.tree(),
            states: &state_of,
            changed: &changed,
            breakpoints: &self.breakpoints,
            findings: &findings,
            names: &names,
        };
        let selected = self.graph.selected();
        let mut edit = None;
        egui::Panel::right("inspector").resizable(true).default_size(230.0).show(ui, |ui| {
            ui.heading("Inspector");
            match selected {
                Some(id) => edit = super::inspector::show(ui, self.doc.tree(), id, &self.doc.scene).map(|c| (id, c)),
                None => {
                    ui.weak("Click a node to inspect it; right-click for add, delete, wrap, unwrap, change kind and breakpoints; drag to reorder or move.");
                }
            }
            if !self.breakpoints.is_empty() {
                ui.separator();
                ui.label(format!("{} breakpoint(s): the run pauses when such a node starts", self.breakpoints.len()));
            }
        });
        let actions = self.graph.show(ui, &input);
        self.apply_graph_actions(actions);
        if let Some((id, call)) = edit {
            let before = self.doc.tree().clone();
            match self.doc.editor.edit_call(id, &call.name, call.args) {
                Ok(()) => {
                    self.doc.previous = Some(before);
                    self.doc.tree_changed();
                    self.reset_run();
                }
                Err(e) => self.status = format!("Edit refused: {e}"),
            }
        }
    }

    fn autosave(&mut self, now: f64) {
        if self.start.no_session
            || now - self.last_autosave < 2.0
            || (self.autosaved_text == self.doc.text && self.autosaved_chat == self.chat.session())
        {
            return;
        }
        self.last_autosave = now;
        let s = super::session::Session {
            scene_dir: self.doc.scene_dir.clone(),
            tree_text: Some(self.doc.text.clone()),
            tree_path: self.doc.tree_path.clone(),
            recent: self.recent.clone(),
            seed: self.seed,
            speed: self.speed,
            misjudge: self.misjudge,
            chat: Some(self.chat.session()),
            use_vlm: self.use_vlm,
        };
        match super::session::save(&s) {
            Ok(()) => {
                self.autosaved_text = self.doc.text.clone();
                self.autosaved_chat = self.chat.session();
            }
            Err(e) => self.status = format!("Autosave failed: {e}"),
        }
    }

    fn handle_dropped_files(&mut self, ctx: &egui::Context) {
        let dropped = ctx.input(|i| i.raw.dropped_files.clone());
        #[cfg(not(target_arch = "wasm32"))]
        for f in dropped {
            self.request_open(f.path().to_path_buf());
        }
        #[cfg(target_arch = "wasm32")]
        self.open_dropped(dropped, ctx);
    }

    /// Where the panels and the graph's nodes were drawn this frame, in physical pixels, as
    /// `{"window": [w, h], "panels": {name: [x0, y0, x1, y1] or null}, "nodes": [..]}` (`--layout`).
    /// "graph" is the graph's canvas (without its inspector); "chat" is null while the Scene tab shows.
    #[cfg_attr(target_arch = "wasm32", allow(dead_code))]
    fn layout_report(&self, ctx: &egui::Context, window: [usize; 2]) -> serde_json::Value {
        let ppp = ctx.pixels_per_point();
        let px = |r: egui::Rect| [r.min.x * ppp, r.min.y * ppp, r.max.x * ppp, r.max.y * ppp];
        let mut panels = serde_json::Map::new();
        panels.insert(
            "graph".into(),
            serde_json::json!(self.graph.view_rect().map(px)),
        );
        for name in ["text", "viewport", "chat"] {
            let r: Option<egui::Rect> = ctx
                .data(|d| d.get_temp(egui::Id::new(("bt_panel_rect", name))))
                .flatten();
            panels.insert(name.into(), serde_json::json!(r.map(px)));
        }
        let nodes: Vec<serde_json::Value> = self
            .graph
            .nodes_on_screen()
            .into_iter()
            .map(|n| {
                serde_json::json!({
                    "id": n.id.0,
                    "label": n.label,
                    "rect": px(n.rect),
                    "label_px": n.label_size * ppp,
                })
            })
            .collect();
        serde_json::json!({ "window": window, "panels": panels, "nodes": nodes })
    }

    fn screenshot(&mut self, ctx: &egui::Context) {
        let Some(path) = self.start.screenshot.clone() else {
            return;
        };
        if self.frames_drawn == 2 {
            // Show the demo mid-task: the robot has picked up the first cup and checks it for liquid.
            if let Some(r) = &mut self.run {
                for _ in 0..60 {
                    r.step_tick();
                }
            }
            self.graph
                .select(self.doc.tree().all_preorder().get(5).copied());
        }
        if self.frames_drawn == 20 && !self.screenshot_requested {
            self.screenshot_requested = true;
            ctx.send_viewport_cmd(egui::ViewportCommand::Screenshot(egui::UserData::default()));
        }
        let shot = ctx.input(|i| {
            i.events.iter().find_map(|e| match e {
                egui::Event::Screenshot { image, .. } => Some(image.clone()),
                _ => None,
            })
        });
        if let Some(image) = shot {
            #[cfg(not(target_arch = "wasm32"))]
            {
                let [w, h] = image.size;
                let rgba: Vec<u8> = image.pixels.iter().flat_map(|c| c.to_array()).collect();
                match crate::render::write_png(&path, w as u32, h as u32, &rgba) {
                    Ok(()) => println!("wrote {} ({w}x{h})", path.display()),
                    Err(e) => eprintln!("{}: {e}", path.display()),
                }
                if let Some(out) = &self.start.layout {
                    let text = self.layout_report(ctx, [w, h]).to_string();
                    let tmp = out.with_extension("json.tmp");
                    match std::fs::write(&tmp, text).and_then(|()| std::fs::rename(&tmp, out)) {
                        Ok(()) => println!("wrote {}", out.display()),
                        Err(e) => eprintln!("{}: {e}", out.display()),
                    }
                }
            }
            #[cfg(target_arch = "wasm32")]
            let _ = (&path, image);
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
        ctx.request_repaint();
    }
}

/// Remembers where a panel (the `ui` it gives its content) is this frame, or that it is not shown,
/// for [`BtApp::layout_report`].
fn note_panel(ui: &egui::Ui, name: &'static str, shown: bool) {
    let rect = shown.then(|| ui.max_rect());
    ui.ctx()
        .data_mut(|d| d.insert_temp(egui::Id::new(("bt_panel_rect", name)), rect));
}

/// Whether `p` is a scene file rather than a tree: a `.json5` node-definition file, or a `.json` file that
/// reads as an environment ([`crate::scene::looks_like_environment`]).
#[cfg(not(target_arch = "wasm32"))]
fn is_scene_file(p: &std::path::Path) -> bool {
    match p
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
    {
        Some(e) if e == "json5" => true,
        Some(e) if e == "json" => {
            std::fs::read_to_string(p).is_ok_and(|t| crate::scene::looks_like_environment(&t))
        }
        _ => false,
    }
}

fn load_scene(dir: &std::path::Path) -> Result<Scene, String> {
    #[cfg(not(target_arch = "wasm32"))]
    {
        Scene::load_dir(dir).map_err(|e| e.to_string())
    }
    #[cfg(target_arch = "wasm32")]
    match web::builtin_scene_at(dir) {
        Some(b) => b.scene(),
        None => Err(format!("{}: not a built-in scene", dir.display())),
    }
}

impl eframe::App for BtApp {
    fn persist_egui_memory(&self) -> bool {
        self.start.screenshot.is_none()
    }

    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        self.frames_drawn += 1;
        let dt = ctx.input(|i| i.stable_dt).min(0.1) as f64;
        let now = ctx.input(|i| i.time);
        if ctx.input_mut(|i| i.consume_key(egui::Modifiers::COMMAND, egui::Key::Z)) {
            self.doc.undo();
            self.reset_run();
        }
        if ctx.input_mut(|i| {
            i.consume_key(
                egui::Modifiers::COMMAND | egui::Modifiers::SHIFT,
                egui::Key::Z,
            )
        }) {
            self.doc.redo();
            self.reset_run();
        }
        self.handle_dropped_files(&ctx);
        #[cfg(not(target_arch = "wasm32"))]
        self.poll_dialog();
        #[cfg(target_arch = "wasm32")]
        self.web_frame();
        self.discard_prompt(&ctx);
        // With "ask me" the chat must not send the waiting question to the model: it does not see the run
        // while it polls (a run it replaces in the meantime stays).
        let (parked, error_before) = if self.ask_person {
            (self.run.take(), self.run_error.clone())
        } else {
            (None, None)
        };
        self.poll_chat(&ctx);
        if self.run.is_none() && parked.is_some() && self.run_error == error_before {
            self.run = parked;
        }
        if let Some(r) = &mut self.run {
            let repaint = ctx.clone();
            super::ask::sync(r, move || repaint.request_repaint());
            super::ask::window(&ctx, r, self.has_gpu);
            r.advance(dt, &self.breakpoints);
            if r.playing {
                ctx.request_repaint();
            }
        }
        #[cfg(not(target_arch = "wasm32"))]
        self.eval.window(&ctx);
        egui::Panel::top("toolbar").show(ui, |ui| self.toolbar(ui));
        egui::Panel::bottom("status").show(ui, |ui| {
            ui.horizontal(|ui| {
                ui.label(&self.status);
            });
        });
        egui::Panel::bottom("timeline")
            .resizable(true)
            .default_size(170.0)
            .show(ui, |ui| self.timeline(ui));
        egui::Panel::left("left")
            .resizable(true)
            .default_size(330.0)
            .show(ui, |ui| {
                note_panel(ui, "chat", self.left == LeftTab::Chat);
                self.left_panel(ui)
            });
        egui::Panel::right("text")
            .resizable(true)
            .default_size(420.0)
            .show(ui, |ui| {
                note_panel(ui, "text", true);
                self.text_panel(ui)
            });
        egui::CentralPanel::default().show(ui, |ui| {
            egui::Panel::bottom("graph")
                .resizable(true)
                .default_size(ui.available_height() * 0.6)
                .show(ui, |ui| self.graph_panel(ui));
            egui::CentralPanel::no_frame().show(ui, |ui| {
                note_panel(ui, "viewport", true);
                self.viewport(ui)
            });
        });
        self.autosave(now);
        self.screenshot(&ctx);
    }
}
