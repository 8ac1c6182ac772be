//! The app's state without any UI: the document (scene and tree), the run, the conversation with the
//! model, the session and the settings. It changes only through [`Command`]s applied by
//! [`AppCore::apply`]; the egui panels, the toolbar, the browser's JavaScript handle and the UI tests all
//! send the same commands, and read the state back through the accessors here.
//!
//! What depends on other state (the simulated world on the scene, the run on the tree and the run
//! settings) is rebuilt by [`AppCore::sync`] from revision counters after every command and poll, not by
//! hand at each call site. Work off the UI thread (model calls, camera renders) is polled by
//! [`AppCore::poll`] once a frame; what the views must react to comes out as [`CoreEvent`]s.

mod ask;
pub mod chat;
mod command;
mod document;
mod files;
mod links;
#[cfg(not(target_arch = "wasm32"))]
mod live;
mod logview;
mod run_state;
mod session;
mod world_view;

pub use ask::{answer as answer_person, PersonAsk, Picture, IMAGE_SIZE};
pub use chat::{ChatSession, ChatState, Entry as ChatEntry, ModelSettings, ProviderKind};
pub use command::{Command, TreeEdit};
pub use document::{changed_between, Document};
pub use links::{DemoLink, NodeSummary, RunSummary};
#[cfg(not(target_arch = "wasm32"))]
pub use live::Live;
pub use logview::{LogGraph, LogView};
pub use run_state::{Frame, PerceptionKind, RunState};
pub use session::Session;
#[cfg(target_arch = "wasm32")]
pub use session::WEB_STORAGE_KEY;
pub use world_view::{world_view, AssetView, ObjectView, WorldView};

use crate::model::{Provider, Wake};
use crate::planner::PromptSet;
use crate::scene::Scene;
use crate::sim::{PendingQuestion, Setup};
use crate::tree::NodeId;
use std::collections::HashSet;
use std::path::PathBuf;
use std::sync::mpsc::Receiver;
use std::sync::Arc;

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

/// Something that replaces the document, held back while the user decides about unsaved changes.
#[derive(Debug, Clone, PartialEq)]
pub enum Pending {
    /// The built-in cafe demo.
    Demo,
    /// A scene folder, a scene file (its folder opens) or a tree file.
    Open(PathBuf),
    /// A new empty scene (File > New scene), written into `dir` when given.
    NewScene {
        /// The folder to create it in (native); `None` keeps it in memory (the browser).
        dir: Option<PathBuf>,
        /// The action set, a name of [`crate::scene::builtin::ACTION_SETS`].
        actions: String,
    },
}

/// What the views must react to, produced while commands apply and work is polled.
#[derive(Debug, Clone, PartialEq)]
pub enum CoreEvent {
    /// Read this reply's prose aloud (the chat's "read replies aloud" setting).
    ReadAloud(String),
    /// Put this text into the chat's message box (the offline demo's recorded instruction).
    ChatDraft(String),
    /// Show the chat.
    ShowChat,
    /// A different document (scene and tree) was opened: panels drop their selection and buffers.
    DocumentReplaced,
    /// The tree was replaced as a whole (a file opened, a chat version loaded): views fit it again.
    TreeReplaced,
}

/// Where a rendered head-camera image (or why there is none) arrives.
pub type PictureJob = Receiver<Result<Picture, String>>;

/// How the core gets images and model answers off its thread: worker threads with an offscreen renderer
/// natively; the page's GPU device and event loop in the browser (the web shell sets those).
#[derive(Clone, Copy)]
pub struct Backends {
    /// Starts rendering a question's head-camera image for a person; `None` when there is no renderer.
    pub picture: fn(&PendingQuestion, Wake) -> Option<PictureJob>,
    /// Starts a VLM visual check: render the head camera, ask the model.
    pub visual: fn(PendingQuestion, Arc<Provider>, PromptSet, Wake) -> chat::VisualJob,
}

