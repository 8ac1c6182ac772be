//! The chat panel: the planning conversation with the model (streamed replies, parse and verify results,
//! versions to restore), the model settings window (the key lives in memory only), push to talk and
//! reading replies aloud. It draws the core's conversation ([`crate::appcore::ChatState`]) and sends
//! commands; the panel owns only what is being typed and the images' textures.

use crate::appcore::{AppCore, ChatEntry as Entry, Command, CoreEvent, ProviderKind};
use std::sync::Arc;

/// A prompt source picked in the settings window.
enum PromptPick {
    /// A folder (native).
    #[allow(dead_code)]
    Dir(String),
    /// Files opened in the page (browser): name -> text.
    #[allow(dead_code)]
    Files(std::collections::BTreeMap<String, String>),
}

/// The chat panel's own state.
#[derive(Default)]
pub struct ChatPanel {
    /// The message being typed.
    pub input: String,
    /// The settings window is open.
    pub show_settings: bool,
    /// The prompt folder field as typed (applied when it loses focus).
    prompts_dir: Option<String>,
    textures: Vec<Option<egui::TextureHandle>>,
    prompt_rx: Option<std::sync::mpsc::Receiver<PromptPick>>,
    #[cfg(not(target_arch = "wasm32"))]
    save_dialog: Option<std::sync::mpsc::Receiver<Option<std::path::PathBuf>>>,
    ptt: Option<crate::voice::PushToTalk>,
    speaker: Option<crate::voice::Speaker>,
    /// A version waiting for the "run this version?" confirmation.
    confirm_run: Option<usize>,
    /// Problems of the panel's own (voice, dialogs), sent to the chat as [`Command::ChatError`].
    notes: Vec<String>,
}

/// The provider voice uses: the chat's, built by the one factory.
fn voice_provider(core: &AppCore) -> Option<Arc<crate::model::Provider>> {
    let chat = core.chat();
    chat.settings
        .provider_spec()
        .build(&chat.api_key)
        .ok()
        .map(Arc::new)
}

fn wake(ctx: &egui::Context) -> crate::model::Wake {
    let ctx = ctx.clone();
    Arc::new(move || ctx.request_repaint())
}

impl ChatPanel {
    /// The confirm step before a version runs (the paper's interface has the person approve a tree before
    /// the robot executes it): what will run, its verifier findings and who answers visual checks.
    fn confirm_run_window(&mut self, ctx: &egui::Context, core: &AppCore, out: &mut Vec<Command>) {
        let Some(v) = self.confirm_run else {
            return;
        };
        let current = core
            .chat()
            .version_text(v)
            .is_some_and(|t| t == core.document().text);
        let findings = &core.document().findings;
        let errors = findings
            .iter()
            .filter(|f| f.severity == crate::verify::Severity::Error)
            .count();
        let perception = match core.run_settings().perception {
            crate::appcore::PerceptionKind::Truth => "the simulator's ground truth".to_string(),
            crate::appcore::PerceptionKind::Misjudging(r) => {
                format!(
                    "ground truth misjudging stained cups {:.0}% of the time",
                    r * 100.0
                )
            }
            crate::appcore::PerceptionKind::Vlm => {
                format!("the model ({})", core.chat().settings.describe())
            }
            crate::appcore::PerceptionKind::Ask => "you (ask me)".into(),
        };
        egui::Modal::new(egui::Id::new("confirm_run")).show(ctx, |ui| {
            ui.heading(format!("Run tree version {}?", v + 1));
            if !current {
                ui.label("It replaces the tree shown (undoable with Ctrl+Z).");
            } else if errors > 0 {
                ui.colored_label(
                    egui::Color32::from_rgb(0xe5, 0x48, 0x48),
                    format!("The verifier finds {errors} error(s) in it."),
                );
            } else {
                ui.label(format!(
                    "The verifier finds no errors ({} warning(s)).",
                    findings.len()
                ));
            }
            ui.label(format!("Visual checks are answered by {perception}."));
            ui.horizontal(|ui| {
                if ui.button("▶ Run").clicked() {
                    out.push(Command::RunVersion(v));
                    self.confirm_run = None;
                }
                if ui.button("Cancel").clicked() {
                    self.confirm_run = None;
                }
            });
        });
    }

