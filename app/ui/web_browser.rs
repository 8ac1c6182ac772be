//! The browser-only side of the app (wasm32): files opened and saved through the browser (rfd's
//! `AsyncFileDialog`, dropped files), the API key in the tab's `sessionStorage` (never in a saved file;
//! gone when the tab closes), and the core's [`Backends`] on the page's GPU device (camera images for
//! "ask me" and VLM visual checks, read back without blocking). What was opened goes to the core as
//! commands ([`Command::OpenFiles`]).

use super::BtApp;
use crate::appcore::{AppCore, Backends, Command};
use crate::scene::builtin::{builtin_dir, BUILTIN_SCENES};
use std::cell::RefCell;
use std::sync::mpsc;

/// Where the API key typed in the model settings is kept for the tab's lifetime.
const KEY_STORAGE: &str = "bt-builder.api-key";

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

/// The core's backends in the browser: camera images and VLM checks through the page's GPU device.
pub(in crate::ui) fn backends() -> Backends {
    Backends {
        picture: person_picture,
        visual: start_visual,
    }
}

fn start_visual(
    pending: crate::sim::PendingQuestion,
    provider: std::sync::Arc<crate::model::Provider>,
    prompts: crate::planner::PromptSet,
    wake: crate::model::Wake,
) -> crate::appcore::chat::VisualJob {
    let (tx, rx) = std::sync::mpsc::channel();
    let question = pending.question.text.clone();
    wasm_bindgen_futures::spawn_local(async move {
        let result = visual_check(pending, provider, prompts).await;
        let _ = tx.send(result);
        wake();
    });
    crate::appcore::chat::VisualJob { question, rx }
}

/// Once per frame: picks up finished file dialogs, and keeps the API key in `sessionStorage`.
pub(in crate::ui) fn frame(web: &mut WebState, core: &AppCore, out: &mut Vec<Command>) {
    let key = &core.chat().api_key;
    if !web.key_loaded {
        web.key_loaded = true;
        if let Some(k) = session_storage().and_then(|s| s.get_item(KEY_STORAGE).ok().flatten()) {
            if key.is_empty() {
                out.push(Command::SetApiKey(k.clone()));
            }
            web.stored_key = k;
            return;
        }
    }
    if *key != web.stored_key {
        if let Some(s) = session_storage() {
            let _ = if key.is_empty() {
                s.remove_item(KEY_STORAGE)
            } else {
                s.set_item(KEY_STORAGE, key)
            };
        }
        web.stored_key = key.clone();
    }
    while let Ok(e) = web.rx.try_recv() {
        match e {
            // The outcome is in the status line either way.
            FileEvent::Opened(files) => out.push(Command::OpenFiles(files)),
            FileEvent::Saved { name, tree_text } => match tree_text {
                Some(text) => out.push(Command::MarkSaved { name, text }),
                None => out.push(Command::SetStatus(format!("Offered {name} as a download."))),
            },
        }
    }
}

/// The File menu's browser entries.
pub(in crate::ui) fn file_menu(
    ui: &mut egui::Ui,
    web: &mut WebState,
    core: &AppCore,
    out: &mut Vec<Command>,
) {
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
        let tx = web.tx.clone();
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
        let name = core
            .document()
            .tree_path
            .as_ref()
            .and_then(|p| p.file_name())
            .map(|n| n.to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".mdsl"))
            .unwrap_or_else(|| "tree.mdsl".into());
        let text = core.document().text.clone();
        download(web, name, text.clone().into_bytes(), Some(text), ui.ctx());
    }
    if ui.button("Save environment.json (download)…").clicked() {
        ui.close();
        let json = core.document().scene.environment.to_json_string();
        download(
            web,
            "environment.json".into(),
            json.into_bytes(),
            None,
            ui.ctx(),
        );
    }
    let recording = core.chat().recording().filter(|r| !r.exchanges.is_empty());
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
            download(
                web,
                "recording.json".into(),
                json.into_bytes(),
                None,
                ui.ctx(),
            );
        }
    }
    ui.menu_button("Built-in scenes", |ui| {
        for b in BUILTIN_SCENES {
            if ui.button(b.name).clicked() {
                ui.close();
                out.push(Command::OpenPath(builtin_dir(b.name)));
            }
        }
    });
    if ui
        .button("Offline chat demo (replay)")
        .on_hover_text("The chat answers from the built-in recording; its instruction is typed in")
        .clicked()
    {
        ui.close();
        out.push(Command::UseBuiltinReplay);
    }
}

/// Offers `bytes` as a download named `name` (rfd's save dialog: the browser saves it).
fn download(
    web: &WebState,
    name: String,
    bytes: Vec<u8>,
    tree_text: Option<String>,
    ctx: &egui::Context,
) {
    let tx = web.tx.clone();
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
pub(in crate::ui) fn open_dropped(
    web: &WebState,
    dropped: Vec<egui::DroppedFileHandle>,
    ctx: &egui::Context,
    _out: &mut Vec<Command>,
) {
    if dropped.is_empty() {
        return;
    }
    let tx = web.tx.clone();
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
fn person_picture(
    q: &crate::sim::PendingQuestion,
    wake: crate::model::Wake,
) -> Option<mpsc::Receiver<Result<crate::appcore::Picture, String>>> {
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
            Ok(crate::appcore::Picture {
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

async fn visual_check(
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
