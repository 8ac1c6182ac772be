//! Every change of the app's state is one [`Command`], applied in one place: [`AppCore::apply`].

use super::{AppCore, ModelSettings, Pending, PerceptionKind};
use crate::scene::{Environment, Severity};
use crate::sim::Setup;
use crate::tree::{NodeId, NodeKind};
use std::path::PathBuf;

/// An undoable edit of the tree's structure or of a node (what the graph and the inspector do).
#[derive(Debug, Clone, PartialEq)]
pub enum TreeEdit {
    /// A new node of `kind` as child `index` of `parent`.
    Insert {
        /// The parent node.
        parent: NodeId,
        /// Position among its children.
        index: usize,
        /// The new node.
        kind: NodeKind,
    },
    /// Deletes a node and its subtree.
    Delete(NodeId),
    /// Moves a node under `parent` at `index`.
    Move {
        /// The node moved.
        node: NodeId,
        /// Its new parent.
        parent: NodeId,
        /// Its position there.
        index: usize,
    },
    /// Wraps a node in a new decorator or composite of `kind`.
    Wrap {
        /// The node wrapped.
        node: NodeId,
        /// The wrapper.
        kind: NodeKind,
    },
    /// Replaces a wrapper by its only child.
    Unwrap(NodeId),
    /// Changes a node's kind, keeping its children where the new kind allows.
    ChangeKind {
        /// The node.
        node: NodeId,
        /// Its new kind.
        kind: NodeKind,
    },
    /// Sets a leaf's call: the action or condition name and its arguments.
    EditCall {
        /// The node.
        node: NodeId,
        /// The action or condition.
        name: String,
        /// Its arguments.
        args: Vec<crate::tree::Arg>,
    },
}

