//! The chat panel: the planning conversation with the model (streamed replies, parse and verify results,
//! versions to restore), the model settings (the key lives in memory only), and the visual checks a VLM
//! answers during a run (image, question, answer). Model calls and renders run off the UI thread; the
//! panel polls them each frame.

use super::BtApp;
use crate::model::{
    spawn_with_wake, ApiKey, Call, CallEvent, Endpoint, Provider, Recording, RecordingProvider,
};
use crate::planner::{Conversation, ConversationData, PromptSet, Settings, TurnOutcome};
use crate::sim::{Evidence, Judgement};
use serde::{Deserialize, Serialize};
use std::sync::{Arc, Mutex};

/// One line of the chat as shown (and kept in the session; images are not kept).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Entry {
    /// What the user sent.
    User(String),
    /// The model's reply text.
    Model(String),
    /// A reply became tree version `version` (1-based in the display).
    Accepted {
        /// Index into the conversation's versions.
        version: usize,
        /// Verifier warnings, one per line.
        warnings: String,
    },
    /// A reply gave no usable tree; the tree stayed.
    Rejected(String),
    /// A reply compiled into a tree the verifier found errors in: shown with its findings and a
    /// "Load anyway" button that makes it a version marked unverified (the paper keeps a human in the
    /// loop instead of throwing the tree away).
    Unverified {
        /// The user's text of the turn.
        instruction: String,
        /// The model's reply.
        reply: String,
        /// The compiled tree, canonical MDSL.
        mdsl: String,
        /// The verifier's findings, one per line.
        findings: String,
        /// Index into the conversation's versions once loaded.
        version: Option<usize>,
    },
    /// A call failed.
    Error(String),
    /// A note from the app.
    Info(String),
    /// A visual check the model answered during a run.
    Visual {
        /// The node's text.
        question: String,
        /// `yes`, `no` or `cannot judge`.
        answer: String,
        /// The model's reason.
        reason: String,
        /// Index into [`ChatState::images`] of the image sent, while the app runs.
        #[serde(skip)]
        image: Option<usize>,
    },
}

/// Which provider answers.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub enum ProviderKind {
    /// An OpenAI-compatible server at the base URL.
    OpenAi,
    /// A recording file (no network).
    Replay(String),
}

/// The model settings kept in the session: everything but the key.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ModelSettings {
    /// Which provider.
    pub provider: ProviderKind,
    /// Base URL of the OpenAI-compatible server.
    pub base_url: String,
    /// Model name.
    pub model: String,
    /// The planner's settings (retries, automatic feedback and its rounds, temperature and top_p).
    pub planner: Settings,
    /// Stream replies token by token.
    pub stream: bool,
    /// Read the prose of the model's replies aloud (off by default).
    pub read_aloud: bool,
    /// Most visual checks the model answers in one run (a model that never says yes stops here).
    pub max_model_calls: u64,
    /// A prompt folder to read instead of the default ones (this project's layout or the paper's
    /// published one); empty: `BT_BUILDER_PROMPTS`, `./prompts`, else the built-in set.
    pub prompts_dir: String,
}

impl Default for ModelSettings {
    fn default() -> Self {
        let e = Endpoint::from_env();
        ModelSettings {
            provider: ProviderKind::OpenAi,
            base_url: e.base_url,
            model: e.model,
            planner: Settings::default(),
            stream: true,
            read_aloud: false,
            max_model_calls: crate::sim::Limits::default().max_model_calls,
            prompts_dir: String::new(),
        }
    }
}

/// What the chat keeps in the session file.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct ChatSession {
    /// The model settings (no key).
    pub settings: ModelSettings,
    /// The lines shown.
    pub entries: Vec<Entry>,
    /// The planning conversation (history and versions).
    pub conversation: Option<ConversationData>,
}

/// What a running call is for.
enum Purpose {
    Plan,
}

/// A visual check being answered off the UI thread.
struct VisualJob {
    question: String,
    rx: std::sync::mpsc::Receiver<Result<(Judgement, Evidence), String>>,
}

/// The chat's state.
pub struct ChatState {
    /// Settings kept in the session.
    pub settings: ModelSettings,
    /// The API key typed in Settings: memory only, never saved. Empty: `OPENAI_API_KEY` is used.
    pub api_key: String,
    /// The settings window is open.
    pub show_settings: bool,
    /// The message being typed.
    pub input: String,
    /// The lines shown.
    pub entries: Vec<Entry>,
    /// PNG images of visual checks, for the entries that show them.
    pub images: Vec<Vec<u8>>,
    textures: Vec<Option<egui::TextureHandle>>,
    conversation: Option<Conversation>,
    restored: Option<ConversationData>,
    call: Option<(Call, Purpose)>,
    streaming: String,
    status: String,
    visual: Option<VisualJob>,
    /// Why the last visual check could not be evaluated; the run waits until the user retries.
    pub visual_error: Option<String>,
    /// Prompt files opened in the page (the browser has no folders): file name -> text, in either
    /// layout; they replace the prompt folder while set. Memory only.
    pub prompt_files: Option<std::collections::BTreeMap<String, String>>,
    prompt_rx: Option<std::sync::mpsc::Receiver<PromptPick>>,
    /// The settings window changed the prompt source; applied after the window is drawn.
    prompts_dirty: bool,
    /// The prompt folder setting as last applied.
    prompts_applied: String,
    replay: Option<(String, Arc<Provider>)>,
    /// The first-launch demo waits for the first frame (it needs the UI context to wake the UI).
    demo_pending: bool,
    /// The call in flight replays the first-launch demo (its end says how to go on).
    demo_call: bool,
    /// While recording: every successful exchange (requests without credentials), to save for replay.
    record: Option<Arc<Mutex<Recording>>>,
    ptt: Option<crate::voice::PushToTalk>,
    speaker: Option<crate::voice::Speaker>,
    #[cfg(not(target_arch = "wasm32"))]
    save_dialog: Option<std::sync::mpsc::Receiver<Option<std::path::PathBuf>>>,
}

impl ChatState {
    /// A chat restored from the session (or empty).
    pub fn new(session: Option<ChatSession>) -> ChatState {
        let s = session.unwrap_or_default();
        ChatState {
            settings: s.settings,
            api_key: String::new(),
            show_settings: false,
            input: String::new(),
            entries: s.entries,
            images: Vec::new(),
            textures: Vec::new(),
            conversation: None,
            restored: s.conversation,
            call: None,
            streaming: String::new(),
            status: String::new(),
            visual: None,
            visual_error: None,
            prompt_files: None,
            prompt_rx: None,
            prompts_dirty: false,
            prompts_applied: String::new(),
            replay: None,
            demo_pending: false,
            demo_call: false,
            record: None,
            ptt: None,
            speaker: None,
            #[cfg(not(target_arch = "wasm32"))]
            save_dialog: None,
        }
    }

