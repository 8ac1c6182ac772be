//! The browser build's web entry (`bt-builder-web`, built by `wasm/build.sh`): the whole app on the page's
//! canvas through eframe's `WebRunner` (WebGPU where the browser has it, WebGL2 otherwise), started and
//! driven from JavaScript through [`WebHandle`].
//!
//! The page (`wasm/index.html`) creates the handle and starts it with the page's query string, so demo
//! links such as `?scene=cafe&tree=clear_cups&autoplay=1` pick the scene and tree and start playback.
//! `wasm/bt-builder.js` wraps the handle for embedding and tests.

#[cfg(not(target_arch = "wasm32"))]
fn main() {
    eprintln!("bt-builder-web is the browser build: build it with wasm/build.sh and open the page it writes");
    std::process::exit(2);
}

/// Nothing starts by itself: the page calls `new WebHandle()` and `start(canvas, query)`.
#[cfg(target_arch = "wasm32")]
fn main() {}

#[cfg(target_arch = "wasm32")]
pub use web::WebHandle;

#[cfg(target_arch = "wasm32")]
mod web {
    use bt_builder::appcore::{AppCore, Command};
    use bt_builder::ui::BtApp;
    use std::cell::{Cell, RefCell};
    use std::rc::Rc;
    use wasm_bindgen::prelude::*;
    use wasm_bindgen::JsCast;

    /// Milliseconds since the page started loading (`performance.now()`).
    fn now_ms() -> f64 {
        web_sys::window()
            .and_then(|w| w.performance())
            .map(|p| p.now())
            .unwrap_or(0.0)
    }

    /// Times and facts the page reports through the handle.
    #[derive(Default)]
    struct Facts {
        /// When `start` was called.
        start_ms: Cell<Option<f64>>,
        /// When eframe had the graphics device and called the app's constructor.
        gpu_ready_ms: Cell<Option<f64>>,
        /// When the app (world, run, document) had been built.
        app_ready_ms: Cell<Option<f64>>,
        /// When the first frame had been painted (the animation frame after it).
        first_frame_ms: Cell<Option<f64>>,
        /// The graphics backend in use.
        backend: RefCell<String>,
        /// What the start link could not do.
        link_problems: RefCell<Vec<String>>,
        /// The app's egui context, to repaint after the handle changed something.
        ctx: RefCell<Option<egui::Context>>,
    }

    /// The app plus what the handle needs to reach it.
    struct WebApp {
        app: BtApp,
        frames: u64,
        facts: Rc<Facts>,
    }

    impl eframe::App for WebApp {
        fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
            eframe::App::ui(&mut self.app, ui, frame);
            self.frames += 1;
            if self.frames == 1 {
                // The first frame is painted right after this returns; the next animation frame
                // callback runs once it has been handed to the compositor.
                let facts = self.facts.clone();
                let done = Closure::once_into_js(move || {
                    facts.first_frame_ms.set(Some(now_ms()));
                });
                if let Some(w) = web_sys::window() {
                    let _ = w.request_animation_frame(done.unchecked_ref());
                }
            }
        }

