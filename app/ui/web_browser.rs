//! The browser-only side of the app (wasm32): files opened and saved through the browser (rfd's
//! `AsyncFileDialog`, dropped files), recordings opened for the chat's replay provider, and the API key in
//! the tab's `sessionStorage` (never in a saved file; gone when the tab closes).

use super::web::{builtin_dir, builtin_recording, builtin_scene_at, BUILTIN_SCENES};
use super::{BtApp, Document, Pending, ProviderKind};
use std::cell::RefCell;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::mpsc;

/// Where the API key typed in the model settings is kept for the tab's lifetime.
const KEY_STORAGE: &str = "bt-builder.api-key";

thread_local! {
    /// Recordings opened in this page, by file name (the replay provider reads them from here).
    static RECORDINGS: RefCell<HashMap<String, String>> = RefCell::new(HashMap::new());
}

/// The text of a recording for the replay provider: a built-in one, or one opened in this page.
pub fn recording_text(file: &str) -> Option<String> {
    if let Some(t) = builtin_recording(file) {
        return Some(t.to_string());
    }
    RECORDINGS.with(|r| r.borrow().get(file.trim()).cloned())
}

/// What a file dialog running on the browser's event loop came back with.
enum FileEvent {
    /// Files picked or dropped: name and bytes.
    Opened(Vec<(String, Vec<u8>)>),
    /// A download was offered; for the tree, the text that was saved.
    Saved {
        name: String,
        tree_text: Option<String>,
    },
}

/// The browser side's state in the app.
pub struct WebState {
    tx: mpsc::Sender<FileEvent>,
    rx: mpsc::Receiver<FileEvent>,
    key_loaded: bool,
    stored_key: String,
}

impl Default for WebState {
    fn default() -> Self {
        let (tx, rx) = mpsc::channel();
        WebState {
            tx,
            rx,
            key_loaded: false,
            stored_key: String::new(),
        }
    }
}

fn session_storage() -> Option<web_sys::Storage> {
    web_sys::window()?.session_storage().ok()?
}

impl BtApp {
    /// Once per frame: picks up finished file dialogs, and keeps the API key in `sessionStorage`.
    pub(super) fn web_frame(&mut self) {
        if !self.web.key_loaded {
            self.web.key_loaded = true;
            if let Some(k) = session_storage().and_then(|s| s.get_item(KEY_STORAGE).ok().flatten())
            {
                if self.chat.api_key.is_empty() {
                    self.chat.api_key = k.clone();
                }
                self.web.stored_key = k;
            }
        }
        if self.chat.api_key != self.web.stored_key {
            if let Some(s) = session_storage() {
                let _ = if self.chat.api_key.is_empty() {
                    s.remove_item(KEY_STORAGE)
                } else {
                    s.set_item(KEY_STORAGE, &self.chat.api_key)
                };
            }
            self.web.stored_key = self.chat.api_key.clone();
        }
        while let Ok(e) = self.web.rx.try_recv() {
            match e {
                FileEvent::Opened(files) => {
                    // The outcome is in the status line either way.
                    let _ = self.open_web_files(files);
                }
                FileEvent::Saved { name, tree_text } => {
                    if tree_text.as_deref() == Some(self.doc.text.as_str()) {
                        self.doc.mark_saved();
                        self.doc.tree_path = Some(PathBuf::from(&name));
                    }
                    self.status = format!("Offered {name} as a download.");
                }
            }
        }
    }