    /// Takes in the panel's own work (voice, dialogs) and the core's events for it.
    pub fn poll(
        &mut self,
        ctx: &egui::Context,
        core: &AppCore,
        events: &[CoreEvent],
        out: &mut Vec<Command>,
    ) {
        for e in events {
            if let CoreEvent::ReadAloud(text) = e {
                self.read_aloud(ctx, core, text);
            }
        }
        self.poll_prompt_pick(out);
        out.extend(self.notes.drain(..).map(Command::ChatError));
        self.poll_voice(ctx);
        #[cfg(not(target_arch = "wasm32"))]
        self.poll_save_dialog(out);
    }

    /// Draws the chat panel; what the user does goes into `out`.
    pub fn show(&mut self, ui: &mut egui::Ui, core: &AppCore, out: &mut Vec<Command>) {
        let ctx = ui.ctx().clone();
        let chat = core.chat();
        ui.horizontal(|ui| {
            ui.heading("Chat with the planner");
            if ui.button("⚙ Settings").clicked() {
                self.show_settings = !self.show_settings;
            }
        });
        ui.label(egui::RichText::new(chat.settings.describe()).small().weak());
        self.versions_bar(ui, core, out);
        ui.separator();
        let input_height = 90.0;
        egui::ScrollArea::vertical()
            .id_salt("chat_log")
            .max_height((ui.available_height() - input_height).max(80.0))
            .stick_to_bottom(true)
            .show(ui, |ui| {
                for i in 0..chat.entries.len() {
                    self.entry_ui(ui, core, i, out);
                }
                if chat.busy() {
                    ui.add(egui::Spinner::new());
                    if !chat.streaming.is_empty() {
                        ui.label(egui::RichText::new(&chat.streaming).monospace().small());
                    }
                }
            });
        if !chat.status.is_empty() {
            ui.label(egui::RichText::new(&chat.status).weak());
        }
        if let Some(e) = &chat.visual_error {
            ui.colored_label(egui::Color32::from_rgb(0xe5, 0x48, 0x48), e);
            if ui.button("Retry the visual check").clicked() {
                out.push(Command::RetryVisualCheck);
            }
        }
        let edit = ui.add(
            egui::TextEdit::multiline(&mut self.input)
                .desired_rows(2)
                .desired_width(f32::INFINITY)
                .hint_text("Tell the robot what to do, e.g. \"throw away all cups on the table\" (Ctrl+Enter sends)"),
        );
        let send_key = edit.has_focus()
            && ui.input(|i| i.key_pressed(egui::Key::Enter) && i.modifiers.command);
        ui.horizontal(|ui| {
            let busy = chat.busy();
            if ui
                .add_enabled(
                    !busy && !self.input.trim().is_empty(),
                    egui::Button::new("Send"),
                )
                .clicked()
                || (send_key && !busy)
            {
                out.push(Command::SendChat(std::mem::take(&mut self.input)));
            }
            if busy && ui.button("Cancel").clicked() {
                out.push(Command::CancelChat);
            }
            self.mic_button(ui, core);
            if ui
                .add_enabled(!busy, egui::Button::new("New conversation"))
                .on_hover_text("Forget the conversation (the tree stays)")
                .clicked()
            {
                out.push(Command::NewConversation);
            }
        });
        if self.show_settings {
            self.settings_window(&ctx, core, out);
        }
        self.confirm_run_window(&ctx, core, out);
        out.extend(self.notes.drain(..).map(Command::ChatError));
    }

