//! The app shell: one window with the 3D viewport, the tree graph, the MDSL text, the scene, the chat
//! and the run timeline, drawn over the egui-free [`AppCore`]. Panels read the core and send
//! [`Command`]s; the commands of a frame are applied in one place at its end ([`BtApp::send`] applies
//! one at once, for the JavaScript handle and tests). Data flows one way: files -> core -> run ->
//! frames -> views.

use super::chat::ChatPanel;
use super::graph::{GraphAction, GraphEditor};
use super::panels::{self, TextPanel};
use super::viewport::{self, Orbit};
use crate::appcore::{AppCore, Command, CoreEvent, PerceptionKind, StartOptions};
#[cfg(not(target_arch = "wasm32"))]
use std::path::PathBuf;

/// A file dialog the app is waiting for.
#[cfg(not(target_arch = "wasm32"))]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum DialogKind {
    OpenScene,
    OpenTree,
    OpenLog,
    SaveTree,
    SaveEnvironment,
    /// A folder for File > New scene.
    NewScene,
}

/// Which tab the left column shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum LeftTab {
    Chat,
    Scene,
    World,
}

/// The whole app: the core and the panels' own state.
pub struct BtApp {
    core: AppCore,
    /// Commands sent while drawing this frame, applied at its end.
    queue: Vec<Command>,
    graph: GraphEditor,
    orbit: Orbit,
    has_gpu: bool,
    left: LeftTab,
    text: TextPanel,
    scene_json: panels::SceneJson,
    chat: ChatPanel,
    log_window: super::log_window::LogWindow,
    /// The "Evaluate" window (see `eval_panel.rs`).
    #[cfg(not(target_arch = "wasm32"))]
    eval: super::eval_panel::EvalPanel,
    scene_editor: super::scene_editor::SceneEditorState,
    /// File > New scene's window is open, with the action set chosen.
    new_scene: Option<String>,
    /// The viewport's scene-authoring state (overlays, the gizmo's drag); the selection it shares with
    /// the scene editor lives in `scene_editor.selection`.
    scene_view: super::scene_view::SceneView,
    start: StartOptions,
    frames_drawn: u64,
    screenshot_requested: bool,
    /// Core events for the panels that poll after drawing (the chat).
    pending_events: Vec<CoreEvent>,
    /// A file dialog asked for while drawing, opened after.
    #[cfg(not(target_arch = "wasm32"))]
    dialog: Option<DialogKind>,
    #[cfg(not(target_arch = "wasm32"))]
    pending_dialog: Option<(DialogKind, std::sync::mpsc::Receiver<Option<PathBuf>>)>,
    #[cfg(target_arch = "wasm32")]
    pub(super) web: super::web_browser::WebState,
}