    /// The File menu's browser entries.
    pub(super) fn web_file_menu(&mut self, ui: &mut egui::Ui) {
        if ui
            .button("Open files…")
            .on_hover_text(
                "A tree (.mdsl, .json, .xml), a scene folder's files (environment.json and actions.json5, \
                 or the paper's environment_data_*.json and node_definitions_*.json5, with trees) or a \
                 model recording (.json) for the chat's replay provider. Files can also be dropped on the page.",
            )
            .clicked()
        {
            ui.close();
            let tx = self.web.tx.clone();
            let ctx = ui.ctx().clone();
            wasm_bindgen_futures::spawn_local(async move {
                let picked = rfd::AsyncFileDialog::new()
                    .set_title("Open a tree, scene files or a recording")
                    .add_filter("trees, scenes, recordings", &["mdsl", "json", "json5", "xml"])
                    .pick_files()
                    .await;
                if let Some(handles) = picked {
                    let mut files = Vec::new();
                    for h in handles {
                        files.push((h.file_name(), h.read().await));
                    }
                    let _ = tx.send(FileEvent::Opened(files));
                    ctx.request_repaint();
                }
            });
        }
        if ui.button("Save tree (download)…").clicked() {
            ui.close();
            let name = self
                .doc
                .tree_path
                .as_ref()
                .and_then(|p| p.file_name())
                .map(|n| n.to_string_lossy().into_owned())
                .filter(|n| n.ends_with(".mdsl"))
                .unwrap_or_else(|| "tree.mdsl".into());
            let text = self.doc.text.clone();
            self.download(name, text.clone().into_bytes(), Some(text), ui.ctx());
        }
        if ui.button("Save environment.json (download)…").clicked() {
            ui.close();
            let json = self.doc.scene.environment.to_json_string();
            self.download("environment.json".into(), json.into_bytes(), None, ui.ctx());
        }
        let recording = self.chat.recording().filter(|r| !r.exchanges.is_empty());
        if ui
            .add_enabled(
                recording.is_some(),
                egui::Button::new("Save chat recording (download)…"),
            )
            .on_hover_text("Turn on recording in the chat's model settings first")
            .clicked()
        {
            ui.close();
            if let Some(r) = recording {
                let json = r.to_json_string();
                self.download("recording.json".into(), json.into_bytes(), None, ui.ctx());
            }
        }
        ui.menu_button("Built-in scenes", |ui| {
            for b in BUILTIN_SCENES {
                if ui.button(b.name).clicked() {
                    ui.close();
                    self.guarded(Pending::Open(builtin_dir(b.name)));
                }
            }
        });
        if ui
            .button("Offline chat demo (replay)")
            .on_hover_text(
                "The chat answers from the built-in recording; its instruction is typed in",
            )
            .clicked()
        {
            ui.close();
            if let Err(e) = self.use_builtin_replay() {
                self.status = e;
            }
        }
    }

    /// Offers `bytes` as a download named `name` (rfd's save dialog: the browser saves it).
    fn download(
        &mut self,
        name: String,
        bytes: Vec<u8>,
        tree_text: Option<String>,
        ctx: &egui::Context,
    ) {
        let tx = self.web.tx.clone();
        let ctx = ctx.clone();
        wasm_bindgen_futures::spawn_local(async move {
            let handle = rfd::AsyncFileDialog::new()
                .set_file_name(&name)
                .save_file()
                .await;
            if let Some(h) = handle {
                if h.write(&bytes).await.is_ok() {
                    let _ = tx.send(FileEvent::Saved { name, tree_text });
                    ctx.request_repaint();
                }
            }
        });
    }

    /// Files dropped on the page: read on the browser's event loop, opened on a later frame.
    pub(super) fn open_dropped(
        &mut self,
        dropped: Vec<egui::DroppedFileHandle>,
        ctx: &egui::Context,
    ) {
        if dropped.is_empty() {
            return;
        }
        let tx = self.web.tx.clone();
        let ctx = ctx.clone();
        wasm_bindgen_futures::spawn_local(async move {
            let mut files = Vec::new();
            for f in dropped {
                let name = f
                    .path()
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default();
                if let Ok(bytes) = f.bytes_async().await {
                    files.push((name, bytes));
                }
            }
            let _ = tx.send(FileEvent::Opened(files));
            ctx.request_repaint();
        });
    }