/// A change of the app's state. Panels, the toolbar, the JavaScript handle and tests send these.
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    // --- files and scenes
    /// Opens the built-in cafe demo (asks first when there are unsaved changes).
    OpenDemo,
    /// Opens a scene folder, a scene file's folder or a tree file (asks first when there are unsaved
    /// changes).
    OpenPath(PathBuf),
    /// Starts a new empty scene (asks first when there are unsaved changes): the floor and the robot at
    /// its first location, with an action set of [`crate::scene::builtin::ACTION_SETS`]; written into
    /// `dir` (native) or kept in memory.
    NewScene {
        /// The folder to write it into.
        dir: Option<PathBuf>,
        /// The action set's name.
        actions: String,
    },
    /// Answers the "discard unsaved changes?" question.
    ConfirmDiscard(bool),
    /// Opens a built-in scene by name with its first tree (unsaved changes are dropped: the handle's and
    /// the demo links' way in).
    OpenBuiltinScene(String),
    /// Loads one of the scene's trees by name as an undoable edit.
    OpenSceneTree(String),
    /// Replaces the tree by a text in any format, told apart by the file name, else by content.
    OpenTreeText {
        /// The file's name (its extension tells the format).
        name: String,
        /// The file's text.
        text: String,
    },
    /// Opens files handed over as bytes: a tree, a scene's files, or a recording for the replay provider.
    OpenFiles(Vec<(String, Vec<u8>)>),
    /// Opens a BehaviorTree.CPP log (`.btlog` or `.db3`) for replay in its own window.
    OpenLog {
        /// The file's name.
        name: String,
        /// Its bytes.
        bytes: Vec<u8>,
    },
    /// Closes the log window (and a live connection).
    CloseLog,
    /// Watches a running BehaviorTree.CPP tree (`Groot2Publisher`) at `HOST:PORT` in the log window.
    ConnectBtcpp(String),
    /// Sets or removes a breakpoint on a watched node (through the protocol's hooks).
    BtcppBreakpoint(u16),
    /// Lets a watched node stopped at its breakpoint go on with SUCCESS (`true`) or FAILURE.
    BtcppRelease {
        /// The node.
        uid: u16,
        /// The result it reports.
        success: bool,
    },
    /// Shows the log at this time (seconds since its start).
    LogCursor(f64),
    /// Moves the log's cursor to the next (`true`) or previous filtered transition.
    LogStep(bool),
    /// Shows session `i` of the log (a `.db3` holds several).
    LogSession(usize),
    /// Filters the log's transitions and statistics by node path and time range.
    LogFilter {
        /// A part of the node's path (empty: every node).
        node: String,
        /// From this time on.
        from: Option<f64>,
        /// Up to this time.
        to: Option<f64>,
    },
    /// Writes the environment into its scene folder's environment file (atomically), or into
    /// `environment.json` of the folder given for a scene that has none (a built-in one).
    SaveEnvironment(Option<PathBuf>),
    /// Saves the tree's MDSL text to a file (atomically).
    SaveTree(PathBuf),
    /// The tree's text was saved elsewhere (a browser download) under this name.
    MarkSaved {
        /// The file name it was saved as.
        name: String,
        /// The text that was saved (only a save of the current text marks it saved).
        text: String,
    },
    /// Applies a demo link's query string.
    ApplyLink(String),
    // --- the tree
    /// The MDSL text as typed: it replaces the tree when it parses; otherwise the error is shown and the
    /// tree keeps its last good version.
    SetTreeText(String),
    /// An edit of the tree through the graph or the inspector.
    EditTree(TreeEdit),
    /// Undoes the last tree change.
    Undo,
    /// Redoes the last undone change.
    Redo,
    /// Marks in the graph what changed since tree version `i` (0-based).
    CompareWithVersion(usize),
    // --- the scene
    /// A scene-form edit: the new environment and what changed.
    SetEnvironment {
        /// The edited environment.
        environment: Box<Environment>,
        /// What changed, for the status line.
        change: String,
    },
    /// Applies the raw environment JSON; one that does not parse or validate is refused with the reason.
    ApplySceneJson(String),
    // --- the run
    /// Starts (from the start again when the run has ended) or pauses playback.
    SetPlaying(bool),
    /// Runs one tick and pauses.
    StepTick,
    /// Runs until the robot's low-level step changes, and pauses.
    StepLowLevel,
    /// Runs up to `n` ticks now (stopping when the run ends or waits) and pauses.
    StepTicks(u32),
    /// Starts the run over.
    ResetRun,
    /// Shows frame `i` of the run (scrubbing); pauses.
    ShowFrame(usize),
    /// Playback speed, simulated seconds per second (0.25 to 64).
    SetSpeed(f32),
    /// The run's seed (the run starts over).
    SetSeed(u64),
    /// Who answers visual checks (the run starts over).
    SetPerception(PerceptionKind),
    /// Sets or clears a breakpoint: the run pauses when the node starts.
    ToggleBreakpoint(NodeId),
    /// A person's answer to the visual check they are asked ("ask me").
    AnswerPerson(bool),
    /// Tries the visual check that could not be evaluated again.
    RetryVisualCheck,
    // --- the conversation
    /// Sends a message to the planner: the first with the pre-prompt, later ones as feedback on the tree.
    SendChat(String),
    /// Cancels the call in flight.
    CancelChat,
    /// Forgets the conversation (the tree stays).
    NewConversation,
    /// Restores tree version `i` (0-based) as an undoable edit.
    RestoreVersion(usize),
    /// Runs tree version `i` (0-based): restores it when the tree shown is another, then starts the run
    /// from the beginning (the chat's "Run this version" after its confirm step).
    RunVersion(usize),
    /// Loads the tree of chat line `i` (a reply with verifier errors) as a version marked unverified.
    LoadUnverified(usize),
    /// The model settings (everything but the key).
    SetModelSettings(Box<ModelSettings>),
    /// The API key typed in the settings (memory only, never saved).
    SetApiKey(String),
    /// Points the chat at an OpenAI-compatible server; an empty key leaves the key as it is.
    SetModel {
        /// Base URL.
        base_url: String,
        /// Model name.
        model: String,
        /// API key (memory only).
        api_key: String,
    },
    /// The chat answers from the scene's built-in recording; its instruction goes into the message box.
    UseBuiltinReplay,
    /// Starts or stops recording the model exchanges (never the key).
    SetRecording(bool),
    /// Saves the exchanges recorded so far.
    SaveRecording(PathBuf),
    /// A prompt folder to read (empty: the defaults); the conversation keeps its history.
    SetPromptsDir(String),
    /// Prompt files opened in the page (file name -> text), or none to go back to the folder setting.
    SetPromptFiles(Option<std::collections::BTreeMap<String, String>>),
    /// Re-reads the prompts (after their files changed) and says where each part comes from.
    ReloadPrompts,
    /// A line for the status bar.
    SetStatus(String),
    /// A problem of a panel's own (push to talk, reading aloud, a dialog) to show in the chat.
    ChatError(String),
}