impl Default for Backends {
    fn default() -> Self {
        #[cfg(not(target_arch = "wasm32"))]
        {
            Backends {
                picture: ask::render_on_worker,
                visual: chat::start_on_worker,
            }
        }
        #[cfg(target_arch = "wasm32")]
        {
            Backends {
                picture: |_, _| None,
                visual: |pending, _, _, _| {
                    let (tx, rx) = std::sync::mpsc::channel();
                    let _ = tx.send(Err("no renderer for the camera image in this build".into()));
                    chat::VisualJob {
                        question: pending.question.text,
                        rx,
                    }
                },
            }
        }
    }
}

/// Which history an undoable step is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum UndoKind {
    Tree,
    Scene,
}

/// The run's settings: kept in the session, changed by commands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunSettings {
    /// The run's seed.
    pub seed: u64,
    /// Playback speed: simulated seconds per second (0.25 to 64).
    pub speed: f32,
    /// Who answers visual checks.
    pub perception: PerceptionKind,
}

/// What the last autosave wrote, to tell whether there is something new to write.
#[derive(Default)]
struct Autosaved {
    at: f64,
    text: String,
    chat: ChatSession,
    settings: Option<(u64, f32, f64, bool, Option<String>)>,
}

/// The app's state; see the module's note.
pub struct AppCore {
    doc: Document,
    setup: Option<Setup>,
    run: Option<RunState>,
    run_error: Option<String>,
    breakpoints: HashSet<NodeId>,
    status: String,
    scene_json_error: Option<String>,
    settings: RunSettings,
    recent: Vec<PathBuf>,
    pending_discard: Option<Pending>,
    chat: ChatState,
    persist: bool,
    autosaved: Autosaved,
    wake: Option<Wake>,
    backends: Backends,
    events: Vec<CoreEvent>,
    /// The history of undoable changes in order: which of the tree's and the scene's histories each step
    /// is in, so Ctrl+Z undoes the latest change of either.
    undo_kinds: Vec<UndoKind>,
    redo_kinds: Vec<UndoKind>,
    /// Environments before each scene edit (and after each undone one).
    scene_undo: Vec<crate::scene::Environment>,
    scene_redo: Vec<crate::scene::Environment>,
    /// Counts documents opened (a new document has its own revisions).
    doc_gen: u64,
    /// The environment was edited since the scene was opened (the session keeps the edited one).
    scene_edited: bool,
    /// A BehaviorTree.CPP log opened for replay (its own window).
    log_view: Option<LogView>,
    /// A running BehaviorTree.CPP tree watched over the Groot2 protocol (it fills `log_view`).
    #[cfg(not(target_arch = "wasm32"))]
    live: Option<Live>,
    /// What the last demo link could not do.
    link_problems: Vec<String>,
    /// Bumped whenever the scene changes (opened, edited): the world is rebuilt.
    scene_rev: u64,
    /// Bumped when the run settings change in a way that needs a fresh run.
    run_rev: u64,
    /// The (scene, tree, run) revisions the world and the run were built from.
    built: (u64, u64, u64),
    /// The arm's reach over the scene's objects, checked a few at a time as the author edits.
    reach: crate::sim::ReachChecker,
    /// Overlapping and floating bodies of the scene (recomputed when the scene changes).
    layout: Vec<crate::scene::SceneFinding>,
}