    /// Opens files that came from the browser: a recording goes to the chat's replay provider, scene
    /// files make a new scene (missing parts are kept from the current one), a tree replaces the tree.
    ///
    /// A folder's files opened together are a scene as on the desktop: the environment is
    /// `environment.json`, else the one JSON file that reads as an environment (the paper's
    /// `environment_data_sample.json`), the definitions `actions.json5`, else the one JSON5 file; two
    /// candidates leave everything as it was and say which files could not be told apart.
    ///
    /// The file dialog, dropped files and the JavaScript handle's `openFiles` all come here. Returns the
    /// status line (what was opened, with the scene's finding count and notes), or the reason nothing
    /// was opened (ambiguous files, a file that does not parse, no file to open); the status line says
    /// the same either way.
    pub fn open_web_files(&mut self, files: Vec<(String, Vec<u8>)>) -> Result<String, String> {
        use crate::scene::{pick_scene_file, SceneFileKind};
        let mut environments: Vec<(String, String)> = Vec::new();
        let mut definitions: Vec<(String, String)> = Vec::new();
        let mut trees: Vec<(String, String)> = Vec::new();
        let mut notes = Vec::new();
        // Something was opened (a scene, a tree or a recording); something could not be (the reason
        // is in `notes`).
        let mut opened = false;
        let mut failed = false;
        for (name, bytes) in files {
            let text = match String::from_utf8(bytes) {
                Ok(t) => t,
                Err(_) => {
                    notes.push(format!("{name}: not a text file"));
                    continue;
                }
            };
            let lower = name.to_ascii_lowercase();
            if lower.ends_with(".json5") {
                definitions.push((name, text));
            } else if lower.ends_with(".json") {
                let value: Option<serde_json::Value> = serde_json::from_str(&text).ok();
                if value.as_ref().is_some_and(|v| v.get("exchanges").is_some()) {
                    match crate::model::Recording::from_json_str(&text) {
                        Ok(_) => {
                            RECORDINGS.with(|r| r.borrow_mut().insert(name.clone(), text));
                            self.chat.settings.provider = ProviderKind::Replay(name.clone());
                            notes.push(format!("the chat now replays {name}"));
                            opened = true;
                        }
                        Err(e) => {
                            notes.push(format!("{name}: {e}"));
                            failed = true;
                        }
                    }
                } else if lower == crate::scene::EXPERIMENT_FILE {
                    notes.push(format!(
                        "{name}: the experiment's criteria are used by `run` only"
                    ));
                } else if name == crate::scene::ENVIRONMENT_FILE
                    || crate::scene::looks_like_environment(&text)
                {
                    environments.push((name, text));
                } else {
                    trees.push((name, text));
                }
            } else {
                trees.push((name, text));
            }
        }
        let mut pick = |found: &[(String, String)], kind: SceneFileKind| {
            let names: Vec<&str> = found.iter().map(|(n, _)| n.as_str()).collect();
            match pick_scene_file(&names, kind) {
                Ok(i) => Ok(i.map(|i| found[i].clone())),
                Err(candidates) => {
                    notes.push(format!(
                        "cannot tell which file holds the {}: {} all could; open only one (or name it {})",
                        kind.what(),
                        candidates.join(", "),
                        kind.preferred()
                    ));
                    Err(())
                }
            }
        };
        let environment = pick(&environments, SceneFileKind::Environment);
        let actions = pick(&definitions, SceneFileKind::Actions);
        match (environment, actions) {
            (Ok(environment), Ok(actions)) if environment.is_some() || actions.is_some() => {
                if self.open_uploaded_scene(environment, actions, &trees, &mut notes) {
                    opened = true;
                } else {
                    failed = true;
                }
            }
            (Ok(_), Ok(_)) => {
                if let Some((name, text)) = trees.first() {
                    match self.open_tree_text(name, text) {
                        Ok(()) => {
                            self.doc.mark_saved();
                            opened = true;
                        }
                        Err(e) => {
                            notes.push(e);
                            failed = true;
                        }
                    }
                }
            }
            _ => failed = true,
        }
        if !opened && !failed {
            notes.push("no file to open (a tree, scene files or a recording)".into());
        }
        if !notes.is_empty() {
            self.status = notes.join("; ");
        }
        if failed || !opened {
            Err(notes.join("; "))
        } else {
            Ok(self.status.clone())
        }
    }