impl AppCore {
    /// Applies one command, then rebuilds what depends on what it changed ([`AppCore::sync`]). The error
    /// says why a command could not be carried out (the status line says it too); the state is then as
    /// it was.
    pub fn apply(&mut self, cmd: Command) -> Result<(), String> {
        let history = !matches!(cmd, Command::Undo | Command::Redo);
        let (doc_before, rev_before) = (self.doc_generation(), self.doc.revision);
        let r = self.apply_inner(cmd);
        if history && self.doc_generation() == doc_before && self.doc.revision != rev_before {
            // A tree change: one step of the tree's history in the common order.
            self.undo_kinds.push(super::UndoKind::Tree);
            self.redo_kinds.clear();
        }
        self.sync();
        r
    }

    fn apply_inner(&mut self, cmd: Command) -> Result<(), String> {
        // Every command acts on derived state that is up to date (a run of the current tree).
        self.sync();
        match cmd {
            Command::OpenDemo => self.guarded(Pending::Demo),
            Command::OpenPath(p) => self.guarded(Pending::Open(p)),
            Command::NewScene { dir, actions } => self.guarded(Pending::NewScene { dir, actions }),
            Command::ConfirmDiscard(yes) => {
                if let Some(w) = self.pending_discard.take() {
                    if yes {
                        self.perform(w);
                    }
                }
            }
            Command::OpenBuiltinScene(name) => self.open_builtin_scene(&name)?,
            Command::OpenSceneTree(name) => self.open_scene_tree(&name)?,
            Command::OpenTreeText { name, text } => self.open_tree_text(&name, &text)?,
            Command::OpenFiles(files) => {
                self.open_files(files)?;
            }
            Command::OpenLog { name, bytes } => match super::LogView::open(&name, &bytes) {
                Ok(v) => {
                    self.status = format!(
                        "Opened the log {name}: {} node(s), {} transition(s){}",
                        v.log().nodes.len(),
                        v.log().transitions.len(),
                        if v.log().truncated.is_some() {
                            " (its last record is cut; the whole records before it are shown)"
                        } else {
                            ""
                        }
                    );
                    self.log_view = Some(v);
                }
                Err(e) => return self.fail(e),
            },
            Command::CloseLog => {
                self.log_view = None;
                #[cfg(not(target_arch = "wasm32"))]
                if let Some(mut l) = self.live.take() {
                    l.stop();
                }
            }
            #[cfg(not(target_arch = "wasm32"))]
            Command::ConnectBtcpp(addr) => {
                if let Some(mut l) = self.live.take() {
                    l.stop();
                }
                let l = match super::Live::connect(&addr) {
                    Ok(l) => l,
                    Err(e) => return self.fail(format!("Cannot watch {addr}: {e}")),
                };
                self.status = format!("Watching the BehaviorTree.CPP tree at {}…", l.address);
                self.log_view = None;
                self.live = Some(l);
            }
            #[cfg(target_arch = "wasm32")]
            Command::ConnectBtcpp(_) => {
                return self.fail(
                    "watching a BehaviorTree.CPP tree needs the desktop app (ZeroMQ is not available in a browser)"
                        .into(),
                )
            }
            #[cfg(not(target_arch = "wasm32"))]
            Command::BtcppBreakpoint(uid) => match &mut self.live {
                Some(l) => l.toggle_breakpoint(uid),
                None => return self.fail("no BehaviorTree.CPP tree is watched".into()),
            },
            #[cfg(not(target_arch = "wasm32"))]
            Command::BtcppRelease { uid, success } => match &mut self.live {
                Some(l) => l.release(uid, success),
                None => return self.fail("no BehaviorTree.CPP tree is watched".into()),
            },
            #[cfg(target_arch = "wasm32")]
            Command::BtcppBreakpoint(_) | Command::BtcppRelease { .. } => {
                return self.fail("no BehaviorTree.CPP tree is watched".into())
            }
            Command::LogCursor(t) => {
                if let Some(v) = &mut self.log_view {
                    v.cursor = t.clamp(0.0, v.log().end());
                }
            }
            Command::LogStep(forward) => {
                if let Some(v) = &mut self.log_view {
                    v.step(forward);
                }
            }
            Command::LogSession(i) => {
                if let Some(v) = &mut self.log_view {
                    if i < v.sessions.len() {
                        v.session = i;
                        v.cursor = 0.0;
                    }
                }
            }
            Command::LogFilter { node, from, to } => {
                if let Some(v) = &mut self.log_view {
                    v.node_filter = node;
                    v.from = from;
                    v.to = to;
                }
            }
            #[cfg(not(target_arch = "wasm32"))]
            Command::SaveTree(p) => self.save_tree_to(p)?,
            #[cfg(not(target_arch = "wasm32"))]
            Command::SaveEnvironment(dir) => self.save_environment(dir)?,
            #[cfg(target_arch = "wasm32")]
            Command::SaveEnvironment(_) => {
                return self.fail(
                    "the browser saves the environment by download (File > Save environment.json)"
                        .into(),
                )
            }
            #[cfg(target_arch = "wasm32")]
            Command::SaveTree(p) => {
                return self.fail(format!(
                    "{}: the browser saves by download (File > Save tree)",
                    p.display()
                ))
            }
            Command::MarkSaved { name, text } => {
                if text == self.doc.text {
                    self.doc.mark_saved();
                    self.doc.tree_path = Some(PathBuf::from(&name));
                }
                self.status = format!("Offered {name} as a download.");
            }
            Command::ApplyLink(q) => {
                self.link_problems = self.apply_query(&q);
                if !self.link_problems.is_empty() {
                    return Err(self.link_problems.join("; "));
                }
            }
            Command::SetTreeText(text) => {
                if text != self.doc.text {
                    self.doc.text = text;
                    self.doc.text_changed();
                }
            }
            Command::EditTree(edit) => self.edit_tree(edit)?,
            Command::Undo => self.undo(),
            Command::Redo => self.redo(),
            Command::CompareWithVersion(i) => self.compare_with_version(i),
            Command::SetEnvironment {
                environment,
                change,
            } => self.set_environment_checked(*environment, &change)?,
            Command::ApplySceneJson(text) => self.apply_scene_json(&text)?,
            Command::SetPlaying(on) => self.set_playing(on),
            Command::StepTick => {
                if let Some(r) = &mut self.run {
                    r.playing = false;
                    r.step_tick();
                }
            }
            Command::StepLowLevel => {
                if let Some(r) = &mut self.run {
                    r.playing = false;
                    r.step_low_level(&self.breakpoints);
                }
            }
            Command::StepTicks(n) => {
                self.step_ticks(n);
            }
            Command::ResetRun => self.reset_run(),
            Command::ShowFrame(i) => {
                if let Some(r) = &mut self.run {
                    r.playing = false;
                    r.cursor = i.min(r.frames.len().saturating_sub(1));
                }
            }
            Command::SetSpeed(s) => self.set_speed(s),
            Command::SetSeed(s) => {
                self.settings.seed = s;
                self.run_rev += 1;
            }
            Command::SetPerception(p) => {
                let p = match p {
                    PerceptionKind::Misjudging(r) if r.is_nan() || r <= 0.0 => {
                        PerceptionKind::Truth
                    }
                    PerceptionKind::Misjudging(r) => PerceptionKind::Misjudging(r.min(1.0)),
                    p => p,
                };
                self.settings.perception = p;
                self.run_rev += 1;
            }
            Command::ToggleBreakpoint(n) => {
                if !self.breakpoints.remove(&n) {
                    self.breakpoints.insert(n);
                }
            }
            Command::AnswerPerson(yes) => {
                let run = self
                    .run
                    .as_mut()
                    .filter(|r| r.person.is_some())
                    .ok_or("no visual check is waiting for a person's answer")?;
                super::answer_person(run, yes);
            }
            Command::RetryVisualCheck => self.chat.visual_error = None,
            Command::SendChat(text) => self.send_chat(&text)?,
            Command::CancelChat => self.cancel_chat(),
            Command::NewConversation => self.new_conversation(),
            Command::RestoreVersion(i) => self.restore_version(i),
            Command::RunVersion(i) => {
                let text = self
                    .chat
                    .version_text(i)
                    .ok_or_else(|| format!("there is no tree version {}", i + 1))?;
                if text != self.doc.text {
                    self.restore_version(i);
                }
                self.sync();
                self.reset_run();
                self.set_playing(true);
                self.status = format!("Running tree version {}.", i + 1);
            }
            Command::LoadUnverified(i) => self.load_unverified(i),
            Command::SetModelSettings(s) => {
                let prompts_moved = s.prompts_dir != self.chat.settings.prompts_dir;
                if s.provider != self.chat.settings.provider {
                    self.chat.forget_replay();
                }
                self.chat.settings = *s;
                if let Some(r) = &mut self.run {
                    r.limits.max_model_calls = self.chat.settings.max_model_calls;
                }
                if prompts_moved {
                    self.prompts_changed();
                }
            }
            Command::SetApiKey(k) => self.chat.api_key = k,
            Command::SetModel {
                base_url,
                model,
                api_key,
            } => self.set_model(&base_url, &model, &api_key),
            Command::UseBuiltinReplay => self.use_builtin_replay()?,
            Command::SetRecording(on) => self.chat.set_recording(on),
            #[cfg(target_arch = "wasm32")]
            Command::SaveRecording(path) => {
                return self.fail(format!(
                    "{}: the browser saves the recording by download (File menu)",
                    path.display()
                ))
            }
            #[cfg(not(target_arch = "wasm32"))]
            Command::SaveRecording(path) => {
                let rec = self
                    .chat
                    .recording()
                    .ok_or("nothing is being recorded (turn recording on in the settings)")?;
                let line = match rec.save(&path) {
                    Ok(()) => super::ChatEntry::Info(format!(
                        "Saved {} exchange(s) to {}; replay them with Settings > Replay a recording.",
                        rec.exchanges.len(),
                        path.display()
                    )),
                    Err(e) => super::ChatEntry::Error(format!("{}: {e}", path.display())),
                };
                self.chat.entries.push(line);
            }
            Command::SetPromptsDir(d) => {
                self.chat.settings.prompts_dir = d;
                self.chat.prompt_files = None;
                self.prompts_changed();
            }
            Command::SetPromptFiles(f) => {
                self.chat.prompt_files = f;
                self.prompts_changed();
            }
            Command::ReloadPrompts => self.prompts_changed(),
            Command::SetStatus(s) => self.status = s,
            Command::ChatError(e) => self.chat.entries.push(super::ChatEntry::Error(e)),
        }
        Ok(())
    }