impl AppCore {
    /// The core as `start` asks: the scene and tree given, else the autosaved session (unless
    /// `no_session`), else the built-in cafe demo.
    pub fn new(start: &StartOptions) -> AppCore {
        let restored = if start.no_session || start.scene.is_some() || start.tree.is_some() {
            None
        } else {
            session::load()
        };
        let mut status = String::new();
        let scene_dir = start
            .scene
            .clone()
            .or_else(|| restored.as_ref().and_then(|s| s.scene_dir.clone()));
        let scene = match &scene_dir {
            Some(dir) => match files::load_scene(dir) {
                Ok(s) => s,
                Err(e) => {
                    status = format!(
                        "Could not open {}: {e}. Showing the cafe demo.",
                        dir.display()
                    );
                    crate::scene::builtin::demo_scene()
                }
            },
            None => crate::scene::builtin::demo_scene(),
        };
        let mut tree_text = restored.as_ref().and_then(|s| s.tree_text.clone());
        let mut tree_path = restored.as_ref().and_then(|s| s.tree_path.clone());
        if let Some(p) = &start.tree {
            #[cfg(not(target_arch = "wasm32"))]
            let read = crate::format::read_tree_file(p);
            #[cfg(target_arch = "wasm32")]
            let read: Result<crate::format::TreeFile, String> =
                Err("the browser opens files with File > Open files…".into());
            match read {
                Ok(t) => {
                    tree_text = Some(t.text);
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
        let mut scene = scene;
        let mut scene_edited = false;
        if let Some(text) = restored.as_ref().and_then(|s| s.environment.as_deref()) {
            match crate::scene::Environment::from_json_str(text) {
                Ok(env) => {
                    scene.environment = env;
                    scene_edited = true;
                }
                Err(e) => {
                    status = format!("The session's edited environment is not restored: {e}");
                }
            }
        }
        let mut doc = Document::new(scene, scene_dir, tree_text);
        doc.tree_path = tree_path;
        if restored.is_some() && !status.starts_with("The session") {
            status = "Restored the last session.".into();
        }
        let r = restored.as_ref();
        let misjudge = r.map(|s| s.misjudge).unwrap_or(0.0);
        let perception = if r.is_some_and(|s| s.use_vlm) {
            PerceptionKind::Vlm
        } else if misjudge > 0.0 {
            PerceptionKind::Misjudging(misjudge)
        } else {
            PerceptionKind::Truth
        };
        let mut core = AppCore {
            doc,
            setup: None,
            run: None,
            run_error: None,
            breakpoints: HashSet::new(),
            status,
            scene_json_error: None,
            settings: RunSettings {
                seed: r.map(|s| s.seed).unwrap_or(1),
                speed: r.map(|s| s.speed).unwrap_or(4.0),
                perception,
            },
            recent: r.map(|s| s.recent.clone()).unwrap_or_default(),
            pending_discard: None,
            chat: ChatState::new(r.and_then(|s| s.chat.clone())),
            persist: !start.no_session,
            autosaved: Autosaved::default(),
            wake: None,
            backends: Backends::default(),
            events: Vec::new(),
            link_problems: Vec::new(),
            log_view: None,
            #[cfg(not(target_arch = "wasm32"))]
            live: None,
            undo_kinds: Vec::new(),
            redo_kinds: Vec::new(),
            scene_undo: Vec::new(),
            scene_redo: Vec::new(),
            doc_gen: 0,
            scene_edited,
            scene_rev: 1,
            run_rev: 0,
            built: (0, 0, 0),
            reach: crate::sim::ReachChecker::default(),
            layout: Vec::new(),
        };
        core.sync();
        if restored.is_none() && start.first_launch_demo {
            core.queue_first_launch_demo();
        }
        core
    }

    /// Sets how the core wakes the UI when work off its thread finishes (egui's `request_repaint`).
    pub fn set_wake(&mut self, wake: Wake) {
        self.wake = Some(wake);
    }

    /// Sets how images and model answers are produced off the UI thread (the browser shell's way).
    pub fn set_backends(&mut self, backends: Backends) {
        self.backends = backends;
    }

    fn wake(&self) -> Wake {
        self.wake.clone().unwrap_or_else(|| Arc::new(|| {}))
    }

    /// The document: scene, tree, text, findings.
    pub fn document(&self) -> &Document {
        &self.doc
    }

    /// The run of the current tree, when the world and the tree allow one.
    pub fn run(&self) -> Option<&RunState> {
        self.run.as_ref()
    }

    /// Why there is no run (or why the last one could not start).
    pub fn run_error(&self) -> Option<&str> {
        self.run_error.as_deref()
    }

    /// The nodes the run pauses at when they start.
    pub fn breakpoints(&self) -> &HashSet<NodeId> {
        &self.breakpoints
    }

    /// The status line.
    pub fn status(&self) -> &str {
        &self.status
    }

    /// Why the last scene edit was refused, if it was.
    pub fn scene_error(&self) -> Option<&str> {
        self.scene_json_error.as_deref()
    }

    /// The run settings.
    pub fn run_settings(&self) -> RunSettings {
        self.settings
    }

    /// Recently opened files, newest first.
    pub fn recent(&self) -> &[PathBuf] {
        &self.recent
    }

    /// What waits for the user's "discard unsaved changes?" answer.
    pub fn pending_discard(&self) -> Option<&Pending> {
        self.pending_discard.as_ref()
    }

    /// The conversation, the model settings and the visual checks.
    pub fn chat(&self) -> &ChatState {
        &self.chat
    }

    /// The chat's provider without the recorder, for the panel's voice input and read-aloud.
    pub fn voice_provider(&mut self) -> Option<Arc<Provider>> {
        self.chat.bare_provider().ok()
    }

    /// Which tree versions are marked unverified (loaded anyway despite verifier errors), in order.
    pub fn versions_unverified(&self) -> Vec<bool> {
        self.chat.versions_unverified()
    }

    /// Counts scene changes: views that mirror the scene (its JSON text) refresh when it moves.
    pub fn scene_revision(&self) -> u64 {
        self.scene_rev
    }

    /// What the last demo link ([`Command::ApplyLink`]) could not do: unknown parameters, names not found.
    pub fn link_problems(&self) -> &[String] {
        &self.link_problems
    }

    /// Counts documents opened, to tell a new document's revisions from the old one's.
    fn doc_generation(&self) -> u64 {
        self.doc_gen
    }

    /// The live connection to a BehaviorTree.CPP tree, if there is one.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn live(&self) -> Option<&Live> {
        self.live.as_ref()
    }

    /// The BehaviorTree.CPP log opened for replay, if one is.
    pub fn log_view(&self) -> Option<&LogView> {
        self.log_view.as_ref()
    }

    /// Whether Ctrl+Z has something to undo (a tree or a scene change).
    pub fn can_undo(&self) -> bool {
        match self.undo_kinds.last() {
            Some(UndoKind::Scene) => true,
            _ => self.doc.editor.can_undo(),
        }
    }

    /// Whether Ctrl+Shift+Z has something to redo.
    pub fn can_redo(&self) -> bool {
        match self.redo_kinds.last() {
            Some(UndoKind::Scene) => true,
            _ => self.doc.editor.can_redo(),
        }
    }

    /// Replaces the environment as one undoable scene edit; the world is rebuilt.
    fn set_environment(&mut self, env: crate::scene::Environment) {
        let old = std::mem::replace(&mut self.doc.scene.environment, env);
        self.scene_undo.push(old);
        self.scene_redo.clear();
        self.undo_kinds.push(UndoKind::Scene);
        self.redo_kinds.clear();
        self.scene_edited = true;
        self.doc.recheck();
        self.scene_json_error = None;
        self.scene_rev += 1;
    }

    /// Undoes the latest change, of the tree or of the scene.
    fn undo(&mut self) {
        match self.undo_kinds.last() {
            Some(UndoKind::Scene) => {
                self.undo_kinds.pop();
                if let Some(env) = self.scene_undo.pop() {
                    let now = std::mem::replace(&mut self.doc.scene.environment, env);
                    self.scene_redo.push(now);
                    self.redo_kinds.push(UndoKind::Scene);
                    self.doc.recheck();
                    self.scene_rev += 1;
                    self.status = "Undid a scene edit; the world was rebuilt.".into();
                }
            }
            _ => {
                if self.doc.undo() {
                    self.undo_kinds.pop();
                    self.redo_kinds.push(UndoKind::Tree);
                }
            }
        }
    }

    /// Redoes the latest undone change.
    fn redo(&mut self) {
        match self.redo_kinds.last() {
            Some(UndoKind::Scene) => {
                self.redo_kinds.pop();
                if let Some(env) = self.scene_redo.pop() {
                    let now = std::mem::replace(&mut self.doc.scene.environment, env);
                    self.scene_undo.push(now);
                    self.undo_kinds.push(UndoKind::Scene);
                    self.doc.recheck();
                    self.scene_rev += 1;
                    self.status = "Redid a scene edit; the world was rebuilt.".into();
                }
            }
            _ => {
                if self.doc.redo() {
                    self.redo_kinds.pop();
                    self.undo_kinds.push(UndoKind::Tree);
                }
            }
        }
    }

    /// The events produced since the last call.
    pub fn take_events(&mut self) -> Vec<CoreEvent> {
        std::mem::take(&mut self.events)
    }

    /// Rebuilds what is derived from a state whose revision moved: the simulated world when the scene
    /// changed, a fresh run when the tree or the run settings changed.
    pub fn sync(&mut self) {
        let want = (self.scene_rev, self.doc.revision, self.run_rev);
        if want == self.built {
            return;
        }
        if want.0 != self.built.0 {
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
            self.layout = crate::scene::layout_findings(&self.doc.scene.environment);
            match &self.setup {
                Some(s) => self.reach.start(s),
                None => self.reach = crate::sim::ReachChecker::default(),
            }
        }
        self.built = want;
        self.reset_run();
    }

    /// A fresh run of the current tree with the current settings.
    fn reset_run(&mut self) {
        let Some(setup) = &self.setup else {
            self.run = None;
            return;
        };
        self.chat.visual_error = None;
        match RunState::new(
            setup,
            self.doc.tree(),
            self.settings.seed,
            self.settings.perception,
        ) {
            Ok(mut r) => {
                r.speed = self.settings.speed;
                r.limits.max_model_calls = self.chat.settings.max_model_calls;
                self.run = Some(r);
                self.run_error = None;
            }
            Err(e) => {
                self.run = None;
                self.run_error = Some(e);
            }
        }
    }

    /// Takes in the work done off the UI thread (model replies, visual checks, camera images), advances
    /// a playing run by `dt` seconds, and autosaves at app time `now`. Returns whether the views should
    /// draw again soon (a run is playing).
    pub fn poll(&mut self, now: f64, dt: f64) -> bool {
        if self.chat.demo_pending {
            self.start_demo_replay();
        }
        self.poll_plan_call();
        self.sync();
        self.poll_visual();
        let mut again = false;
        #[cfg(not(target_arch = "wasm32"))]
        if let Some(l) = &mut self.live {
            l.poll(&mut self.log_view);
            again = true;
        }
        if let Some(r) = &mut self.run {
            let wake = self.wake.clone().unwrap_or_else(|| Arc::new(|| {}));
            ask::sync(r, &self.backends, wake);
            r.advance(dt, &self.breakpoints);
            again |= r.playing;
        }
        if let Some(s) = &self.setup {
            if !self.reach.done() {
                self.reach.work(s, REACH_PER_POLL);
                again = true;
            }
        }
        self.autosave(now);
        again
    }

    /// What a run of this scene would hit, checked as the author edits: overlapping and floating bodies
    /// (at once) and objects out of the arm's reach (a few per frame; see [`SceneChecks::progress`]).
    pub fn scene_checks(&self) -> SceneChecks {
        SceneChecks {
            layout: self.layout.clone(),
            reach: self.reach.findings(),
            unreachable: self.reach.unreachable(),
            progress: self.reach.progress(),
            error: self.reach.error().map(str::to_string),
        }
    }

    /// Finishes the reach check now (tests, headless tools); the app lets [`AppCore::poll`] do it.
    pub fn finish_scene_checks(&mut self) {
        self.sync();
        if let Some(s) = &self.setup {
            while !self.reach.done() {
                self.reach.work(s, usize::MAX);
            }
        }
    }

    /// Writes the session when something in it changed and the last write is `AUTOSAVE_SECONDS` old.
    fn autosave(&mut self, now: f64) {
        if !self.persist || now - self.autosaved.at < AUTOSAVE_SECONDS {
            return;
        }
        let s = self.session();
        let settings = Some((
            s.seed,
            s.speed,
            s.misjudge,
            s.use_vlm,
            s.environment.clone(),
        ));
        let chat = self.chat.session();
        if self.autosaved.text == self.doc.text
            && self.autosaved.chat == chat
            && self.autosaved.settings == settings
        {
            return;
        }
        self.autosaved.at = now;
        match session::save(&s) {
            Ok(()) => {
                self.autosaved.text = self.doc.text.clone();
                self.autosaved.chat = chat;
                self.autosaved.settings = settings;
            }
            Err(e) => self.status = format!("Autosave failed: {e}"),
        }
    }

    /// What the session file would hold now (no secrets: the key is never part of it).
    pub fn session(&self) -> Session {
        let (misjudge, use_vlm) = match self.settings.perception {
            PerceptionKind::Misjudging(r) => (r, false),
            PerceptionKind::Vlm => (0.0, true),
            _ => (0.0, false),
        };
        Session {
            scene_dir: self.doc.scene_dir.clone(),
            tree_text: Some(self.doc.text.clone()),
            tree_path: self.doc.tree_path.clone(),
            recent: self.recent.clone(),
            seed: self.settings.seed,
            speed: self.settings.speed,
            misjudge,
            chat: Some(self.chat.session()),
            use_vlm,
            environment: self
                .scene_edited
                .then(|| self.doc.scene.environment.to_json_string()),
        }
    }

    /// Replaces the document by a new one on `scene` (a scene opened): the world is rebuilt, the
    /// breakpoints dropped, the panels told.
    fn replace_document(&mut self, doc: Document) {
        self.doc = doc;
        self.doc_gen += 1;
        self.scene_edited = false;
        self.undo_kinds.clear();
        self.redo_kinds.clear();
        self.scene_undo.clear();
        self.scene_redo.clear();
        self.scene_json_error = None;
        self.breakpoints.clear();
        self.scene_rev += 1;
        self.events.push(CoreEvent::DocumentReplaced);
    }

    /// Opens `scene` (from `dir`, if from disk) with its first tree.
    fn open_scene_value(&mut self, scene: Scene, dir: Option<PathBuf>) {
        self.replace_document(Document::new(scene, dir, None));
    }
}

/// Where `Groot2Publisher` listens by default (BehaviorTree.CPP's port), for the Connect window.
#[cfg(not(target_arch = "wasm32"))]
pub const BTCPP_ADDRESS: &str = crate::groot2::DEFAULT_ADDRESS;
/// Where `Groot2Publisher` listens by default (BehaviorTree.CPP's port), for the Connect window.
#[cfg(target_arch = "wasm32")]
pub const BTCPP_ADDRESS: &str = "127.0.0.1:1667";

/// Objects whose reach is checked per [`AppCore::poll`] (one frame): a few inverse-kinematics searches.
pub const REACH_PER_POLL: usize = 1;

/// The scene checks of [`AppCore::scene_checks`].
#[derive(Debug, Clone, PartialEq)]
pub struct SceneChecks {
    /// Overlapping, floating and misplaced bodies.
    pub layout: Vec<crate::scene::SceneFinding>,
    /// Objects the arm cannot reach from their asset's location, so far.
    pub reach: Vec<crate::scene::SceneFinding>,
    /// The instances out of reach so far, with the reason (for the viewport's red outline).
    pub unreachable: Vec<(String, String)>,
    /// Objects checked for reach, and in all.
    pub progress: (usize, usize),
    /// Why the reach check could not run.
    pub error: Option<String>,
}

/// How often (seconds of app time) the session is written when something changed.
pub const AUTOSAVE_SECONDS: f64 = 2.0;