    /// What goes into the session file.
    pub fn session(&self) -> ChatSession {
        ChatSession {
            settings: self.settings.clone(),
            entries: self.entries.clone(),
            conversation: self
                .conversation
                .as_ref()
                .map(|c| c.data().clone())
                .or_else(|| self.restored.clone()),
        }
    }

    /// The provider the settings describe (wrapped in a recorder while recording).
    pub fn provider(&mut self) -> Result<Arc<Provider>, String> {
        let inner = self.bare_provider()?;
        Ok(match &self.record {
            Some(log) => Arc::new(Provider::Recording(RecordingProvider::new(
                inner,
                log.clone(),
            ))),
            None => inner,
        })
    }

    /// Starts recording the exchanges (or stops and forgets them).
    pub fn set_recording(&mut self, on: bool) {
        self.record = on.then(|| {
            Arc::new(Mutex::new(Recording::new(format!(
                "recorded by the BT Builder app from {} at {}; requests without credentials",
                self.settings.model, self.settings.base_url
            ))))
        });
    }

    /// The exchanges recorded so far.
    pub fn recording(&self) -> Option<Recording> {
        self.record
            .as_ref()
            .and_then(|l| l.lock().ok().map(|r| r.clone()))
    }

    fn bare_provider(&mut self) -> Result<Arc<Provider>, String> {
        match &self.settings.provider {
            ProviderKind::OpenAi => {
                let key =
                    ApiKey::new(self.api_key.clone()).or_else(|| Endpoint::from_env().api_key);
                Ok(Arc::new(Provider::openai(Endpoint::new(
                    &self.settings.base_url,
                    &self.settings.model,
                    key,
                ))))
            }
            ProviderKind::Replay(file) => {
                if let Some((f, p)) = &self.replay {
                    if f == file {
                        return Ok(p.clone());
                    }
                }
                let rec = load_recording(file)?;
                let p = Arc::new(Provider::replay(rec));
                self.replay = Some((file.clone(), p.clone()));
                Ok(p)
            }
        }
    }
}

#[cfg(not(target_arch = "wasm32"))]
fn load_recording(file: &str) -> Result<Recording, String> {
    Recording::load(file).map_err(|e| format!("{file}: {e}"))
}

/// In the browser: a built-in recording (e.g. `scenes/cafe/replays/clear_cups.json`) or one opened in the
/// page (File > Open files…, or dropped).
#[cfg(target_arch = "wasm32")]
fn load_recording(file: &str) -> Result<Recording, String> {
    let text = super::web_browser::recording_text(file).ok_or_else(|| {
        format!(
            "{file}: not a built-in recording and not opened in this page (File > Open files…); built in: {}",
            super::web::BUILTIN_RECORDINGS
                .iter()
                .map(|(p, _)| *p)
                .collect::<Vec<_>>()
                .join(", ")
        )
    })?;
    Recording::from_json_str(&text).map_err(|e| format!("{file}: {e}"))
}

/// The shipped recording a first launch replays in the chat (the cafe demo; built into the app, see
/// `web::BUILTIN_RECORDINGS`).
pub const DEMO_RECORDING: &str = "scenes/cafe/replays/clear_cups.json";

/// The first words of a recording's note (up to its first colon or full stop), for the chat's label.
fn note_head(note: &str) -> &str {
    let end = note.find([':', '.']).unwrap_or(note.len());
    note[..end].trim()
}

/// A prompt source picked in the settings window.
enum PromptPick {
    /// A folder (native).
    #[allow(dead_code)]
    Dir(String),
    /// Files opened in the page (browser): name -> text.
    #[allow(dead_code)]
    Files(std::collections::BTreeMap<String, String>),
}

/// The prompts the chat uses: files opened in the page, else the folder of the settings, else the
/// default folders or the built-in set; the scene folder's `prompts/` overrides on top.
fn prompts_for(app: &BtApp) -> Result<PromptSet, String> {
    if let Some(files) = &app.chat.prompt_files {
        let set = PromptSet::from_files(files).map_err(|e| e.to_string())?;
        #[cfg(not(target_arch = "wasm32"))]
        if let Some(dir) = app.doc.scene_dir.as_deref() {
            return set
                .with_overrides_from(dir.join("prompts"))
                .map_err(|e| e.to_string());
        }
        return Ok(set);
    }
    #[cfg(not(target_arch = "wasm32"))]
    {
        let dir = app.chat.settings.prompts_dir.trim();
        let flag = (!dir.is_empty()).then(|| std::path::Path::new(dir));
        crate::planner::load_prompts(flag, app.doc.scene_dir.as_deref()).map_err(|e| e.to_string())
    }
    #[cfg(target_arch = "wasm32")]
    {
        Ok(PromptSet::builtin())
    }
}

fn wake(ctx: &egui::Context) -> crate::model::Wake {
    let ctx = ctx.clone();
    Arc::new(move || ctx.request_repaint())
}

/// The raw text of the scene's node-definition file for the paper's `NODE_DEFINITION_PLACEHOLDER`: the
/// scene folder's `actions.json5` while it still reads as the definitions in use (not edited since);
/// otherwise none, and the planner renders the text from the definitions.
fn actions_file_for(app: &BtApp) -> Option<String> {
    #[cfg(not(target_arch = "wasm32"))]
    {
        let dir = app.doc.scene_dir.as_deref()?;
        let files = crate::scene::find_scene_files(dir).ok()?;
        let text = std::fs::read_to_string(files.actions).ok()?;
        let same =
            crate::actions::ActionSet::from_json5(&text).is_ok_and(|a| a == app.doc.scene.actions);
        same.then_some(text)
    }
    #[cfg(target_arch = "wasm32")]
    {
        let _ = app;
        None
    }
}

impl BtApp {
    fn conversation(&mut self) -> Result<&mut Conversation, String> {
        if self.chat.conversation.is_none() {
            let prompts = prompts_for(self)?;
            let env = self.doc.scene.environment.clone();
            let actions = self.doc.scene.actions.clone();
            let actions_file = actions_file_for(self);
            let c = match self.chat.restored.take() {
                Some(data) => Conversation::resume(prompts, env, actions, data),
                None => {
                    Conversation::new(prompts, env, actions, self.chat.settings.planner.clone())
                }
            };
            self.chat.conversation = Some(c.with_actions_file(actions_file));
        }
        let settings = self.chat.settings.planner.clone();
        let c = self.chat.conversation.as_mut().ok_or("no conversation")?;
        c.set_settings(settings);
        Ok(c)
    }