    /// Says `e` in the status line and returns it as the command's error.
    fn fail(&mut self, e: String) -> Result<(), String> {
        self.status = e.clone();
        Err(e)
    }

    fn edit_tree(&mut self, edit: TreeEdit) -> Result<(), String> {
        let before = self.doc.tree().clone();
        let ed = &mut self.doc.editor;
        let r = match edit {
            TreeEdit::Insert {
                parent,
                index,
                kind,
            } => ed.insert(parent, index, kind).map(|_| ()),
            TreeEdit::Delete(n) => ed.delete(n),
            TreeEdit::Move {
                node,
                parent,
                index,
            } => ed.move_node(node, parent, index),
            TreeEdit::Wrap { node, kind } => ed.wrap(node, kind).map(|_| ()),
            TreeEdit::Unwrap(n) => ed.unwrap(n).map(|_| ()),
            TreeEdit::ChangeKind { node, kind } => ed.change_kind(node, kind),
            TreeEdit::EditCall { node, name, args } => ed.edit_call(node, &name, args),
        };
        match r {
            Ok(()) => {
                if self.doc.tree() != &before {
                    self.doc.previous = Some(before);
                    self.doc.tree_changed();
                }
                Ok(())
            }
            Err(e) => self.fail(format!("Edit refused: {e}")),
        }
    }