impl BtApp {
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
        let mut app = Self::with_gpu(has_gpu, start);
        let ctx = cc.egui_ctx.clone();
        app.core
            .set_wake(std::sync::Arc::new(move || ctx.request_repaint()));
        app
    }

    /// Builds the app; `has_gpu` says whether the viewport's GPU objects were installed.
    pub fn with_gpu(has_gpu: bool, start: StartOptions) -> BtApp {
        #[allow(unused_mut)]
        let mut core = AppCore::new(&start);
        #[cfg(target_arch = "wasm32")]
        core.set_backends(super::web_browser::backends());
        BtApp {
            scene_json: panels::SceneJson::default(),
            core,
            queue: Vec::new(),
            graph: GraphEditor::new(),
            orbit: Orbit::default(),
            has_gpu,
            left: LeftTab::Chat,
            text: TextPanel::default(),
            chat: ChatPanel::default(),
            log_window: Default::default(),
            #[cfg(not(target_arch = "wasm32"))]
            eval: Default::default(),
            scene_editor: Default::default(),
            new_scene: None,
            scene_view: Default::default(),
            start,
            frames_drawn: 0,
            screenshot_requested: false,
            pending_events: Vec::new(),
            #[cfg(not(target_arch = "wasm32"))]
            dialog: None,
            #[cfg(not(target_arch = "wasm32"))]
            pending_dialog: None,
            #[cfg(target_arch = "wasm32")]
            web: Default::default(),
        }
    }

    /// The app's state.
    pub fn core(&self) -> &AppCore {
        &self.core
    }

    /// Applies a command now (after the ones queued by the panels this frame), as the panels' commands
    /// are applied: the JavaScript handle and tests drive the app through this.
    pub fn send(&mut self, cmd: Command) -> Result<(), String> {
        self.apply_queue();
        let r = self.core.apply(cmd);
        self.after_commands();
        r
    }

    fn apply_queue(&mut self) {
        for cmd in std::mem::take(&mut self.queue) {
            // A refused command says why in the status line (or the chat); nothing else to do here.
            let _ = self.core.apply(cmd);
        }
        self.after_commands();
    }

    /// Lets the panels react to what the commands did.
    fn after_commands(&mut self) {
        let events = self.core.take_events();
        for e in &events {
            match e {
                CoreEvent::DocumentReplaced => {
                    self.graph.select(None);
                    self.graph.fit();
                    self.scene_editor.selection = Default::default();
                }
                CoreEvent::TreeReplaced => self.graph.fit(),
                CoreEvent::ShowChat => self.left = LeftTab::Chat,
                CoreEvent::ChatDraft(text) => self.chat.input = text.clone(),
                _ => {}
            }
        }
        self.pending_events.extend(events);
    }

    /// The document (for tests).
    pub fn document(&self) -> &crate::appcore::Document {
        self.core.document()
    }

    /// The run (for tests).
    pub fn run_state(&self) -> Option<&crate::appcore::RunState> {
        self.core.run()
    }

    /// The chat's lines.
    pub fn chat_entries(&self) -> &[crate::appcore::ChatEntry] {
        &self.core.chat().entries
    }

    /// The message being typed in the chat (tests type here as a user would in the box).
    pub fn chat_input_mut(&mut self) -> &mut String {
        &mut self.chat.input
    }

    /// Whether the chat's settings window is open.
    pub fn set_settings_open(&mut self, open: bool) {
        self.chat.show_settings = open;
    }

    /// The scene JSON being typed in the Scene tab (tests type here as a user would).
    pub fn scene_json_mut(&mut self) -> &mut String {
        self.scene_json.text_mut(&self.core)
    }

    /// The viewport's scene-authoring state: its toggles, and where the last frame drew things (tests
    /// and the browser handle turn world points into screen points with it).
    pub fn scene_view(&self) -> &super::scene_view::SceneView {
        &self.scene_view
    }

    /// The viewport's scene-authoring state, to change its toggles.
    pub fn scene_view_mut(&mut self) -> &mut super::scene_view::SceneView {
        &mut self.scene_view
    }

    /// The scene selection shared by the Scene tab and the viewport.
    pub fn scene_selection(&self) -> &super::scene_view::SceneSelection {
        &self.scene_editor.selection
    }

    /// The viewport's orbit camera.
    pub fn orbit_mut(&mut self) -> &mut Orbit {
        &mut self.orbit
    }

    /// The "Evaluate" window's state (tests fill in its fields as a user would type them).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn eval_panel_mut(&mut self) -> &mut super::eval_panel::EvalPanel {
        &mut self.eval
    }

    /// Applies a demo link's query string; returns what it could not do.
    pub fn apply_query(&mut self, query: &str) -> Vec<String> {
        let _ = self.send(Command::ApplyLink(query.to_string()));
        self.core.link_problems().to_vec()
    }

    /// Runs up to `n` ticks now (stopping early when the run ends or waits) and pauses; returns the last
    /// tick.
    pub fn step_ticks(&mut self, n: u32) -> u64 {
        let _ = self.send(Command::StepTicks(n));
        self.core.run().map(|r| r.shown().tick).unwrap_or(0)
    }

    /// What the JavaScript handle's state adds about the open scene (see [`AppCore::scene_facts`]).
    pub fn scene_facts(&self) -> serde_json::Value {
        self.core.scene_facts()
    }

    /// The run's state for the JavaScript handle and tests.
    pub fn run_summary(&self) -> crate::appcore::RunSummary {
        self.core.run_summary(self.frames_drawn)
    }

    fn graph_actions(&mut self, actions: Vec<GraphAction>) {
        for a in actions {
            let cmd = match a {
                GraphAction::Select(_) => continue,
                GraphAction::Edit(e) => Command::EditTree(e),
                GraphAction::ToggleBreakpoint(n) => Command::ToggleBreakpoint(n),
            };
            self.queue.push(cmd);
        }
    }

    fn toolbar(&mut self, ui: &mut egui::Ui) {
        let core = &self.core;
        let out = &mut self.queue;
        ui.horizontal_wrapped(|ui| {
            ui.menu_button("File", |ui| {
                #[cfg(not(target_arch = "wasm32"))]
                {
                    if ui.button("Open scene folder…").clicked() {
                        ui.close();
                        self.dialog = Some(DialogKind::OpenScene);
                    }
                    if ui.button("Open tree…").clicked() {
                        ui.close();
                        self.dialog = Some(DialogKind::OpenTree);
                    }
                    if ui
                        .button("Open BehaviorTree.CPP log…")
                        .on_hover_text("A FileLogger2 .btlog or SqliteLogger .db3 file: replay its transitions")
                        .clicked()
                    {
                        ui.close();
                        self.dialog = Some(DialogKind::OpenLog);
                    }
                    if ui.button("Save tree").clicked() {
                        ui.close();
                        match core.document().tree_path.clone() {
                            Some(p) => out.push(Command::SaveTree(p)),
                            None => self.dialog = Some(DialogKind::SaveTree),
                        }
                    }
                    if ui.button("Save tree as…").clicked() {
                        ui.close();
                        self.dialog = Some(DialogKind::SaveTree);
                    }
                    let on_disk = core.document().scene_dir.as_ref().is_some_and(|d| d.is_dir());
                    if ui
                        .add_enabled(on_disk, egui::Button::new("Save environment"))
                        .on_hover_text("Write the edited environment into the scene folder's environment file")
                        .clicked()
                    {
                        ui.close();
                        out.push(Command::SaveEnvironment(None));
                    }
                    if ui.button("Save environment as…").clicked() {
                        ui.close();
                        self.dialog = Some(DialogKind::SaveEnvironment);
                    }
                    ui.menu_button("Recent", |ui| {
                        if core.recent().is_empty() {
                            ui.weak("nothing yet");
                        }
                        for p in core.recent() {
                            if ui.button(p.display().to_string()).clicked() {
                                ui.close();
                                out.push(Command::OpenPath(p.clone()));
                            }
                        }
                    });
                }
                #[cfg(target_arch = "wasm32")]
                super::web_browser::file_menu(ui, &mut self.web, core, out);
                if ui
                    .button("Connect to BehaviorTree.CPP…")
                    .on_hover_text("Watch a running BehaviorTree.CPP tree (Groot2Publisher): live statuses, transitions, blackboards, breakpoints")
                    .clicked()
                {
                    ui.close();
                    self.log_window.connect = Some(crate::appcore::BTCPP_ADDRESS.into());
                }
                if ui.button("Open the cafe demo").clicked() {
                    ui.close();
                    out.push(Command::OpenDemo);
                }
                if ui
                    .button("New scene…")
                    .on_hover_text("An empty scene: the floor and the robot at a first location; build it in the Scene tab")
                    .clicked()
                {
                    ui.close();
                    self.new_scene = Some(
                        crate::scene::builtin::ACTION_SETS
                            .first()
                            .map(|(n, _)| n.to_string())
                            .unwrap_or_default(),
                    );
                }
            });
            ui.menu_button("Edit", |ui| {
                if ui
                    .add_enabled(core.can_undo(), egui::Button::new("Undo"))
                    .clicked()
                {
                    out.push(Command::Undo);
                    ui.close();
                }
                if ui
                    .add_enabled(core.can_redo(), egui::Button::new("Redo"))
                    .clicked()
                {
                    out.push(Command::Redo);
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
            let playing = core.run().is_some_and(|r| r.playing);
            if ui
                .button(if playing { "⏸ Pause" } else { "▶ Play" })
                .clicked()
            {
                out.push(Command::SetPlaying(!playing));
            }
            if ui
                .button("Step")
                .on_hover_text("One tick of the tree (0.1 s)")
                .clicked()
            {
                out.push(Command::StepTick);
            }
            if ui
                .button("Step low-level")
                .on_hover_text("Run until the robot's low-level step changes")
                .clicked()
            {
                out.push(Command::StepLowLevel);
            }
            if ui.button("⟲ Reset").clicked() {
                out.push(Command::ResetRun);
            }
            let settings = core.run_settings();
            ui.label("Speed");
            let mut speed = settings.speed;
            if ui
                .add(
                    egui::Slider::new(&mut speed, 0.25..=64.0)
                        .logarithmic(true)
                        .suffix("×"),
                )
                .changed()
            {
                out.push(Command::SetSpeed(speed));
            }
            ui.label("Seed");
            let mut seed = settings.seed;
            if ui.add(egui::DragValue::new(&mut seed)).changed() {
                out.push(Command::SetSeed(seed));
            }
            ui.label("Perception");
            let p = settings.perception;
            let mut chosen = p;
            egui::ComboBox::from_id_salt("perception")
                .selected_text(match p {
                    PerceptionKind::Ask => "ask me".to_string(),
                    PerceptionKind::Vlm => "VLM (model in chat settings)".to_string(),
                    PerceptionKind::Misjudging(r) => {
                        format!("truth, misjudge {:.0}%", r * 100.0)
                    }
                    PerceptionKind::Truth => "ground truth".into(),
                })
                .show_ui(ui, |ui| {
                    ui.selectable_value(&mut chosen, PerceptionKind::Truth, "ground truth");
                    ui.selectable_value(
                        &mut chosen,
                        PerceptionKind::Misjudging(0.2),
                        "truth, misjudge stained cups 20%",
                    );
                    ui.selectable_value(
                        &mut chosen,
                        PerceptionKind::Misjudging(1.0),
                        "truth, always misjudge stained cups",
                    );
                    ui.selectable_value(&mut chosen, PerceptionKind::Vlm, "VLM (model in chat settings)")
                        .on_hover_text("Each visual check sends the head-camera image and the node's text to the model");
                    ui.selectable_value(&mut chosen, PerceptionKind::Ask, "ask me")
                        .on_hover_text("Each visual check pauses the run and asks you, with the head-camera image");
                });
            if chosen != p {
                out.push(Command::SetPerception(chosen));
            }
        });
    }

    /// File > New scene: choose the action set, then (natively) the folder it is written into; the
    /// browser keeps the new scene in memory (File > Save environment downloads it).
    fn new_scene_window(&mut self, ctx: &egui::Context) {
        let Some(mut actions) = self.new_scene.clone() else {
            return;
        };
        let mut open = true;
        let mut create = false;
        egui::Window::new("New scene")
            .collapsible(false)
            .resizable(false)
            .open(&mut open)
            .show(ctx, |ui| {
                ui.label("The floor and the robot at a first location (start_area), nothing else.");
                ui.label("Add assets and objects in the Scene tab's palette.");
                ui.horizontal(|ui| {
                    ui.label("Action set");
                    egui::ComboBox::from_id_salt("new_scene_actions")
                        .selected_text(actions.clone())
                        .show_ui(ui, |ui| {
                            for (n, _) in crate::scene::builtin::ACTION_SETS {
                                ui.selectable_value(&mut actions, n.to_string(), *n);
                            }
                        });
                });
                #[cfg(not(target_arch = "wasm32"))]
                let label = "Choose a folder and create…";
                #[cfg(target_arch = "wasm32")]
                let label = "Create";
                create = ui
                    .button(label)
                    .on_hover_text(
                        "Writes environment.json and a copy of the action set as actions.json5",
                    )
                    .clicked();
            });
        self.new_scene = open.then_some(actions.clone());
        if create {
            #[cfg(not(target_arch = "wasm32"))]
            {
                self.dialog = Some(DialogKind::NewScene);
            }
            #[cfg(target_arch = "wasm32")]
            {
                self.new_scene = None;
                self.queue.push(Command::NewScene { dir: None, actions });
            }
        }
    }

    /// Opens the native file dialog asked for this frame on a worker thread, so the UI keeps drawing;
    /// the answer is picked up by [`BtApp::poll_dialog`] on a later frame.
    #[cfg(not(target_arch = "wasm32"))]
    fn open_dialog(&mut self, kind: DialogKind) {
        if self.pending_dialog.is_some() {
            return;
        }
        let (tx, rx) = std::sync::mpsc::channel();
        let name = self
            .core
            .document()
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
                DialogKind::OpenLog => rfd::FileDialog::new()
                    .set_title("Open a BehaviorTree.CPP log")
                    .add_filter("BehaviorTree.CPP logs", &["btlog", "db3"])
                    .pick_file(),
                DialogKind::SaveEnvironment => rfd::FileDialog::new()
                    .set_title("Save environment.json into a folder")
                    .pick_folder(),
                DialogKind::NewScene => rfd::FileDialog::new()
                    .set_title("A folder for the new scene (empty or new)")
                    .pick_folder(),
                DialogKind::SaveTree => rfd::FileDialog::new()
                    .set_title("Save the tree")
                    .add_filter("MDSL", &["mdsl"])
                    .set_file_name(name)
                    .save_file(),
            };
            let _ = tx.send(picked);
        });
        self.pending_dialog = Some((kind, rx));
        self.queue
            .push(Command::SetStatus("Waiting for the file dialog…".into()));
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
                self.queue.push(Command::SetStatus("Ready.".into()));
                match (kind, picked) {
                    (DialogKind::SaveTree, Some(p)) => self.queue.push(Command::SaveTree(p)),
                    (DialogKind::SaveEnvironment, Some(p)) => {
                        self.queue.push(Command::SaveEnvironment(Some(p)))
                    }
                    (DialogKind::NewScene, Some(p)) => self.queue.push(Command::NewScene {
                        dir: Some(p),
                        actions: self.new_scene.take().unwrap_or_default(),
                    }),
                    (_, Some(p)) => self.queue.push(Command::OpenPath(p)),
                    (_, None) => {}
                }
            }
            Err(std::sync::mpsc::TryRecvError::Empty) => {}
            Err(std::sync::mpsc::TryRecvError::Disconnected) => {
                self.pending_dialog = None;
                self.queue.push(Command::SetStatus(
                    "The file dialog could not be shown on this system.".into(),
                ));
            }
        }
    }

    fn discard_prompt(&mut self, ctx: &egui::Context) {
        if self.core.pending_discard().is_none() {
            return;
        }
        egui::Modal::new(egui::Id::new("discard")).show(ctx, |ui| {
            ui.heading("Discard unsaved changes?");
            ui.label("The tree has changes that are not saved to a file (the autosaved session keeps them until then).");
            ui.horizontal(|ui| {
                if ui.button("Discard").clicked() {
                    self.queue.push(Command::ConfirmDiscard(true));
                }
                if ui.button("Cancel").clicked() {
                    self.queue.push(Command::ConfirmDiscard(false));
                }
            });
        });
    }

    fn left_panel(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.selectable_value(&mut self.left, LeftTab::Chat, "Chat");
            ui.selectable_value(&mut self.left, LeftTab::Scene, "Scene");
            ui.selectable_value(&mut self.left, LeftTab::World, "World")
                .on_hover_text("What is on or in each asset, what the robot holds, liquid and stains, at the tick shown");
        });
        ui.separator();
        match self.left {
            LeftTab::Chat => self.chat.show(ui, &self.core, &mut self.queue),
            LeftTab::World => panels::world_state(ui, &self.core),
            LeftTab::Scene => panels::scene(
                ui,
                &self.core,
                &mut self.scene_editor,
                &mut self.scene_json,
                &mut self.queue,
            ),
        }
    }

    fn handle_dropped_files(&mut self, ctx: &egui::Context) {
        let dropped = ctx.input(|i| i.raw.dropped_files.clone());
        #[cfg(not(target_arch = "wasm32"))]
        for f in dropped {
            self.queue.push(Command::OpenPath(f.path().to_path_buf()));
        }
        #[cfg(target_arch = "wasm32")]
        super::web_browser::open_dropped(&self.web, dropped, ctx, &mut self.queue);
    }

    /// The layout of the last frame drawn in `ctx` (see [`BtApp::layout_report`]), for the browser handle's
    /// `layout()`: the window's size is the context's screen in physical pixels.
    pub fn layout_json(&self, ctx: &egui::Context) -> serde_json::Value {
        let ppp = ctx.pixels_per_point();
        let r = ctx.content_rect();
        let window = [
            (r.width() * ppp).round() as usize,
            (r.height() * ppp).round() as usize,
        ];
        self.layout_report(ctx, window)
    }

    /// Where the last frame drew the 3D viewport's scene, for the browser handle's `sceneScreen()`:
    /// screen points in CSS pixels from the canvas's top left (egui points times the zoom factor, which
    /// eframe's web runner divides pointer positions by; the device pixel ratio does not enter), so a
    /// page can send real mouse events there. `{zoom, viewport: [x0, y0, x1, y1] or null, inset (the
    /// head camera's, where clicks do not pick: [x0, y0, x1, y1] or null), selection, hovered: {kind,
    /// name} or null, dragging, scene_revision, can_undo, items: [{kind, name, world,
    /// base, center, top}], gizmo: {origin, length, plane, x, y, z, yaw} or null}`: `kind` is `asset`,
    /// `object` or `location`; `world` is the base centre in metres; `base`, `center` and `top` are the
    /// screen points of the base centre, the body's centre and the top face's centre (null behind the
    /// camera); the gizmo's handles are the points to grab them at (`z` is null for a location) and its
    /// `origin` (metres) and `length` (of the arrows, metres) place it in the world. All from the same
    /// projector picking uses ([`super::scene_view::SceneView::projector`]).
    pub fn scene_screen_json(&self, ctx: &egui::Context) -> serde_json::Value {
        use super::scene_view::{model, Handle, SceneItem};
        let zoom = ctx.zoom_factor();
        let css = |p: egui::Pos2| serde_json::json!([p.x * zoom, p.y * zoom]);
        let item = |i: &SceneItem| serde_json::json!({ "kind": i.kind(), "name": i.name() });
        let view = &self.scene_view;
        let proj = view.projector();
        let shown = |p: &nalgebra::Point3<f64>| proj.and_then(|pr| pr.project(p)).map(css);
        let items: Vec<serde_json::Value> = self
            .core
            .run()
            .map(|r| {
                let world = r.run.world();
                let env = &self.core.document().scene.environment;
                let reach = model::RobotReach::of(world);
                model::things(world, &r.shown().snapshot, env, &reach)
                    .iter()
                    .map(|t| {
                        let base = nalgebra::Point3::from(t.pose.translation.vector);
                        serde_json::json!({
                            "kind": t.item.kind(),
                            "name": t.item.name(),
                            "world": [base.x, base.y, base.z],
                            "base": shown(&base),
                            "center": shown(&t.center()),
                            "top": shown(&t.top()),
                        })
                    })
                    .collect()
            })
            .unwrap_or_default();
        let gizmo = view.gizmo().map(|g| {
            let at = |h: Handle| view.handle_pos(h).map(css);
            serde_json::json!({
                "origin": [g.origin.x, g.origin.y, g.origin.z],
                "length": g.length,
                "plane": at(Handle::Plane),
                "x": at(Handle::X),
                "y": at(Handle::Y),
                "z": at(Handle::Z),
                "yaw": at(Handle::Yaw),
            })
        });
        let rect = |r: egui::Rect| {
            [
                r.min.x * zoom,
                r.min.y * zoom,
                r.max.x * zoom,
                r.max.y * zoom,
            ]
        };
        let viewport = proj.map(|p| rect(p.rect));
        serde_json::json!({
            "zoom": zoom,
            "viewport": viewport,
            "inset": view.inset().map(rect),
            "selection": self.scene_selection().item.as_ref().map(item),
            "hovered": view.hovered().map(item),
            "dragging": view.dragging(),
            "scene_revision": self.core.scene_revision(),
            "can_undo": self.core.can_undo(),
            "items": items,
            "gizmo": gizmo,
        })
    }

    /// The screen point of world point `p` (metres) in the viewport's last frame, in CSS pixels from
    /// the canvas's top left as [`BtApp::scene_screen_json`] gives them; `None` before the viewport
    /// was drawn or behind the camera.
    pub fn scene_screen_of(&self, ctx: &egui::Context, p: [f64; 3]) -> Option<[f32; 2]> {
        let zoom = ctx.zoom_factor();
        self.scene_view
            .screen_of(p)
            .map(|s| [s.x * zoom, s.y * zoom])
    }

    /// The world point (metres) at height `z` under the screen point `at` (CSS pixels from the canvas's
    /// top left, as [`BtApp::scene_screen_json`] gives them) in the viewport's last frame: where the
    /// pointer's ray meets that horizontal plane, as the gizmo's arrows measure a drag. `None` before
    /// the viewport was drawn or when the plane is not in front of the camera there.
    pub fn scene_world_at(&self, ctx: &egui::Context, at: [f32; 2], z: f64) -> Option<[f64; 3]> {
        let zoom = ctx.zoom_factor();
        let p = egui::pos2(at[0] / zoom, at[1] / zoom);
        let hit = self.scene_view.projector()?.ray(p)?.hit_plane_z(z)?;
        Some([hit.x, hit.y, hit.z])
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
            let _ = self.send(Command::StepTicks(60));
            self.graph
                .select(self.core.document().tree().all_preorder().get(5).copied());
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
                    match crate::scene::write_atomic(out, text.as_bytes()) {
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
            self.queue.push(Command::Undo);
        }
        if ctx.input_mut(|i| {
            i.consume_key(
                egui::Modifiers::COMMAND | egui::Modifiers::SHIFT,
                egui::Key::Z,
            )
        }) {
            self.queue.push(Command::Redo);
        }
        self.handle_dropped_files(&ctx);
        #[cfg(not(target_arch = "wasm32"))]
        self.poll_dialog();
        #[cfg(target_arch = "wasm32")]
        super::web_browser::frame(&mut self.web, &self.core, &mut self.queue);
        self.apply_queue();
        if self.core.poll(now, dt) {
            ctx.request_repaint();
        }
        self.after_commands();
        let events = std::mem::take(&mut self.pending_events);
        self.chat.poll(&ctx, &self.core, &events, &mut self.queue);
        if let Some(r) = self.core.run() {
            if let Some(cmd) = super::ask::window(&ctx, r, self.has_gpu) {
                self.queue.push(cmd);
            }
        }
        self.discard_prompt(&ctx);
        self.new_scene_window(&ctx);
        self.log_window.show(&ctx, &self.core, &mut self.queue);
        #[cfg(not(target_arch = "wasm32"))]
        {
            let chat = self.core.chat();
            self.eval.set_model(
                chat.settings.provider_spec(),
                chat.api_key.clone(),
                chat.settings.describe(),
            );
            self.eval.window(&ctx);
        }
        egui::Panel::top("toolbar").show(ui, |ui| self.toolbar(ui));
        #[cfg(not(target_arch = "wasm32"))]
        if let Some(kind) = self.dialog.take() {
            self.open_dialog(kind);
        }
        egui::Panel::bottom("status").show(ui, |ui| {
            ui.horizontal(|ui| {
                ui.label(self.core.status());
            });
        });
        egui::Panel::bottom("timeline")
            .resizable(true)
            .default_size(170.0)
            .show(ui, |ui| panels::timeline(ui, &self.core, &mut self.queue));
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
                self.text.show(ui, &self.core, &mut self.queue)
            });
        egui::CentralPanel::default().show(ui, |ui| {
            egui::Panel::bottom("graph")
                .resizable(true)
                .default_size(ui.available_height() * 0.6)
                .show(ui, |ui| {
                    let actions = panels::graph(ui, &self.core, &mut self.graph, &mut self.queue);
                    self.graph_actions(actions);
                });
            egui::CentralPanel::no_frame().show(ui, |ui| {
                note_panel(ui, "viewport", true);
                let seen = panels::viewport(
                    ui,
                    &self.core,
                    &mut self.orbit,
                    self.has_gpu,
                    &mut self.scene_view,
                    &mut self.scene_editor.selection,
                    &mut self.queue,
                );
                if seen.picked {
                    // A pick shows the item in the Scene tab.
                    self.left = LeftTab::Scene;
                }
            });
        });
        self.apply_queue();
        self.screenshot(&ctx);
    }
}