    /// What the JavaScript handle's state adds about the open scene: its locations, objects, assets and
    /// node definitions, the simulated world's object instances, and the verifier's and the scene
    /// check's findings (`{locations, objects, assets, definitions, world_objects, tree_errors,
    /// tree_warnings, scene_errors}`), so a page can see which scene files were opened and whether the
    /// tree verifies on them; and the visual checks answered so far with their kept images
    /// (`visual_records: [{tick, question, by, reply, png_bytes, png_width, png_height}]`) and the image
    /// state of a question a person is being asked (`person_image`: `rendering`, `ready` or why not).
    pub fn scene_facts(&self) -> serde_json::Value {
        use crate::verify::Severity;
        let env = &self.doc.scene.environment;
        let tree = |error: bool| -> Vec<String> {
            self.doc
                .findings
                .iter()
                .filter(|f| (f.severity == Severity::Error) == error)
                .map(|f| f.to_string())
                .collect()
        };
        let scene_errors: Vec<String> = self
            .doc
            .scene_findings
            .iter()
            .filter(|f| f.severity == Severity::Error)
            .map(|f| format!("{}: {}", f.path, f.message))
            .collect();
        let world_objects: Vec<String> = self
            .run
            .as_ref()
            .map(|r| {
                r.run
                    .world()
                    .objects
                    .iter()
                    .map(|o| o.name.clone())
                    .collect()
            })
            .unwrap_or_default();
        // The person's question and its image: `rendering`, `ready` or why there is none.
        let person_image =
            self.run
                .as_ref()
                .and_then(|r| r.person.as_ref())
                .map(|a| match &a.picture {
                    None => "rendering".to_string(),
                    Some(Ok(_)) => "ready".to_string(),
                    Some(Err(e)) => e.clone(),
                });
        // Visual checks answered from outside (a model or a person), with the image each answer kept.
        let visual_records: Vec<serde_json::Value> = self
            .run
            .as_ref()
            .map(|r| {
                r.run
                    .visual_records()
                    .iter()
                    .map(|v| {
                        let png = v.evidence.as_ref().map(|e| e.image_png.as_slice());
                        let size = png
                            .filter(|p| p.len() >= 24 && &p[1..4] == b"PNG")
                            .map(|p| {
                                let be = |i: usize| {
                                    u32::from_be_bytes([p[i], p[i + 1], p[i + 2], p[i + 3]])
                                };
                                (be(16), be(20))
                            });
                        serde_json::json!({
                            "tick": v.tick,
                            "question": v.question,
                            "by": v.evidence.as_ref().map(|e| e.model.clone()),
                            "reply": v.evidence.as_ref().map(|e| e.reply.clone()),
                            "png_bytes": png.map(|p| p.len()).unwrap_or(0),
                            "png_width": size.map(|s| s.0),
                            "png_height": size.map(|s| s.1),
                        })
                    })
                    .collect()
            })
            .unwrap_or_default();
        serde_json::json!({
            "person_image": person_image,
            "visual_records": visual_records,
            "locations": env.location_names(),
            "objects": env.object_names(),
            "assets": env.asset_names(),
            "definitions": self.doc.scene.actions.names(),
            "world_objects": world_objects,
            "tree_errors": tree(true),
            "tree_warnings": tree(false),
            "scene_errors": scene_errors,
        })
    }

