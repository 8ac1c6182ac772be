//! Planning in the conversation: the user's message (or the first-launch demo's recorded one) goes to the
//! provider with the pre-prompt, the reply streams in, and is parsed, compiled and verified into a tree
//! version, rejected with the reasons (sent back automatically when asked), or kept for "Load anyway".

use super::Entry;
use crate::appcore::AppCore;
use crate::model::CallEvent;
use crate::model::{spawn_with_wake, Provider, Recording};
use crate::planner::{Conversation, PromptSet, TurnOutcome};
use std::sync::Arc;

/// The shipped recording a first launch replays in the chat (the cafe demo; built into the app, see
/// `web::BUILTIN_RECORDINGS`).
pub const DEMO_RECORDING: &str = "scenes/cafe/replays/clear_cups.json";

/// The first words of a recording's note (up to its first colon or full stop), for the chat's label.
fn note_head(note: &str) -> &str {
    let end = note.find([':', '.']).unwrap_or(note.len());
    note[..end].trim()
}

/// The prompts the chat uses: files opened in the page, else the folder of the settings, else the
/// default folders or the built-in set; the scene folder's `prompts/` overrides on top.
pub(super) fn prompts_for(app: &AppCore) -> Result<PromptSet, String> {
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

/// The raw text of the scene's node-definition file for the paper's `NODE_DEFINITION_PLACEHOLDER`: the
/// scene folder's `actions.json5` while it still reads as the definitions in use (not edited since);
/// otherwise none, and the planner renders the text from the definitions.
fn actions_file_for(app: &AppCore) -> Option<String> {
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

impl AppCore {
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
    /// replays [`DEMO_RECORDING`] on the first frame (see [`AppCore::start_demo_replay`]).
    pub(crate) fn queue_first_launch_demo(&mut self) {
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
    pub(crate) fn start_demo_replay(&mut self) {
        self.chat.demo_pending = false;
        if self.chat.call.is_some() {
            return;
        }
        let Some(json) = crate::scene::builtin::builtin_recording(DEMO_RECORDING) else {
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
        let Some(instruction) = crate::scene::builtin::recorded_instruction(json) else {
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
        self.chat.call = Some(spawn_with_wake(provider, req, true, self.wake()));
        // A replay answers at once from its worker: waiting for it here (half a second at most) lets this
        // frame take the reply in, so `--screenshot`, which steps the run on its second frame, steps
        // version 1 and is not reset by a reply that comes later.
        #[cfg(not(target_arch = "wasm32"))]
        if let Some(call) = &mut self.chat.call {
            let until = std::time::Instant::now() + std::time::Duration::from_millis(500);
            while !call.is_finished() && std::time::Instant::now() < until {
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
        }
    }

    /// Sends the typed message: the first one with the pre-prompt, later ones as feedback on the tree.
    pub(crate) fn send_chat(&mut self, text: &str) -> Result<(), String> {
        let text = text.trim().to_string();
        if text.is_empty() {
            return Err("nothing to send".into());
        }
        if self.chat.call.is_some() {
            return Err("a reply is still coming: wait for it or cancel it".into());
        }
        let current = self.doc.text.clone();
        let req = match self
            .conversation()
            .and_then(|c| c.ask(&text, Some(&current)).map_err(|e| e.to_string()))
        {
            Ok(r) => r,
            Err(e) => {
                self.chat.entries.push(Entry::Error(e.clone()));
                return Err(e);
            }
        };
        let provider = match self.chat.provider() {
            Ok(p) => p,
            Err(e) => {
                self.chat.entries.push(Entry::Error(e.clone()));
                if let Some(c) = &mut self.chat.conversation {
                    c.cancel();
                }
                return Err(e);
            }
        };
        self.chat.entries.push(Entry::User(text));
        self.chat.streaming.clear();
        self.chat.status = format!("asking {} …", provider.describe());
        let stream = self.chat.settings.stream;
        self.chat.call = Some(spawn_with_wake(provider, req, stream, self.wake()));
        Ok(())
    }

    /// Cancels the call in flight.
    pub(crate) fn cancel_chat(&mut self) {
        if let Some(call) = &self.chat.call {
            call.cancel();
        }
    }

    pub(in crate::appcore) fn poll_plan_call(&mut self) {
        let Some(call) = &mut self.chat.call else {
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
            self.events
                .push(crate::appcore::CoreEvent::ReadAloud(reply.text.clone()));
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
                    // The recording's tree stands in for the built-in one: nothing the user changed.
                    self.doc.mark_saved();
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
                            self.chat.call = Some(spawn_with_wake(p, req, stream, self.wake()));
                        }
                        Err(e) => self.chat.entries.push(Entry::Error(e)),
                    }
                }
            }
        }
    }

    /// The prompt source changed: the conversation is rebuilt from its data with the new prompts (its
    /// history stays), and the chat says where each part now comes from, or why the prompts cannot be
    /// read.
    pub(crate) fn prompts_changed(&mut self) {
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
        self.events.push(crate::appcore::CoreEvent::TreeReplaced);
    }

    /// Marks in the graph what the current tree changed since tree version `i` (by tree matching), without
    /// loading that version: "compare with version N".
    pub(crate) fn compare_with_version(&mut self, i: usize) {
        let text = self.chat.version_text(i);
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
    pub(crate) fn load_unverified(&mut self, entry: usize) {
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
    pub(crate) fn restore_version(&mut self, i: usize) {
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

    /// Forgets the conversation (the tree stays).
    pub(crate) fn new_conversation(&mut self) {
        if let Some(c) = &mut self.chat.conversation {
            c.clear();
        }
        self.chat.restored = None;
        self.chat
            .entries
            .push(Entry::Info("New conversation.".into()));
    }
}