    /// Applies the raw environment JSON: a file that does not parse, or whose validation has errors, is
    /// refused with the reason and the old environment stays.
    fn apply_scene_json(&mut self, text: &str) -> Result<(), String> {
        let env = match Environment::from_json_str(text) {
            Ok(env) => env,
            Err(e) => return self.refuse_scene(format!("Not applied: {e}")),
        };
        let errors: Vec<String> = crate::scene::validate(&env)
            .into_iter()
            .filter(|f| f.severity == Severity::Error)
            .map(|f| format!("{}: {}", f.path, f.message))
            .collect();
        if !errors.is_empty() {
            return self.refuse_scene(format!("Not applied: {}", errors.join("; ")));
        }
        if let Err(e) =
            Setup::with_cafe_bot(env.clone(), self.doc.scene.actions.clone()).and_then(|s| {
                crate::sim::World::build(&s.env, s.robot.clone(), &s.skills)
                    .map(|_| ())
                    .map_err(|e| e.0)
            })
        {
            return self.refuse_scene(format!("Not applied: the simulator cannot build it: {e}"));
        }
        self.set_environment(env);
        self.status = "Scene updated; the world was rebuilt.".into();
        Ok(())
    }

    /// A structured scene edit (the Scene tab, the viewport's gizmo): refused with the reason, changing
    /// nothing, when it adds a validation error the scene did not have or the simulator cannot build the
    /// world it gives (while it could build the old one).
    fn set_environment_checked(&mut self, env: Environment, change: &str) -> Result<(), String> {
        let errors = |e: &Environment| -> Vec<String> {
            crate::scene::validate(e)
                .into_iter()
                .filter(|f| f.severity == Severity::Error)
                .map(|f| format!("{}: {}", f.path, f.message))
                .collect()
        };
        let before = errors(&self.doc.scene.environment);
        let new: Vec<String> = errors(&env)
            .into_iter()
            .filter(|e| !before.contains(e))
            .collect();
        if !new.is_empty() {
            let e = format!("Not applied ({change}): {}", new.join("; "));
            self.status = e.clone();
            return self.refuse_scene(e);
        }
        if self.setup.is_some() {
            if let Err(e) = Setup::with_cafe_bot(env.clone(), self.doc.scene.actions.clone())
                .and_then(|s| {
                    crate::sim::World::build(&s.env, s.robot.clone(), &s.skills)
                        .map(|_| ())
                        .map_err(|e| e.0)
                })
            {
                let e = format!("Not applied ({change}): the simulator cannot build it: {e}");
                self.status = e.clone();
                return self.refuse_scene(e);
            }
        }
        self.set_environment(env);
        self.status = format!("Scene: {change}; the world was rebuilt.");
        Ok(())
    }

    fn refuse_scene(&mut self, e: String) -> Result<(), String> {
        self.scene_json_error = Some(e.clone());
        Err(e)
    }
}