    /// Makes a scene of the opened files; false (and the reason in `notes`) when one does not parse.
    fn open_uploaded_scene(
        &mut self,
        environment: Option<(String, String)>,
        actions: Option<(String, String)>,
        trees: &[(String, String)],
        notes: &mut Vec<String>,
    ) -> bool {
        let env = match &environment {
            Some((name, text)) => match crate::scene::Environment::from_json_str(text) {
                Ok(e) => e,
                Err(e) => {
                    notes.push(format!("{name}: {e}"));
                    return false;
                }
            },
            None => self.doc.scene.environment.clone(),
        };
        let acts = match &actions {
            Some((name, text)) => match crate::actions::ActionSet::from_json5(text) {
                Ok(a) => a,
                Err(e) => {
                    notes.push(format!("{name}: {e}"));
                    return false;
                }
            },
            None => self.doc.scene.actions.clone(),
        };
        let scene = crate::scene::Scene {
            name: "opened".into(),
            environment: env,
            actions: acts,
            trees: trees
                .iter()
                .map(|(n, t)| crate::scene::TreeFile {
                    name: n.trim_end_matches(".mdsl").to_string(),
                    text: t.clone(),
                })
                .collect(),
        };
        let tree_text = if trees.is_empty() {
            Some(self.doc.text.clone())
        } else {
            None
        };
        self.doc = Document::new(scene, None, tree_text);
        self.doc.tree_path = trees.first().map(|(n, _)| PathBuf::from(n));
        self.scene_json = self.doc.scene.environment.to_json_string();
        self.scene_json_error = None;
        self.rebuild_world();
        notes.insert(
            0,
            format!(
                "Opened the scene files ({} finding(s))",
                self.doc.scene_findings.len()
            ),
        );
        true
    }

    /// Opens what a folder stands for in the browser: a built-in scene.
    pub(super) fn open_web_dir(&mut self, dir: &Path) {
        match builtin_scene_at(dir) {
            Some(b) => {
                if let Err(e) = self.open_builtin_scene(b.name) {
                    self.status = e;
                }
            }
            None => {
                self.status = format!(
                    "{}: in the browser, open scene files with File > Open files…",
                    dir.display()
                )
            }
        }
    }
}

/// The app's wgpu device, for rendering the head camera of VLM visual checks in the browser.
struct WebGpu {
    device: wgpu::Device,
    queue: wgpu::Queue,
    renderer: Option<(crate::render::Renderer, crate::render::RenderTarget)>,
}

thread_local! {
    static GPU: RefCell<Option<WebGpu>> = const { RefCell::new(None) };
}

impl BtApp {
    /// Gives the browser build's VLM visual checks the app's wgpu device and queue (the web entry passes
    /// eframe's); without it they report that the camera image cannot be rendered.
    pub fn use_web_gpu(device: wgpu::Device, queue: wgpu::Queue) {
        GPU.with(|g| {
            *g.borrow_mut() = Some(WebGpu {
                device,
                queue,
                renderer: None,
            })
        });
    }
}

/// Waits `ms` milliseconds on the browser's event loop.
async fn sleep_ms(ms: i32) {
    let promise = js_sys::Promise::new(&mut |resolve, _reject| {
        if let Some(w) = web_sys::window() {
            let _ = w.set_timeout_with_callback_and_timeout_and_arguments_0(&resolve, ms);
        }
    });
    let _ = wasm_bindgen_futures::JsFuture::from(promise).await;
}

/// Starts rendering the head camera at [`crate::vision::IMAGE_SIZE`] through the app's device; the
/// readback is taken later without blocking.
fn start_head_camera_render(
    pending: &crate::sim::PendingQuestion,
) -> Result<(crate::render::Readback, wgpu::Device), String> {
    use crate::render::{RenderTarget, Renderer};
    // As the native offscreen renderer: the shader encodes sRGB itself (PNG-ready bytes), 4x MSAA.
    const OFFSCREEN_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
    const OFFSCREEN_SAMPLES: u32 = 4;
    let size = crate::vision::IMAGE_SIZE;
    GPU.with(|g| {
        let mut g = g.borrow_mut();
        let gpu = g.as_mut().ok_or(
            "visual checks need the app's GPU device to render the camera image, and there is none",
        )?;
        let device = &gpu.device;
        let (renderer, target) = gpu.renderer.get_or_insert_with(|| {
            let r = Renderer::with_sample_count(device, OFFSCREEN_FORMAT, OFFSCREEN_SAMPLES);
            let t = RenderTarget::for_renderer(device, &r, size);
            (r, t)
        });
        target.ensure_size(device, size);
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("visual check camera"),
        });
        renderer.render_to(&mut encoder, target, &pending.scene, &pending.camera);
        let readback = crate::render::Readback::copy(device, &mut encoder, &target.color)
            .map_err(|e| format!("rendering the head camera: {e}"))?;
        gpu.queue.submit([encoder.finish()]);
        Ok((readback, device.clone()))
    })
}