    /// Asks for the first-launch demo: on the built-in cafe demo (no scene folder, no tree file), the chat
    /// replays [`DEMO_RECORDING`] on the first frame (see [`BtApp::start_demo_replay`]).
    pub(super) fn queue_first_launch_demo(&mut self) {
        let on_demo = self.doc.scene_dir.is_none()
            && self.doc.tree_path.is_none()
            && self.doc.scene.name == "cafe"
            && self.chat.entries.is_empty();
        self.chat.demo_pending = on_demo;
    }

    /// Replays the shipped recording through the chat's own path, as a live reply would come: the
    /// recorded instruction becomes the user's message of a new conversation, the replay provider answers
    /// it (streamed), and the reply is parsed, compiled and verified into version 1. Nothing goes over
    /// the network and the model settings stay as they are, so the next message goes to the user's
    /// model. When the prompts in use are not the ones the recording answers, the chat says so instead.
    pub fn start_demo_replay(&mut self, ctx: &egui::Context) {
        self.chat.demo_pending = false;
        if self.chat.call.is_some() {
            return;
        }
        let Some(json) = super::web::builtin_recording(DEMO_RECORDING) else {
            return;
        };
        let recording = match Recording::from_json_str(json) {
            Ok(r) => r,
            Err(e) => {
                self.chat
                    .entries
                    .push(Entry::Error(format!("{DEMO_RECORDING}: {e}")));
                return;
            }
        };
        let Some(instruction) = super::web::recorded_instruction(json) else {
            return;
        };
        let req = match self
            .conversation()
            .and_then(|c| c.ask(&instruction, None).map_err(|e| e.to_string()))
        {
            Ok(r) => r,
            Err(e) => {
                self.chat.entries.push(Entry::Error(format!(
                    "The demo recording cannot be replayed: {e}"
                )));
                return;
            }
        };
        let key = crate::model::replay_key(&req);
        if !recording
            .exchanges
            .iter()
            .any(|e| crate::model::replay_key(&e.request) == key)
        {
            if let Some(c) = &mut self.chat.conversation {
                c.cancel();
            }
            self.chat.entries.push(Entry::Info(format!(
                "The demo conversation ({DEMO_RECORDING}) is not shown: the prompts in use differ from \
                 the ones it was recorded with. Set a model in ⚙ Settings to plan with it."
            )));
            return;
        }
        self.chat.entries.push(Entry::Info(format!(
            "Replayed from {DEMO_RECORDING} — a recording, not a live model (its note: \"{}\").",
            note_head(&recording.note)
        )));
        let provider = Arc::new(Provider::replay(recording));
        self.chat.entries.push(Entry::User(instruction));
        self.chat.streaming.clear();
        self.chat.status = format!("replaying {DEMO_RECORDING} …");
        self.chat.demo_call = true;
        self.chat.call = Some((
            spawn_with_wake(provider, req, true, wake(ctx)),
            Purpose::Plan,
        ));
        // A replay answers at once from its worker: waiting for it here (half a second at most) lets this
        // frame take the reply in, so `--screenshot`, which steps the run on its second frame, steps
        // version 1 and is not reset by a reply that comes later.
        #[cfg(not(target_arch = "wasm32"))]
        if let Some((call, _)) = &mut self.chat.call {
            let until = std::time::Instant::now() + std::time::Duration::from_millis(500);
            while !call.is_finished() && std::time::Instant::now() < until {
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
        }
    }

    /// The model settings (the settings window edits them; tests set a local server).
    pub fn model_settings_mut(&mut self) -> &mut ModelSettings {
        &mut self.chat.settings
    }

    /// The message being typed in the chat.
    pub fn chat_input_mut(&mut self) -> &mut String {
        &mut self.chat.input
    }

    /// The chat's lines.
    pub fn chat_entries(&self) -> &[Entry] {
        &self.chat.entries
    }

    /// The chat's state (the settings window's fields; tests).
    pub fn chat_mut(&mut self) -> &mut ChatState {
        &mut self.chat
    }

    /// Sends the typed message: the first one with the pre-prompt, later ones as feedback on the tree.
    pub fn send_chat(&mut self, ctx: &egui::Context) {
        let text = self.chat.input.trim().to_string();
        if text.is_empty() || self.chat.call.is_some() {
            return;
        }
        let current = self.doc.text.clone();
        let req = match self
            .conversation()
            .and_then(|c| c.ask(&text, Some(&current)).map_err(|e| e.to_string()))
        {
            Ok(r) => r,
            Err(e) => {
                self.chat.entries.push(Entry::Error(e));
                return;
            }
        };
        let provider = match self.chat.provider() {
            Ok(p) => p,
            Err(e) => {
                self.chat.entries.push(Entry::Error(e));
                if let Some(c) = &mut self.chat.conversation {
                    c.cancel();
                }
                return;
            }
        };
        self.chat.entries.push(Entry::User(text));
        self.chat.input.clear();
        self.chat.streaming.clear();
        self.chat.status = format!("asking {} …", provider.describe());
        let stream = self.chat.settings.stream;
        self.chat.call = Some((
            spawn_with_wake(provider, req, stream, wake(ctx)),
            Purpose::Plan,
        ));
    }

    /// Cancels the call in flight.
    pub fn cancel_chat(&mut self) {
        if let Some((call, _)) = &self.chat.call {
            call.cancel();
        }
    }

    /// Polls the planning call and the visual check in flight; starts a visual check when the run waits.
    pub fn poll_chat(&mut self, ctx: &egui::Context) {
        self.poll_prompt_pick();
        if self.chat.demo_pending {
            self.start_demo_replay(ctx);
        }
        self.poll_plan_call(ctx);
        self.poll_visual(ctx);
        self.poll_voice(ctx);
        #[cfg(not(target_arch = "wasm32"))]
        self.poll_save_dialog();
    }

    fn poll_voice(&mut self, ctx: &egui::Context) {
        if let Some(ptt) = &mut self.chat.ptt {
            if let Some(text) = ptt.poll() {
                if !self.chat.input.trim().is_empty() {
                    self.chat.input.push(' ');
                }
                self.chat.input.push_str(text.trim());
            }
            if ptt.is_busy() {
                ctx.request_repaint_after(std::time::Duration::from_millis(100));
            }
        }
        if let Some(sp) = &mut self.chat.speaker {
            sp.poll();
        }
    }

    /// Reads the prose of a reply aloud (the text before its first code block).
    fn read_aloud(&mut self, ctx: &egui::Context, reply: &str) {
        let prose = reply.split("```").next().unwrap_or("").trim();
        if prose.is_empty() {
            return;
        }
        let provider = self.chat.bare_provider().ok();
        let sp = self
            .chat
            .speaker
            .get_or_insert_with(|| crate::voice::Speaker::with_default_output(None));
        sp.set_provider(provider);
        sp.set_wake(Some(wake(ctx)));
        sp.set_enabled(true);
        if let Some(why) = sp.unavailable() {
            self.chat
                .entries
                .push(Entry::Error(format!("Cannot read the reply aloud: {why}")));
            return;
        }
        sp.speak(prose);
    }

    /// The push-to-talk button: click to start recording, click again to stop; the transcript lands in
    /// the input box.
    fn mic_button(&mut self, ui: &mut egui::Ui) {
        let recording = self.chat.ptt.as_ref().is_some_and(|p| p.is_recording());
        let label = if recording { "⏹ Stop" } else { "🎤 Talk" };
        let tip = self
            .chat
            .ptt
            .as_ref()
            .map(|p| p.status_text())
            .filter(|t| !t.is_empty())
            .unwrap_or_else(|| {
                "Push to talk: record an instruction, the model writes it down".into()
            });
        if ui.button(label).on_hover_text(tip).clicked() {
            let provider = self.chat.bare_provider().ok();
            let ctx = ui.ctx().clone();
            let ptt = self
                .chat
                .ptt
                .get_or_insert_with(|| crate::voice::PushToTalk::with_default_input(None));
            ptt.set_provider(provider);
            ptt.set_wake(Some(wake(&ctx)));
            if !ptt.is_recording() {
                if let Some(why) = ptt.unavailable() {
                    self.chat
                        .entries
                        .push(Entry::Error(format!("Push to talk is unavailable: {why}")));
                    return;
                }
            }
            ptt.toggle();
        }
        if let Some(p) = &self.chat.ptt {
            let t = p.status_text();
            if !t.is_empty() && p.is_busy() {
                ui.label(egui::RichText::new(t).small().weak());
            }
        }
    }

    #[cfg(not(target_arch = "wasm32"))]
    fn poll_save_dialog(&mut self) {
        let Some(rx) = &self.chat.save_dialog else {
            return;
        };
        match rx.try_recv() {
            Ok(picked) => {
                self.chat.save_dialog = None;
                if let (Some(path), Some(rec)) = (picked, self.chat.recording()) {
                    let line = match rec.save(&path) {
                        Ok(()) => Entry::Info(format!(
                            "Saved {} exchange(s) to {}; replay them with Settings > Replay a recording.",
                            rec.exchanges.len(),
                            path.display()
                        )),
                        Err(e) => Entry::Error(format!("{}: {e}", path.display())),
                    };
                    self.chat.entries.push(line);
                }
            }
            Err(std::sync::mpsc::TryRecvError::Empty) => {}
            Err(std::sync::mpsc::TryRecvError::Disconnected) => {
                self.chat.save_dialog = None;
                self.chat
                    .entries
                    .push(Entry::Error("the file dialog could not be shown".into()));
            }
        }
    }

    fn poll_plan_call(&mut self, ctx: &egui::Context) {
        let Some((call, _)) = &mut self.chat.call else {
            return;
        };
        for e in call.poll() {
            match e {
                CallEvent::Delta(d) => self.chat.streaming.push_str(&d),
                other => self.chat.status = other.to_string(),
            }
        }
        let Some(result) = call.result() else {
            return;
        };
        self.chat.call = None;
        self.chat.status.clear();
        let was_demo = std::mem::take(&mut self.chat.demo_call);
        let streamed = std::mem::take(&mut self.chat.streaming);
        let reply = match result {
            Ok(r) => r,
            Err(e) => {
                if !streamed.is_empty() {
                    self.chat.entries.push(Entry::Model(streamed));
                }
                self.chat.entries.push(Entry::Error(e.to_string()));
                if let Some(c) = &mut self.chat.conversation {
                    c.cancel();
                }
                return;
            }
        };
        self.chat.entries.push(Entry::Model(reply.text.clone()));
        if self.chat.settings.read_aloud && !was_demo {
            self.read_aloud(ctx, &reply.text);
        }
        let Some(conv) = &mut self.chat.conversation else {
            return;
        };
        match conv.receive(&reply.text) {
            TurnOutcome::Accepted {
                version_index,
                mdsl,
                warnings,
                ..
            } => {
                let warnings = warnings
                    .iter()
                    .map(|w| w.to_string())
                    .collect::<Vec<_>>()
                    .join("\n");
                self.chat.entries.push(Entry::Accepted {
                    version: version_index,
                    warnings,
                });
                self.load_version_text(mdsl);
                self.status = format!(
                    "The model's tree is version {}; changes since the last version are outlined in red.",
                    version_index + 1
                );
                if was_demo {
                    if self.doc.previous.is_none() {
                        // The first version: all of it is new (the shipped tree shown before is the same).
                        self.doc.previous = crate::format::mdsl::parse("root { wait }").ok();
                    }
                    self.chat.entries.push(Entry::Info(
                        "That was a recording. Press ▶ Play to run the tree; to talk to a model \
                         yourself, set a model in ⚙ Settings and type below — your message goes to it."
                            .into(),
                    ));
                    self.status = format!(
                        "The recorded reply's tree is version {}; press Play to run it.",
                        version_index + 1
                    );
                }
            }
            TurnOutcome::Rejected {
                reason,
                feedback,
                unverified,
            } => {
                match unverified {
                    Some(u) => self.chat.entries.push(Entry::Unverified {
                        instruction: u.instruction.clone(),
                        reply: u.reply.clone(),
                        mdsl: u.mdsl.clone(),
                        findings: u
                            .findings
                            .iter()
                            .map(|f| f.to_string())
                            .collect::<Vec<_>>()
                            .join("\n"),
                        version: None,
                    }),
                    None => self.chat.entries.push(Entry::Rejected(reason)),
                }
                if let Some(req) = feedback {
                    match self.chat.provider() {
                        Ok(p) => {
                            self.chat.entries.push(Entry::Info(
                                "Sent the reasons back to the model (automatic feedback).".into(),
                            ));
                            let stream = self.chat.settings.stream;
                            self.chat.call =
                                Some((spawn_with_wake(p, req, stream, wake(ctx)), Purpose::Plan));
                        }
                        Err(e) => self.chat.entries.push(Entry::Error(e)),
                    }
                }
            }
        }
    }

    fn poll_prompt_pick(&mut self) {
        let Some(rx) = &self.chat.prompt_rx else {
            return;
        };
        match rx.try_recv() {
            Ok(PromptPick::Dir(d)) => {
                self.chat.prompt_rx = None;
                self.chat.settings.prompts_dir = d;
                self.chat.prompt_files = None;
                self.prompts_changed();
            }
            Ok(PromptPick::Files(f)) => {
                self.chat.prompt_rx = None;
                self.chat.prompt_files = Some(f);
                self.prompts_changed();
            }
            Err(std::sync::mpsc::TryRecvError::Empty) => {}
            Err(std::sync::mpsc::TryRecvError::Disconnected) => self.chat.prompt_rx = None,
        }
    }

    /// The prompt source changed: the conversation is rebuilt from its data with the new prompts (its
    /// history stays), and the chat says where each part now comes from, or why the prompts cannot be
    /// read.
    pub fn prompts_changed(&mut self) {
        self.chat.prompts_applied = self.chat.settings.prompts_dir.clone();
        if let Some(c) = self.chat.conversation.take() {
            self.chat.restored = Some(c.data().clone());
        }
        let line = match prompts_for(self) {
            Ok(p) => {
                let list: Vec<String> = p
                    .origins()
                    .into_iter()
                    .map(|(part, origin)| format!("{part}: {origin}"))
                    .collect();
                Entry::Info(format!("Prompts in use:\n{}", list.join("\n")))
            }
            Err(e) => Entry::Error(format!("The prompts cannot be read: {e}")),
        };
        self.chat.entries.push(line);
    }

    /// Puts a version's tree into the editor (undoable; the previous tree is kept for the red outlines).
    fn load_version_text(&mut self, mdsl: String) {
        self.doc.text = mdsl;
        self.doc.text_changed();
        self.reset_run();
    }

    fn poll_visual(&mut self, ctx: &egui::Context) {
        if let Some(job) = &self.chat.visual {
            match job.rx.try_recv() {
                Ok(result) => {
                    let question = job.question.clone();
                    self.chat.visual = None;
                    self.visual_done(question, result);
                }
                Err(std::sync::mpsc::TryRecvError::Empty) => {}
                Err(std::sync::mpsc::TryRecvError::Disconnected) => {
                    self.chat.visual = None;
                    self.chat.visual_error = Some("the visual check's worker stopped".into());
                }
            }
            return;
        }
        if self.chat.visual_error.is_some() {
            return;
        }
        if let Some(r) = &mut self.run {
            r.limits.max_model_calls = self.chat.settings.max_model_calls;
            if let Some(l) = r.limit_reached() {
                if r.run.waiting().is_some() {
                    self.chat.visual_error = Some(format!("The run {l}."));
                    r.playing = false;
                    r.paused_because = Some(l.to_string());
                }
                return;
            }
        }
        let Some(pending) = self.run.as_ref().and_then(|r| r.run.waiting().cloned()) else {
            return;
        };
        let provider = match self.chat.provider() {
            Ok(p) => p,
            Err(e) => {
                self.chat.visual_error = Some(e);
                return;
            }
        };
        let prompts = match prompts_for(self) {
            Ok(p) => p,
            Err(e) => {
                self.chat.visual_error = Some(e);
                return;
            }
        };
        self.chat.status = format!("asking the model: \"{}\" …", pending.question.text);
        self.chat.visual = Some(start_visual(pending, provider, prompts, wake(ctx)));
    }

    fn visual_done(&mut self, question: String, result: Result<(Judgement, Evidence), String>) {
        self.chat.status.clear();
        match result {
            Ok((judgement, evidence)) => {
                let (answer, reason) = match &judgement {
                    Judgement::Yes(r) => ("yes", r.clone()),
                    Judgement::No(r) => ("no", r.clone()),
                    Judgement::CannotJudge(r) => ("cannot judge", r.clone()),
                    Judgement::Pending => ("pending", String::new()),
                };
                self.chat.images.push(evidence.image_png.clone());
                self.chat.entries.push(Entry::Visual {
                    question,
                    answer: answer.into(),
                    reason,
                    image: Some(self.chat.images.len() - 1),
                });
                if let Some(r) = &mut self.run {
                    r.run.answer(judgement, Some(evidence));
                }
            }
            Err(e) => {
                self.chat.entries.push(Entry::Error(e.clone()));
                self.chat.visual_error = Some(e);
                if let Some(r) = &mut self.run {
                    r.playing = false;
                    r.paused_because = Some("a visual check could not be evaluated".into());
                }
            }
        }
    }

    /// The chat panel.
    pub fn chat_panel(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        ui.horizontal(|ui| {
            ui.heading("Chat with the planner");
            if ui.button("⚙ Settings").clicked() {
                self.chat.show_settings = !self.chat.show_settings;
            }
        });
        ui.label(
            egui::RichText::new(match &self.chat.settings.provider {
                ProviderKind::OpenAi => format!(
                    "{} at {}",
                    self.chat.settings.model, self.chat.settings.base_url
                ),
                ProviderKind::Replay(f) => format!("replay of {f}"),
            })
            .small()
            .weak(),
        );
        self.versions_bar(ui);
        ui.separator();
        let input_height = 90.0;
        egui::ScrollArea::vertical()
            .id_salt("chat_log")
            .max_height((ui.available_height() - input_height).max(80.0))
            .stick_to_bottom(true)
            .show(ui, |ui| {
                for i in 0..self.chat.entries.len() {
                    self.entry_ui(ui, i);
                }
                if self.chat.call.is_some() {
                    ui.add(egui::Spinner::new());
                    if !self.chat.streaming.is_empty() {
                        ui.label(
                            egui::RichText::new(&self.chat.streaming)
                                .monospace()
                                .small(),
                        );
                    }
                }
            });
        if !self.chat.status.is_empty() {
            ui.label(egui::RichText::new(&self.chat.status).weak());
        }
        if let Some(e) = self.chat.visual_error.clone() {
            ui.colored_label(egui::Color32::from_rgb(0xe5, 0x48, 0x48), &e);
            if ui.button("Retry the visual check").clicked() {
                self.chat.visual_error = None;
            }
        }
        let edit = ui.add(
            egui::TextEdit::multiline(&mut self.chat.input)
                .desired_rows(2)
                .desired_width(f32::INFINITY)
                .hint_text("Tell the robot what to do, e.g. \"throw away all cups on the table\" (Ctrl+Enter sends)"),
        );
        let send_key = edit.has_focus()
            && ui.input(|i| i.key_pressed(egui::Key::Enter) && i.modifiers.command);
        ui.horizontal(|ui| {
            let busy = self.chat.call.is_some();
            if ui
                .add_enabled(
                    !busy && !self.chat.input.trim().is_empty(),
                    egui::Button::new("Send"),
                )
                .clicked()
                || (send_key && !busy)
            {
                self.send_chat(&ctx);
            }
            if busy && ui.button("Cancel").clicked() {
                self.cancel_chat();
            }
            self.mic_button(ui);
            if ui
                .add_enabled(!busy, egui::Button::new("New conversation"))
                .on_hover_text("Forget the conversation (the tree stays)")
                .clicked()
            {
                if let Some(c) = &mut self.chat.conversation {
                    c.clear();
                }
                self.chat.restored = None;
                self.chat
                    .entries
                    .push(Entry::Info("New conversation.".into()));
            }
        });
        if self.chat.show_settings {
            self.settings_window(&ctx);
        }
    }

    /// Which tree versions are marked unverified (loaded anyway despite verifier errors), in order.
    pub fn chat_versions_unverified(&self) -> Vec<bool> {
        let versions = match &self.chat.conversation {
            Some(c) => c.versions(),
            None => match &self.chat.restored {
                Some(d) => &d.versions[..],
                None => &[],
            },
        };
        versions.iter().map(|v| v.unverified).collect()
    }

    fn versions_bar(&mut self, ui: &mut egui::Ui) {
        let marks = self.chat_versions_unverified();
        if marks.is_empty() {
            return;
        }
        ui.horizontal_wrapped(|ui| {
            ui.label("Versions:");
            for (i, unverified) in marks.into_iter().enumerate() {
                let (label, tip) = if unverified {
                    (
                        format!("v{} (unverified)", i + 1),
                        "Restore this version (undoable): the model's tree loaded anyway, with verifier errors to fix by hand",
                    )
                } else {
                    (
                        format!("v{}", i + 1),
                        "Restore this version of the tree (undoable)",
                    )
                };
                if ui.small_button(label).on_hover_text(tip).clicked() {
                    self.restore_version(i);
                }
            }
            let count = self.chat_versions_unverified().len();
            ui.menu_button("Compare…", |ui| {
                for i in 0..count {
                    let label = format!("with v{}", i + 1);
                    if ui
                        .button(label)
                        .on_hover_text("Outline in red what the current tree changed since this version")
                        .clicked()
                    {
                        self.compare_with_version(i);
                        ui.close();
                    }
                }
            });
        });
    }

    /// Marks in the graph what the current tree changed since tree version `i` (by tree matching), without
    /// loading that version: "compare with version N".
    pub fn compare_with_version(&mut self, i: usize) {
        let text = match &self.chat.conversation {
            Some(c) => c.versions().get(i).map(|v| v.mdsl.clone()),
            None => self
                .chat
                .restored
                .as_ref()
                .and_then(|d| d.versions.get(i).map(|v| v.mdsl.clone())),
        };
        let Some(text) = text else {
            return;
        };
        match crate::format::mdsl::parse(&text) {
            Ok(old) => {
                self.doc.compare_with(old);
                self.status = format!(
                    "Outlined in red what changed since version {} of the tree.",
                    i + 1
                );
            }
            Err(e) => self.status = format!("Version {} does not parse: {e}", i + 1),
        }
    }

    /// Loads the tree of chat line `entry` (a reply the verifier objected to) into the editor as a new
    /// version marked unverified, for the person to fix by hand. Nothing happens for other lines.
    pub fn load_unverified(&mut self, entry: usize) {
        let Some(Entry::Unverified {
            instruction,
            reply,
            mdsl,
            ..
        }) = self.chat.entries.get(entry).cloned()
        else {
            return;
        };
        let index = match self.conversation() {
            Ok(c) => c.keep_unverified_text(&instruction, &mdsl, &reply),
            Err(e) => {
                self.chat.entries.push(Entry::Error(e));
                return;
            }
        };
        if let Some(Entry::Unverified { version, .. }) = self.chat.entries.get_mut(entry) {
            *version = Some(index);
        }
        self.load_version_text(mdsl);
        self.status = format!(
            "Loaded the model's tree as version {} (UNVERIFIED): fix the verifier's errors by hand.",
            index + 1
        );
    }

    /// Restores tree version `i` from the conversation.
    pub fn restore_version(&mut self, i: usize) {
        let text = match self.conversation() {
            Ok(c) => c.restore(i).map(|v| v.mdsl.clone()),
            Err(e) => {
                self.chat.entries.push(Entry::Error(e));
                return;
            }
        };
        if let Some(t) = text {
            self.load_version_text(t);
            self.status = format!("Restored version {} of the tree.", i + 1);
        }
    }

    fn entry_ui(&mut self, ui: &mut egui::Ui, i: usize) {
        let red = egui::Color32::from_rgb(0xe5, 0x48, 0x48);
        match self.chat.entries[i].clone() {
            Entry::User(t) => {
                ui.label(egui::RichText::new(format!("You: {t}")).strong());
            }
            Entry::Model(t) => {
                // The reply's prose (its reasoning before the code block) is shown as it is; the whole
                // reply, dictionary included, folds out below it.
                let prose = t.split("```").next().unwrap_or("").trim();
                if !prose.is_empty() {
                    ui.label(format!("Model: {prose}"));
                }
                egui::CollapsingHeader::new(format!("Model reply ({} characters)", t.len()))
                    .id_salt(("reply", i))
                    .default_open(false)
                    .show(ui, |ui| {
                        ui.label(egui::RichText::new(t).monospace().small());
                    });
            }
            Entry::Accepted { version, warnings } => {
                ui.horizontal(|ui| {
                    ui.colored_label(
                        egui::Color32::from_rgb(0x3c, 0xa0, 0x50),
                        format!("✔ Tree version {} verified and loaded.", version + 1),
                    );
                    if ui.small_button("Restore").clicked() {
                        self.restore_version(version);
                    }
                });
                if !warnings.is_empty() {
                    ui.colored_label(egui::Color32::from_rgb(0xe0, 0xa0, 0x20), warnings);
                }
            }
            Entry::Rejected(r) => {
                ui.colored_label(
                    red,
                    format!("✘ No usable tree; the current tree stays.\n{r}"),
                );
            }
            Entry::Unverified {
                findings, version, ..
            } => {
                let amber = egui::Color32::from_rgb(0xe0, 0xa0, 0x20);
                match version {
                    None => {
                        ui.colored_label(
                            red,
                            "✘ The model's tree has verifier errors; the current tree stays.",
                        );
                    }
                    Some(v) => {
                        ui.colored_label(
                            amber,
                            format!(
                                "⚠ Tree version {} loaded UNVERIFIED: fix the errors by hand.",
                                v + 1
                            ),
                        );
                    }
                }
                ui.label(egui::RichText::new(findings).monospace().small().color(red));
                ui.horizontal(|ui| match version {
                    None => {
                        if ui
                            .button("Load anyway")
                            .on_hover_text(
                                "Put this tree into the editor as a new version marked unverified, \
                                 to fix by hand",
                            )
                            .clicked()
                        {
                            self.load_unverified(i);
                        }
                    }
                    Some(v) => {
                        if ui.small_button("Restore").clicked() {
                            self.restore_version(v);
                        }
                    }
                });
            }
            Entry::Error(e) => {
                ui.colored_label(red, e);
            }
            Entry::Info(t) => {
                ui.label(egui::RichText::new(t).weak());
            }
            Entry::Visual {
                question,
                answer,
                reason,
                image,
            } => {
                ui.group(|ui| {
                    ui.label(format!("Visual check: \"{question}\""));
                    if let Some(k) = image {
                        if let Some(tex) = self.texture(ui.ctx(), k) {
                            ui.image((tex.id(), egui::vec2(192.0, 144.0)));
                        }
                    }
                    ui.label(egui::RichText::new(format!("Answer: {answer}, {reason}")).strong());
                });
            }
        }
    }

    fn texture(&mut self, ctx: &egui::Context, k: usize) -> Option<egui::TextureHandle> {
        if self.chat.textures.len() <= k {
            self.chat.textures.resize(k + 1, None);
        }
        if self.chat.textures[k].is_none() {
            let png = self.chat.images.get(k)?;
            let (w, h, rgba) = decode_png(png)?;
            let img = egui::ColorImage::from_rgba_unmultiplied([w, h], &rgba);
            self.chat.textures[k] =
                Some(ctx.load_texture(format!("visual-{k}"), img, egui::TextureOptions::LINEAR));
        }
        self.chat.textures[k].clone()
    }

    fn settings_window(&mut self, ctx: &egui::Context) {
        let mut open = true;
        egui::Window::new("Model settings")
            .open(&mut open)
            .resizable(false)
            .show(ctx, |ui| {
                let s = &mut self.chat.settings;
                ui.horizontal(|ui| {
                    ui.radio_value(&mut s.provider, ProviderKind::OpenAi, "OpenAI-compatible server");
                    let is_replay = matches!(s.provider, ProviderKind::Replay(_));
                    if ui.radio(is_replay, "Replay a recording").clicked() && !is_replay {
                        s.provider = ProviderKind::Replay(String::new());
                    }
                });
                match &mut s.provider {
                    ProviderKind::OpenAi => {
                        egui::Grid::new("model_settings").num_columns(2).show(ui, |ui| {
                            ui.label("Base URL");
                            ui.text_edit_singleline(&mut s.base_url);
                            ui.end_row();
                            ui.label("Model");
                            ui.text_edit_singleline(&mut s.model);
                            ui.end_row();
                            ui.label("API key");
                            ui.add(
                                egui::TextEdit::singleline(&mut self.chat.api_key)
                                    .password(true)
                                    .hint_text("empty: OPENAI_API_KEY"),
                            );
                            ui.end_row();
                        });
                        ui.label(
                            egui::RichText::new(
                                "The key stays in memory and is never written to any file. Azure OpenAI: \
                                 https://NAME.openai.azure.com/openai/deployments/DEPLOYMENT; Ollama: \
                                 http://localhost:11434/v1; vLLM: http://localhost:8000/v1.",
                            )
                            .small()
                            .weak(),
                        );
                    }
                    ProviderKind::Replay(file) => {
                        ui.horizontal(|ui| {
                            ui.label("Recording file");
                            ui.text_edit_singleline(file);
                        });
                        self.chat.replay = None;
                    }
                }
                ui.separator();
                let p = &mut s.planner;
                ui.horizontal(|ui| {
                    ui.label("Retries in the template");
                    ui.add(egui::DragValue::new(&mut p.retries).range(1..=100));
                });
                ui.horizontal(|ui| {
                    ui.label("Temperature");
                    ui.add(
                        egui::DragValue::new(&mut p.temperature)
                            .range(0.0..=2.0)
                            .speed(0.05)
                            .max_decimals(2),
                    )
                    .on_hover_text("Sampling temperature of plan requests (the paper's code: 0.2)");
                    ui.label("top_p");
                    ui.add(
                        egui::DragValue::new(&mut p.top_p)
                            .range(0.01..=1.0)
                            .speed(0.05)
                            .max_decimals(2),
                    )
                    .on_hover_text("Nucleus sampling of plan requests (the paper's code: 0.5)");
                });
                ui.checkbox(
                    &mut p.auto_feedback,
                    "Send unusable replies' reasons back to the model automatically",
                );
                ui.add_enabled_ui(p.auto_feedback, |ui| {
                    ui.horizontal(|ui| {
                        ui.label("At most");
                        ui.add(egui::DragValue::new(&mut p.feedback_rounds).range(1..=10));
                        ui.label("rounds per message");
                    });
                });
                ui.checkbox(&mut s.stream, "Stream replies as they are written");
                ui.checkbox(&mut s.read_aloud, "Read replies aloud (the server's /audio/speech)");
                ui.horizontal(|ui| {
                    ui.label("Visual checks per run at most");
                    ui.add(egui::DragValue::new(&mut s.max_model_calls).range(1..=10_000));
                });
                ui.separator();
                ui.horizontal(|ui| {
                    ui.label("Prompts");
                    #[cfg(not(target_arch = "wasm32"))]
                    {
                        let edit = ui.add(
                            egui::TextEdit::singleline(&mut s.prompts_dir)
                                .hint_text("folder; empty: ./prompts or built in"),
                        );
                        if edit.lost_focus() && s.prompts_dir != self.chat.prompts_applied {
                            self.chat.prompts_dirty = true;
                        }
                        if ui
                            .add_enabled(self.chat.prompt_rx.is_none(), egui::Button::new("Choose…"))
                            .on_hover_text(
                                "A prompt folder: this project's (role.txt, ...) or the paper's published \
                                 one (role_prompt.txt, ...), unchanged",
                            )
                            .clicked()
                        {
                            let (tx, rx) = std::sync::mpsc::channel();
                            std::thread::spawn(move || {
                                if let Some(d) = rfd::FileDialog::new().pick_folder() {
                                    let _ = tx.send(PromptPick::Dir(d.display().to_string()));
                                }
                            });
                            self.chat.prompt_rx = Some(rx);
                        }
                    }
                    #[cfg(target_arch = "wasm32")]
                    {
                        ui.label(match &self.chat.prompt_files {
                            Some(f) => format!("{} file(s) opened", f.len()),
                            None => "built in".to_string(),
                        });
                        if ui
                            .add_enabled(
                                self.chat.prompt_rx.is_none(),
                                egui::Button::new("Open prompt files…"),
                            )
                            .on_hover_text(
                                "Every file of a prompt folder: this project's (role.txt, ...) or the \
                                 paper's published one (role_prompt.txt, ...), unchanged",
                            )
                            .clicked()
                        {
                            let (tx, rx) = std::sync::mpsc::channel();
                            let ctx = ui.ctx().clone();
                            wasm_bindgen_futures::spawn_local(async move {
                                let picked = rfd::AsyncFileDialog::new()
                                    .set_title("Open the prompt files")
                                    .add_filter("prompt files", &["txt"])
                                    .pick_files()
                                    .await;
                                if let Some(handles) = picked {
                                    let mut files = std::collections::BTreeMap::new();
                                    for h in handles {
                                        let text = String::from_utf8_lossy(&h.read().await)
                                            .replace("\r\n", "\n");
                                        files.insert(h.file_name(), text);
                                    }
                                    let _ = tx.send(PromptPick::Files(files));
                                    ctx.request_repaint();
                                }
                            });
                            self.chat.prompt_rx = Some(rx);
                        }
                    }
                    if self.chat.prompt_files.is_some() && ui.small_button("Use built in").clicked() {
                        self.chat.prompt_files = None;
                        self.chat.prompts_dirty = true;
                    }
                });
                ui.separator();
                let mut on = self.chat.record.is_some();
                if ui
                    .checkbox(&mut on, "Record requests and replies (never the key) for replay")
                    .changed()
                {
                    self.chat.set_recording(on);
                }
                if let Some(rec) = self.chat.recording() {
                    ui.horizontal(|ui| {
                        ui.label(format!("{} exchange(s) recorded", rec.exchanges.len()));
                        #[cfg(not(target_arch = "wasm32"))]
                        if ui
                            .add_enabled(
                                self.chat.save_dialog.is_none() && !rec.exchanges.is_empty(),
                                egui::Button::new("Save recording…"),
                            )
                            .clicked()
                        {
                            let (tx, rx) = std::sync::mpsc::channel();
                            std::thread::spawn(move || {
                                let picked = rfd::FileDialog::new()
                                    .add_filter("Recording", &["json"])
                                    .set_file_name("recording.json")
                                    .save_file();
                                let _ = tx.send(picked);
                            });
                            self.chat.save_dialog = Some(rx);
                        }
                    });
                }
            });
        if !open {
            self.chat.show_settings = false;
        }
        if prompts_changed_now(&mut self.chat) {
            self.prompts_changed();
        }
    }
}

/// Whether the settings window changed the prompt source this frame (then forgets it).
fn prompts_changed_now(chat: &mut ChatState) -> bool {
    std::mem::take(&mut chat.prompts_dirty)
}

/// Decodes a PNG into width, height and RGBA8 pixels.
pub fn decode_png(bytes: &[u8]) -> Option<(usize, usize, Vec<u8>)> {
    let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder.read_info().ok()?;
    let mut buf = vec![0; reader.output_buffer_size()?];
    let info = reader.next_frame(&mut buf).ok()?;
    let (w, h) = (info.width as usize, info.height as usize);
    let rgba = match info.color_type {
        png::ColorType::Rgba => buf[..w * h * 4].to_vec(),
        png::ColorType::Rgb => buf[..w * h * 3]
            .chunks(3)
            .flat_map(|c| [c[0], c[1], c[2], 255])
            .collect(),
        _ => return None,
    };
    Some((w, h, rgba))
}

#[cfg(not(target_arch = "wasm32"))]
fn start_visual(
    pending: crate::sim::PendingQuestion,
    provider: Arc<Provider>,
    prompts: PromptSet,
    wake: crate::model::Wake,
) -> VisualJob {
    let (tx, rx) = std::sync::mpsc::channel();
    let question = pending.question.text.clone();
    std::thread::spawn(move || {
        let result = visual_blocking(&pending, provider, &prompts);
        let _ = tx.send(result);
        wake();
    });
    VisualJob { question, rx }
}

/// Renders the head camera and asks the model, on a worker thread (one renderer per app, opened once).
#[cfg(not(target_arch = "wasm32"))]
fn visual_blocking(
    pending: &crate::sim::PendingQuestion,
    provider: Arc<Provider>,
    prompts: &PromptSet,
) -> Result<(Judgement, Evidence), String> {
    use crate::render::OffscreenRenderer;
    use std::sync::{Mutex, OnceLock};
    static RENDERER: OnceLock<Mutex<Result<OffscreenRenderer, String>>> = OnceLock::new();
    let cell =
        RENDERER.get_or_init(|| Mutex::new(OffscreenRenderer::new().map_err(|e| e.to_string())));
    let mut guard = cell.lock().map_err(|_| "the renderer is unavailable")?;
    let renderer = guard
        .as_mut()
        .map_err(|e| format!("visual checks need a renderer for the camera image: {e}"))?;
    crate::vision::ask_blocking(renderer, &provider, prompts, pending)
}

/// In the browser: renders the head camera through the app's wgpu device, reads it back without blocking
/// and asks the model, all on the browser's event loop.
#[cfg(target_arch = "wasm32")]
fn start_visual(
    pending: crate::sim::PendingQuestion,
    provider: Arc<Provider>,
    prompts: PromptSet,
    wake: crate::model::Wake,
) -> VisualJob {
    let (tx, rx) = std::sync::mpsc::channel();
    let question = pending.question.text.clone();
    wasm_bindgen_futures::spawn_local(async move {
        let result = super::web_browser::visual_check(pending, provider, prompts).await;
        let _ = tx.send(result);
        wake();
    });
    VisualJob { question, rx }
}