    fn versions_bar(&mut self, ui: &mut egui::Ui, core: &AppCore, out: &mut Vec<Command>) {
        let marks = core.versions_unverified();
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
                    out.push(Command::RestoreVersion(i));
                }
            }
            let count = core.versions_unverified().len();
            ui.menu_button("Compare…", |ui| {
                for i in 0..count {
                    let label = format!("with v{}", i + 1);
                    if ui
                        .button(label)
                        .on_hover_text("Outline in red what the current tree changed since this version")
                        .clicked()
                    {
                        out.push(Command::CompareWithVersion(i));
                        ui.close();
                    }
                }
            });
        });
    }

    fn entry_ui(&mut self, ui: &mut egui::Ui, core: &AppCore, i: usize, out: &mut Vec<Command>) {
        let red = egui::Color32::from_rgb(0xe5, 0x48, 0x48);
        match core.chat().entries[i].clone() {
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
                ui.colored_label(
                    egui::Color32::from_rgb(0x3c, 0xa0, 0x50),
                    format!("✔ Tree version {} verified and loaded.", version + 1),
                );
                ui.horizontal_wrapped(|ui| {
                    if ui.small_button("Restore").clicked() {
                        out.push(Command::RestoreVersion(version));
                    }
                    if ui
                        .small_button("▶ Run this version…")
                        .on_hover_text("Load this version (if it is not the tree shown) and run it, after you confirm")
                        .clicked()
                    {
                        self.confirm_run = Some(version);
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
                            out.push(Command::LoadUnverified(i));
                        }
                    }
                    Some(v) => {
                        if ui.small_button("Restore").clicked() {
                            out.push(Command::RestoreVersion(v));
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
                        if let Some(tex) = self.texture(ui.ctx(), core, k) {
                            ui.image((tex.id(), egui::vec2(192.0, 144.0)));
                        }
                    }
                    ui.label(egui::RichText::new(format!("Answer: {answer}, {reason}")).strong());
                });
            }
        }
    }

    fn texture(
        &mut self,
        ctx: &egui::Context,
        core: &AppCore,
        k: usize,
    ) -> Option<egui::TextureHandle> {
        if self.textures.len() <= k {
            self.textures.resize(k + 1, None);
        }
        if self.textures[k].is_none() {
            let png = core.chat().images.get(k)?;
            let (w, h, rgba) = decode_png(png)?;
            let img = egui::ColorImage::from_rgba_unmultiplied([w, h], &rgba);
            self.textures[k] =
                Some(ctx.load_texture(format!("visual-{k}"), img, egui::TextureOptions::LINEAR));
        }
        self.textures[k].clone()
    }

    fn settings_window(&mut self, ctx: &egui::Context, core: &AppCore, out: &mut Vec<Command>) {
        let mut open = true;
        let before = core.chat().settings.clone();
        let mut settings = before.clone();
        let chat = core.chat();
        if self.prompts_dir.is_none() {
            self.prompts_dir = Some(before.prompts_dir.clone());
        }
        let mut api_key = chat.api_key.clone();
        let mut recording = chat.recording();
        let mut record_on = recording.is_some();
        egui::Window::new("Model settings")
            .open(&mut open)
            .resizable(false)
            .show(ctx, |ui| {
                let s = &mut settings;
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
                                egui::TextEdit::singleline(&mut api_key)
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
                        let dir = self.prompts_dir.get_or_insert_with(String::new);
                        let edit = ui.add(
                            egui::TextEdit::singleline(dir)
                                .hint_text("folder; empty: ./prompts or built in"),
                        );
                        if edit.lost_focus() && *dir != chat.prompts_applied {
                            out.push(Command::SetPromptsDir(dir.clone()));
                        }
                        if ui
                            .add_enabled(self.prompt_rx.is_none(), egui::Button::new("Choose…"))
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
                            self.prompt_rx = Some(rx);
                        }
                    }
                    #[cfg(target_arch = "wasm32")]
                    {
                        ui.label(match &chat.prompt_files {
                            Some(f) => format!("{} file(s) opened", f.len()),
                            None => "built in".to_string(),
                        });
                        if ui
                            .add_enabled(
                                self.prompt_rx.is_none(),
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
                            self.prompt_rx = Some(rx);
                        }
                    }
                    if chat.prompt_files.is_some() && ui.small_button("Use built in").clicked() {
                        out.push(Command::SetPromptFiles(None));
                    }
                });
                ui.separator();
                if ui
                    .checkbox(&mut record_on, "Record requests and replies (never the key) for replay")
                    .changed()
                {
                    out.push(Command::SetRecording(record_on));
                    if !record_on {
                        recording = None;
                    }
                }
                if let Some(rec) = &recording {
                    ui.horizontal(|ui| {
                        ui.label(format!("{} exchange(s) recorded", rec.exchanges.len()));
                        #[cfg(not(target_arch = "wasm32"))]
                        if ui
                            .add_enabled(
                                self.save_dialog.is_none() && !rec.exchanges.is_empty(),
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
                            self.save_dialog = Some(rx);
                        }
                    });
                }
            });
        if !open {
            self.show_settings = false;
        }
        // The prompt folder is applied on its own (when its field loses focus), not with every key.
        settings.prompts_dir = before.prompts_dir.clone();
        if settings != before {
            out.push(Command::SetModelSettings(Box::new(settings)));
        }
        if api_key != chat.api_key {
            out.push(Command::SetApiKey(api_key));
        }
    }

    /// The push-to-talk button: click to start recording, click again to stop; the transcript lands in
    /// the input box.
    fn mic_button(&mut self, ui: &mut egui::Ui, core: &AppCore) {
        let recording = self.ptt.as_ref().is_some_and(|p| p.is_recording());
        let label = if recording { "⏹ Stop" } else { "🎤 Talk" };
        let tip = self
            .ptt
            .as_ref()
            .map(|p| p.status_text())
            .filter(|t| !t.is_empty())
            .unwrap_or_else(|| {
                "Push to talk: record an instruction, the model writes it down".into()
            });
        if ui.button(label).on_hover_text(tip).clicked() {
            let provider = voice_provider(core);
            let ctx = ui.ctx().clone();
            let ptt = self
                .ptt
                .get_or_insert_with(|| crate::voice::PushToTalk::with_default_input(None));
            ptt.set_provider(provider);
            ptt.set_wake(Some(wake(&ctx)));
            if !ptt.is_recording() {
                if let Some(why) = ptt.unavailable() {
                    self.notes
                        .push(format!("Push to talk is unavailable: {why}"));
                    return;
                }
            }
            ptt.toggle();
        }
        if let Some(p) = &self.ptt {
            let t = p.status_text();
            if !t.is_empty() && p.is_busy() {
                ui.label(egui::RichText::new(t).small().weak());
            }
        }
    }

    /// Reads the prose of a reply aloud (the text before its first code block).
    fn read_aloud(&mut self, ctx: &egui::Context, core: &AppCore, reply: &str) {
        let prose = reply.split("```").next().unwrap_or("").trim();
        if prose.is_empty() {
            return;
        }
        let provider = voice_provider(core);
        let sp = self
            .speaker
            .get_or_insert_with(|| crate::voice::Speaker::with_default_output(None));
        sp.set_provider(provider);
        sp.set_wake(Some(wake(ctx)));
        sp.set_enabled(true);
        if let Some(why) = sp.unavailable() {
            self.notes
                .push(format!("Cannot read the reply aloud: {why}"));
            return;
        }
        sp.speak(prose);
    }

    fn poll_voice(&mut self, ctx: &egui::Context) {
        if let Some(ptt) = &mut self.ptt {
            if let Some(text) = ptt.poll() {
                if !self.input.trim().is_empty() {
                    self.input.push(' ');
                }
                self.input.push_str(text.trim());
            }
            if ptt.is_busy() {
                ctx.request_repaint_after(std::time::Duration::from_millis(100));
            }
        }
        if let Some(sp) = &mut self.speaker {
            sp.poll();
        }
    }

    #[cfg(not(target_arch = "wasm32"))]
    fn poll_save_dialog(&mut self, out: &mut Vec<Command>) {
        let Some(rx) = &self.save_dialog else {
            return;
        };
        match rx.try_recv() {
            Ok(picked) => {
                self.save_dialog = None;
                if let Some(path) = picked {
                    out.push(Command::SaveRecording(path));
                }
            }
            Err(std::sync::mpsc::TryRecvError::Empty) => {}
            Err(std::sync::mpsc::TryRecvError::Disconnected) => {
                self.save_dialog = None;
                self.notes.push("the file dialog could not be shown".into());
            }
        }
    }

    fn poll_prompt_pick(&mut self, out: &mut Vec<Command>) {
        let Some(rx) = &self.prompt_rx else {
            return;
        };
        match rx.try_recv() {
            Ok(PromptPick::Dir(d)) => {
                self.prompt_rx = None;
                self.prompts_dir = Some(d.clone());
                out.push(Command::SetPromptsDir(d));
            }
            Ok(PromptPick::Files(f)) => {
                self.prompt_rx = None;
                out.push(Command::SetPromptFiles(Some(f)));
            }
            Err(std::sync::mpsc::TryRecvError::Empty) => {}
            Err(std::sync::mpsc::TryRecvError::Disconnected) => self.prompt_rx = None,
        }
    }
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