/// A VLM visual check in the browser: renders the head camera through the app's device, reads the image
/// back without blocking (polled on later turns of the event loop), and asks the model.
/// Reads a head-camera render back without blocking: polls on later turns of the browser's event loop
/// for up to 20 s.
async fn read_back(
    mut readback: crate::render::Readback,
    device: &wgpu::Device,
) -> Result<Vec<u8>, String> {
    let mut waited = 0;
    loop {
        if let Some(r) = readback.try_take(device) {
            return r.map_err(|e| format!("reading the head camera image back: {e}"));
        }
        if waited > 20_000 {
            return Err("the head camera image did not come back from the GPU within 20 s".into());
        }
        sleep_ms(10).await;
        waited += 10;
    }
}

/// "Ask me" perception in the browser: renders the question's head camera through the app's device (as
/// a VLM check does), reads it back without blocking, and sends the picture (RGBA for the window, PNG
/// for the answer's evidence in the trace) on the returned channel; `wake` repaints once it is there.
/// `None` when the page gave the app no GPU device (the window then draws the view live, and the answer
/// carries no image).
pub(in crate::ui) fn person_picture(
    q: &crate::sim::PendingQuestion,
    wake: impl Fn() + Send + 'static,
) -> Option<mpsc::Receiver<Result<crate::ui::ask::Picture, String>>> {
    if !GPU.with(|g| g.borrow().is_some()) {
        return None;
    }
    let (tx, rx) = mpsc::channel();
    let started = start_head_camera_render(q);
    wasm_bindgen_futures::spawn_local(async move {
        let picture = async {
            let (readback, device) = started?;
            let rgba = read_back(readback, &device).await?;
            let (width, height) = crate::vision::IMAGE_SIZE;
            let png = crate::render::encode_png(width, height, &rgba).map_err(|e| e.to_string())?;
            Ok(crate::ui::ask::Picture {
                width,
                height,
                rgba,
                png,
            })
        }
        .await;
        let _ = tx.send(picture);
        wake();
    });
    Some(rx)
}

impl BtApp {
    /// Answers the visual check a person is being asked ("ask me" perception) as the window's Yes / No
    /// buttons do, with the head-camera image as evidence once it has been rendered; for the JavaScript
    /// handle. An error when no question is waiting for a person.
    pub fn answer_person(&mut self, yes: bool) -> Result<(), String> {
        let run = self
            .run
            .as_mut()
            .filter(|r| r.person.is_some())
            .ok_or("no visual check is waiting for a person's answer")?;
        crate::ui::ask::answer(run, yes);
        Ok(())
    }
}

pub(super) async fn visual_check(
    pending: crate::sim::PendingQuestion,
    provider: std::sync::Arc<crate::model::Provider>,
    prompts: crate::planner::PromptSet,
) -> Result<(crate::sim::Judgement, crate::sim::Evidence), String> {
    use crate::vision::{evidence, failure_message, judgement_of, request_for, IMAGE_SIZE};
    let (readback, device) = start_head_camera_render(&pending)?;
    let rgba = read_back(readback, &device).await?;
    let (w, h) = IMAGE_SIZE;
    let png = crate::render::encode_png(w, h, &rgba).map_err(|e| e.to_string())?;
    let req = request_for(&prompts, &pending, &png);
    let reply = provider
        .chat(&req, false, &mut |_| {})
        .await
        .map_err(|e| failure_message(&pending.question.text, &e))?;
    Ok((judgement_of(&reply.text), evidence(&req, png, &reply)))
}