        fn as_any_mut(&mut self) -> Option<&mut dyn std::any::Any> {
            Some(self)
        }
    }

    /// The JavaScript handle: starts the app on a canvas, loads scenes and trees, steps and plays the run,
    /// and reads its state. Methods that change the app throw when the app is not running (not started
    /// yet, or stopped by a panic).
    #[wasm_bindgen]
    pub struct WebHandle {
        runner: eframe::WebRunner,
        facts: Rc<Facts>,
    }

    fn err(e: impl std::fmt::Display) -> JsValue {
        JsValue::from(js_sys::Error::new(&e.to_string()))
    }

    #[wasm_bindgen]
    impl WebHandle {
        /// A handle; logs go to the browser console, panics are caught and reported by the handle.
        #[wasm_bindgen(constructor)]
        #[allow(clippy::new_without_default)]
        pub fn new() -> WebHandle {
            let _ = eframe::WebLogger::init(log::LevelFilter::Warn);
            WebHandle {
                runner: eframe::WebRunner::new(),
                facts: Rc::new(Facts::default()),
            }
        }

        /// Starts the app on `canvas`; `query` is the page's query string (a demo link).
        pub async fn start(
            &self,
            canvas: web_sys::HtmlCanvasElement,
            query: String,
        ) -> Result<(), JsValue> {
            self.facts.start_ms.set(Some(now_ms()));
            let facts = self.facts.clone();
            let mut options = eframe::WebOptions::default();
            // `gpu=webgl` / `gpu=webgpu` in the link narrow the choice (eframe tries WebGPU, then WebGL2).
            if let Some(gpu) = AppCore::gpu_for_query(&query) {
                if let egui_wgpu::WgpuSetup::CreateNew(c) = &mut options.wgpu_options.wgpu_setup {
                    c.instance_descriptor.backends = if gpu == "webgpu" {
                        wgpu::Backends::BROWSER_WEBGPU
                    } else {
                        wgpu::Backends::GL
                    };
                }
            }
            self.runner
                .start(
                    canvas,
                    options,
                    Box::new(move |cc| {
                        facts.gpu_ready_ms.set(Some(now_ms()));
                        let backend = match cc.wgpu_render_state.as_ref() {
                            Some(rs) => match rs.adapter.get_info().backend {
                                wgpu::Backend::BrowserWebGpu => "webgpu".to_string(),
                                wgpu::Backend::Gl => "webgl2".to_string(),
                                other => format!("{other:?}").to_lowercase(),
                            },
                            None => "none".to_string(),
                        };
                        *facts.backend.borrow_mut() = backend;
                        *facts.ctx.borrow_mut() = Some(cc.egui_ctx.clone());
                        if let Some(rs) = cc.wgpu_render_state.as_ref() {
                            BtApp::use_web_gpu(rs.device.clone(), rs.queue.clone());
                        }
                        let mut app = BtApp::new(cc, AppCore::start_options_for_query(&query));
                        *facts.link_problems.borrow_mut() = app.apply_query(&query);
                        facts.app_ready_ms.set(Some(now_ms()));
                        Ok(Box::new(WebApp {
                            app,
                            frames: 0,
                            facts,
                        }))
                    }),
                )
                .await
        }

        fn with_app<T>(&self, f: impl FnOnce(&mut BtApp) -> T) -> Result<T, JsValue> {
            let mut web = self.runner.app_mut::<WebApp>().ok_or_else(|| {
                err("the app is not running (not started, or stopped by a panic)")
            })?;
            let out = f(&mut web.app);
            drop(web);
            if let Some(ctx) = self.facts.ctx.borrow().as_ref() {
                ctx.request_repaint();
            }
            Ok(out)
        }

        /// Opens a built-in scene (`cafe`, `coffee`, `wipe`, `cookies`) with its first tree.
        #[wasm_bindgen(js_name = loadScene)]
        pub fn load_scene(&self, name: &str) -> Result<(), JsValue> {
            self.with_app(|a| a.send(Command::OpenBuiltinScene(name.into())))?
                .map_err(err)
        }

        /// Loads one of the scene's trees by name (e.g. `clear_cups`).
        #[wasm_bindgen(js_name = loadTree)]
        pub fn load_tree(&self, name: &str) -> Result<(), JsValue> {
            self.with_app(|a| a.send(Command::OpenSceneTree(name.into())))?
                .map_err(err)
        }

        /// Replaces the tree by a text (MDSL, Mistreevous JSON or BehaviorTree.CPP XML); throws with the
        /// parse error when it does not parse (the tree stays).
        #[wasm_bindgen(js_name = setTreeText)]
        pub fn set_tree_text(&self, text: &str) -> Result<(), JsValue> {
            self.with_app(|a| {
                a.send(Command::OpenTreeText {
                    name: String::new(),
                    text: text.into(),
                })
            })?
            .map_err(err)
        }

        /// Opens files as File → Open files… and dropped files do (the same code): `names[i]` with
        /// `contents[i]` (a string, `Uint8Array` or `ArrayBuffer`). A folder's files opened together
        /// are a scene (`environment.json` and `actions.json5`, or the paper's published
        /// `environment_data_*.json` and `node_definitions_*.json5`, with trees); a tree alone replaces
        /// the tree; a recording goes to the chat's replay provider. Returns the status line (what was
        /// opened, the scene's finding count); throws with the reason when nothing could be opened (two
        /// environment candidates, a file that does not parse), leaving the scene as it was.
        #[wasm_bindgen(js_name = openFiles)]
        pub fn open_files(
            &self,
            names: Vec<String>,
            contents: Vec<JsValue>,
        ) -> Result<String, JsValue> {
            if names.len() != contents.len() {
                return Err(err(format!(
                    "openFiles: {} names but {} contents",
                    names.len(),
                    contents.len()
                )));
            }
            let mut files = Vec::with_capacity(names.len());
            for (name, c) in names.into_iter().zip(contents) {
                let bytes = if let Some(s) = c.as_string() {
                    s.into_bytes()
                } else if let Some(a) = c.dyn_ref::<js_sys::Uint8Array>() {
                    a.to_vec()
                } else if let Some(b) = c.dyn_ref::<js_sys::ArrayBuffer>() {
                    js_sys::Uint8Array::new(b).to_vec()
                } else {
                    return Err(err(format!(
                        "openFiles: the contents of {name} must be a string, Uint8Array or ArrayBuffer"
                    )));
                };
                files.push((name, bytes));
            }
            self.with_app(|a| {
                a.send(Command::OpenFiles(files))
                    .map(|()| a.core().status().to_string())
            })?
            .map_err(err)
        }

        /// Applies a demo link's query string (`scene=…&tree=…&autoplay=1`); returns what it could not do.
        #[wasm_bindgen(js_name = applyLink)]
        pub fn apply_link(&self, query: &str) -> Result<Vec<String>, JsValue> {
            self.with_app(|a| a.apply_query(query))
        }

        /// Runs `ticks` ticks of the tree now (pausing playback); returns the last tick.
        pub fn step(&self, ticks: u32) -> Result<f64, JsValue> {
            self.with_app(|a| a.step_ticks(ticks) as f64)
        }

        /// Starts playback (over again when the run has ended).
        pub fn play(&self) -> Result<(), JsValue> {
            self.with_app(|a| a.send(Command::SetPlaying(true)))?
                .map_err(err)
        }

        /// Pauses playback.
        pub fn pause(&self) -> Result<(), JsValue> {
            self.with_app(|a| a.send(Command::SetPlaying(false)))?
                .map_err(err)
        }

        /// Starts the run over.
        pub fn reset(&self) -> Result<(), JsValue> {
            self.with_app(|a| a.send(Command::ResetRun))?.map_err(err)
        }

        /// Sets the playback speed, simulated seconds per second (0.25 to 64).
        #[wasm_bindgen(js_name = setSpeed)]
        pub fn set_speed(&self, speed: f32) -> Result<(), JsValue> {
            self.with_app(|a| a.send(Command::SetSpeed(speed)))?
                .map_err(err)
        }

        /// Who answers visual checks: `truth`, `vlm` (the model set with `setModel`) or
        /// `misjudge:<0..1>`; the run starts over.
        #[wasm_bindgen(js_name = setPerception)]
        pub fn set_perception(&self, kind: &str) -> Result<(), JsValue> {
            let p = AppCore::perception_named(kind).map_err(err)?;
            self.with_app(|a| a.send(Command::SetPerception(p)))?
                .map_err(err)
        }

        /// Answers the visual check a person is being asked (`setPerception("ask")`) as the window's
        /// Yes / No do; the head-camera image, once rendered, is kept as the answer's evidence. Throws
        /// when no question waits for a person.
        #[wasm_bindgen(js_name = answerCheck)]
        pub fn answer_check(&self, yes: bool) -> Result<(), JsValue> {
            self.with_app(|a| a.send(Command::AnswerPerson(yes)))?
                .map_err(err)
        }

        /// Points the chat and VLM visual checks at an OpenAI-compatible server (`…/v1`). The key, when
        /// given, stays in memory and the tab's sessionStorage, never in a saved file.
        #[wasm_bindgen(js_name = setModel)]
        pub fn set_model(
            &self,
            base_url: &str,
            model: &str,
            api_key: Option<String>,
        ) -> Result<(), JsValue> {
            self.with_app(|a| {
                a.send(Command::SetModel {
                    base_url: base_url.into(),
                    model: model.into(),
                    api_key: api_key.unwrap_or_default(),
                })
            })?
            .map_err(err)
        }

        /// Types `text` into the chat (an empty `text` keeps what is typed) and sends it, to the model set
        /// or to the replay of the offline demo.
        #[wasm_bindgen(js_name = sendChat)]
        pub fn send_chat(&self, text: &str) -> Result<(), JsValue> {
            self.with_app(|a| {
                let text = if text.is_empty() {
                    std::mem::take(a.chat_input_mut())
                } else {
                    text.to_string()
                };
                a.send(Command::SendChat(text))
            })?
            .map_err(err)
        }

        /// Switches the chat to the built-in recording and types its instruction in (the offline demo).
        #[wasm_bindgen(js_name = useReplay)]
        pub fn use_replay(&self) -> Result<(), JsValue> {
            self.with_app(|a| a.send(Command::UseBuiltinReplay))?
                .map_err(err)
        }

        /// The run's state: `{scene, tree, root, tick, last_tick, sim_time, playing, finished, waiting,
        /// step, paused_because, errors, status, frames, nodes: [{id, label, state}], perception, chat,
        /// backend, start_ms, gpu_ready_ms, app_ready_ms, first_frame_ms, link_problems}` (times in ms
        /// since the page started loading) and the open scene's `{locations, objects, assets,
        /// definitions, world_objects, tree_errors, tree_warnings, scene_errors}`.
        pub fn state(&self) -> Result<JsValue, JsValue> {
            let (summary, facts) =
                self.with_app(|a| (serde_json::to_value(a.run_summary()), a.scene_facts()))?;
            let mut v = summary.map_err(err)?;
            if let Some(o) = v.as_object_mut() {
                if let serde_json::Value::Object(f) = facts {
                    o.extend(f);
                }
                o.insert("backend".into(), self.facts.backend.borrow().clone().into());
                o.insert(
                    "first_frame_ms".into(),
                    self.facts.first_frame_ms.get().into(),
                );
                o.insert("start_ms".into(), self.facts.start_ms.get().into());
                o.insert("gpu_ready_ms".into(), self.facts.gpu_ready_ms.get().into());
                o.insert("app_ready_ms".into(), self.facts.app_ready_ms.get().into());
                o.insert(
                    "link_problems".into(),
                    self.facts.link_problems.borrow().clone().into(),
                );
            }
            js_sys::JSON::parse(&v.to_string())
        }

        /// Where the last frame drew each panel and each graph node, in physical pixels, as
        /// `bt-builder --screenshot --layout` writes it: `{window: [w, h], panels: {graph, text, viewport,
        /// chat}, nodes: [{id, label, rect, label_px}]}`, so a page can check the graph is legible.
        pub fn layout(&self) -> Result<JsValue, JsValue> {
            let ctx = self.ctx()?;
            let v = self.with_app(|a| a.layout_json(&ctx))?;
            js_sys::JSON::parse(&v.to_string())
        }

        /// Where the last frame drew the 3D viewport's scene, in CSS pixels from the canvas's top left
        /// (what a page needs to click and drag there with real mouse events): the viewport's
        /// rectangle and the head camera's inset over it, the selection and the hovered thing,
        /// whether a gizmo drag is in progress, the scene revision (one per scene edit) and whether
        /// Ctrl+Z has something to undo, each asset's, object's and location's base, centre and top
        /// on screen, and the gizmo's grab points (`{zoom, viewport, inset, selection, hovered,
        /// dragging, scene_revision, can_undo, items: [{kind, name, world, base, center, top}],
        /// gizmo: {origin, length, plane, x, y, z, yaw} | null}`). Read-only.
        #[wasm_bindgen(js_name = sceneScreen)]
        pub fn scene_screen(&self) -> Result<JsValue, JsValue> {
            let ctx = self.ctx()?;
            let v = self.with_app(|a| a.scene_screen_json(&ctx))?;
            js_sys::JSON::parse(&v.to_string())
        }

        /// The screen point `[x, y]` of the world point `(x, y, z)` (metres) in the viewport's last
        /// frame, in CSS pixels from the canvas's top left as `sceneScreen()` gives them; `null` behind
        /// the camera or before the viewport was drawn. Read-only.
        #[wasm_bindgen(js_name = sceneScreenOf)]
        pub fn scene_screen_of(&self, x: f64, y: f64, z: f64) -> Result<JsValue, JsValue> {
            let ctx = self.ctx()?;
            let p = self.with_app(|a| a.scene_screen_of(&ctx, [x, y, z]))?;
            js_sys::JSON::parse(&serde_json::json!(p).to_string())
        }

        /// The world point `[x, y, z]` (metres) at height `z` under the screen point `(x, y)` (CSS
        /// pixels from the canvas's top left) in the viewport's last frame: where the pointer's ray
        /// meets that horizontal plane, as the gizmo's arrows measure a drag; `null` when it does not.
        /// Read-only.
        #[wasm_bindgen(js_name = sceneWorldAt)]
        pub fn scene_world_at(&self, x: f32, y: f32, z: f64) -> Result<JsValue, JsValue> {
            let ctx = self.ctx()?;
            let p = self.with_app(|a| a.scene_world_at(&ctx, [x, y], z))?;
            js_sys::JSON::parse(&serde_json::json!(p).to_string())
        }

        /// The open scene's environment JSON as the Scene tab and File → Save environment write it.
        /// Read-only.
        #[wasm_bindgen(js_name = sceneJson)]
        pub fn scene_json(&self) -> Result<String, JsValue> {
            self.with_app(|a| a.document().scene.environment.to_json_string())
        }

        fn ctx(&self) -> Result<egui::Context, JsValue> {
            self.facts
                .ctx
                .borrow()
                .clone()
                .ok_or_else(|| err("the app is not running"))
        }

        /// The built-in scenes and their trees: `{cafe: ["clear_cups"], ...}`.
        pub fn scenes() -> Result<JsValue, JsValue> {
            js_sys::JSON::parse(&AppCore::builtin_scene_trees_json())
        }

        /// Milliseconds from the start of page load to the first painted frame (`null` before it).
        #[wasm_bindgen(js_name = firstFrameMs)]
        pub fn first_frame_ms(&self) -> Option<f64> {
            self.facts.first_frame_ms.get()
        }

        /// Whether the app has panicked (it stops then).
        #[wasm_bindgen(js_name = hasPanicked)]
        pub fn has_panicked(&self) -> bool {
            self.runner.has_panicked()
        }

        /// The panic's message, if the app panicked.
        #[wasm_bindgen(js_name = panicMessage)]
        pub fn panic_message(&self) -> Option<String> {
            self.runner.panic_summary().map(|s| s.message())
        }

        /// Stops the app and releases the canvas.
        pub fn destroy(&self) {
            self.runner.destroy();
        }
    }
}
