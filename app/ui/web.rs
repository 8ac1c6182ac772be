//! The browser build's side of the app that works on every target: the scenes built into the app and
//! chosen by name, demo links (`?scene=cafe&tree=clear_cups&autoplay=1`), and the handle API the web
//! entry's JavaScript handle drives (load a scene or a tree, step, play, read the run's state). Native
//! tests drive the same methods.

use super::{demo, BtApp, Document, ProviderKind, StartOptions};
use crate::exec::State;
use serde::Serialize;
use std::path::PathBuf;

/// A scene shipped inside the app (the files of `scenes/<name>`, embedded at build time).
#[derive(Debug, Clone, Copy)]
pub struct BuiltinScene {
    /// The scene's folder name, e.g. `coffee`.
    pub name: &'static str,
    /// `environment.json`.
    pub environment: &'static str,
    /// `actions.json5`.
    pub actions: &'static str,
    /// The trees in `trees/`: file name without `.mdsl`, and text.
    pub trees: &'static [(&'static str, &'static str)],
}

/// The four scenes of `scenes/`, the cafe demo first.
pub const BUILTIN_SCENES: &[BuiltinScene] = &[
    BuiltinScene {
        name: "cafe",
        environment: demo::ENVIRONMENT,
        actions: demo::ACTIONS,
        trees: &[("clear_cups", demo::TREE)],
    },
    BuiltinScene {
        name: "coffee",
        environment: include_str!("../../scenes/coffee/environment.json"),
        actions: include_str!("../../scenes/coffee/actions.json5"),
        trees: &[(
            "make_coffee",
            include_str!("../../scenes/coffee/trees/make_coffee.mdsl"),
        )],
    },
    BuiltinScene {
        name: "wipe",
        environment: include_str!("../../scenes/wipe/environment.json"),
        actions: include_str!("../../scenes/wipe/actions.json5"),
        trees: &[(
            "wipe_table",
            include_str!("../../scenes/wipe/trees/wipe_table.mdsl"),
        )],
    },
    BuiltinScene {
        name: "cookies",
        environment: include_str!("../../scenes/cookies/environment.json"),
        actions: include_str!("../../scenes/cookies/actions.json5"),
        trees: &[(
            "take_out_cookies",
            include_str!("../../scenes/cookies/trees/take_out_cookies.mdsl"),
        )],
    },
];

/// Model recordings shipped inside the app, by their path in the repository: the replay provider of the
/// offline demo.
pub const BUILTIN_RECORDINGS: &[(&str, &str)] = &[(
    "scenes/cafe/replays/clear_cups.json",
    include_str!("../../scenes/cafe/replays/clear_cups.json"),
)];

/// The built-in scene called `name`.
pub fn builtin_scene(name: &str) -> Option<&'static BuiltinScene> {
    BUILTIN_SCENES.iter().find(|s| s.name == name)
}

/// The folder a built-in scene stands for (`scenes/<name>`), kept as the document's scene folder so that
/// the session remembers which scene was open.
pub fn builtin_dir(name: &str) -> PathBuf {
    PathBuf::from("scenes").join(name)
}

/// The built-in scene a folder stands for: its last path component names it (`scenes/coffee` or
/// `coffee`). Used where folders stand for built-in scenes: in the browser.
#[cfg_attr(not(target_arch = "wasm32"), allow(dead_code))]
pub fn builtin_scene_at(dir: &std::path::Path) -> Option<&'static BuiltinScene> {
    builtin_scene(dir.file_name()?.to_str()?)
}

impl BuiltinScene {
    /// The scene with its trees.
    pub fn scene(&self) -> Result<crate::scene::Scene, String> {
        let mut s = crate::scene::Scene::from_strs(self.name, self.environment, self.actions)
            .map_err(|e| format!("built-in scene {}: {e}", self.name))?;
        s.trees = self
            .trees
            .iter()
            .map(|(name, text)| crate::scene::TreeFile {
                name: (*name).into(),
                text: (*text).into(),
            })
            .collect();
        Ok(s)
    }

    /// The built-in recording made on this scene, if there is one.
    pub fn recording(&self) -> Option<&'static str> {
        let prefix = format!("scenes/{}/", self.name);
        BUILTIN_RECORDINGS
            .iter()
            .find(|(p, _)| p.starts_with(&prefix))
            .map(|(p, _)| *p)
    }
}

/// The text of a built-in recording, by its path (or any path ending in it, or its file name).
pub fn builtin_recording(file: &str) -> Option<&'static str> {
    let file = file.trim().trim_start_matches("./");
    BUILTIN_RECORDINGS
        .iter()
        .find(|(p, _)| *p == file || p.ends_with(&format!("/{file}")))
        .map(|(_, t)| *t)
}

/// The instruction a recording answers (the text after `The instruction: "` in its last user message),
/// to type it into the chat for the offline demo.
pub fn recorded_instruction(recording_json: &str) -> Option<String> {
    let rec = crate::model::Recording::from_json_str(recording_json).ok()?;
    let ex = rec.exchanges.first()?;
    let text = crate::model::replay_key(&ex.request);
    let start = text.rfind("The instruction: \"")? + "The instruction: \"".len();
    let rest = &text[start..];
    let end = rest.find("\"\n").unwrap_or(rest.len());
    Some(rest[..end].trim_end_matches('"').to_string())
}

/// What a demo link asks for: the query parameters of the page.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DemoLink {
    /// `scene=`: a built-in scene by name.
    pub scene: Option<String>,
    /// `tree=`: one of the scene's trees by name.
    pub tree: Option<String>,
    /// `autoplay=1`: start playback.
    pub autoplay: bool,
    /// `speed=`: simulated seconds per second (0.25 to 64).
    pub speed: Option<f32>,
    /// `seed=`: the run's seed.
    pub seed: Option<u64>,
    /// `replay=1`: the chat answers from the scene's built-in recording, its instruction typed in.
    pub replay: bool,
    /// `session=0`: neither restore nor keep the session in the browser.
    pub no_session: bool,
    /// `gpu=webgl` or `gpu=webgpu`: the graphics API the web entry asks for (default: WebGPU where the
    /// browser has it, else WebGL2).
    pub gpu: Option<String>,
    /// Parameters that were not understood, as `key=value`.
    pub unknown: Vec<String>,
}

fn truthy(v: &str) -> bool {
    matches!(
        v.to_ascii_lowercase().as_str(),
        "" | "1" | "true" | "yes" | "on"
    )
}

/// Decodes `%XX` escapes and `+` (a space) of a query component; invalid escapes stay as written.
pub fn percent_decode(s: &str) -> String {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'+' => out.push(b' '),
            b'%' if i + 2 < bytes.len() => {
                let hex = std::str::from_utf8(&bytes[i + 1..i + 3])
                    .ok()
                    .and_then(|h| u8::from_str_radix(h, 16).ok());
                match hex {
                    Some(b) => {
                        out.push(b);
                        i += 2;
                    }
                    None => out.push(b'%'),
                }
            }
            b => out.push(b),
        }
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

impl DemoLink {
    /// Reads a query string (`?a=1&b=2`, the `?` optional).
    pub fn parse(query: &str) -> DemoLink {
        let mut link = DemoLink::default();
        let query = query.trim().trim_start_matches('?');
        for pair in query.split('&').filter(|p| !p.is_empty()) {
            let (k, v) = pair.split_once('=').unwrap_or((pair, ""));
            let (k, v) = (percent_decode(k), percent_decode(v));
            match k.as_str() {
                "scene" => link.scene = Some(v.trim().to_string()).filter(|s| !s.is_empty()),
                "tree" => link.tree = Some(v.trim().to_string()).filter(|s| !s.is_empty()),
                "autoplay" | "play" => link.autoplay = truthy(&v),
                "speed" => match v.trim().parse::<f32>() {
                    Ok(s) if s.is_finite() => link.speed = Some(s.clamp(0.25, 64.0)),
                    _ => link.unknown.push(format!("{k}={v}")),
                },
                "seed" => match v.trim().parse::<u64>() {
                    Ok(s) => link.seed = Some(s),
                    Err(_) => link.unknown.push(format!("{k}={v}")),
                },
                "replay" => link.replay = truthy(&v),
                "session" => link.no_session = !truthy(&v),
                "gpu" if matches!(v.as_str(), "webgl" | "webgl2" | "webgpu") => {
                    link.gpu = Some(v.replace("webgl2", "webgl"))
                }
                _ => link.unknown.push(format!("{k}={v}")),
            }
        }
        link
    }

    /// Whether the link opens something of its own (then the saved session is not restored).
    pub fn opens_something(&self) -> bool {
        self.scene.is_some() || self.tree.is_some() || self.autoplay || self.replay
    }
}

/// One node of the tree and its state in the frame shown.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NodeSummary {
    /// The node's id in the tree.
    pub id: u32,
    /// A short label, e.g. `action PickUp`.
    pub label: String,
    /// `ready`, `running`, `succeeded`, `failed`, or `none` when the node has no instance in the run.
    pub state: String,
}

/// The run's state as the JavaScript handle reports it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunSummary {
    /// The scene's name.
    pub scene: String,
    /// The tree's file name (or the built-in tree's name), when it has one.
    pub tree: Option<String>,
    /// The root's state: `ready`, `running`, `succeeded` or `failed`; `none` without a run.
    pub root: String,
    /// The tick shown.
    pub tick: u64,
    /// The last tick run.
    pub last_tick: u64,
    /// Simulated seconds at the tick shown.
    pub sim_time: f64,
    /// Whether the run advances by itself.
    pub playing: bool,
    /// Whether the run has ended (the root resolved, or an error).
    pub finished: bool,
    /// Whether the run waits for a visual check's answer.
    pub waiting: bool,
    /// The low-level step being performed.
    pub step: Option<String>,
    /// Why the run paused by itself.
    pub paused_because: Option<String>,
    /// Errors of the run (or why there is none).
    pub errors: Vec<String>,
    /// The app's status line.
    pub status: String,
    /// Frames drawn so far.
    pub frames: u64,
    /// Every node of the tree in pre-order with its state.
    pub nodes: Vec<NodeSummary>,
    /// The perception answering visual checks: `truth`, `misjudge:<rate>` or `vlm`.
    pub perception: String,
    /// The chat's lines (visual checks the model answered among them).
    pub chat: Vec<super::ChatEntry>,
}

impl BtApp {
    /// The names of the built-in scenes.
    pub fn builtin_scene_names() -> Vec<&'static str> {
        BUILTIN_SCENES.iter().map(|s| s.name).collect()
    }

    /// Opens a built-in scene by name with its first tree (unsaved changes are dropped: this is the
    /// handle's and the demo links' way in, the menu asks first).
    pub fn open_builtin_scene(&mut self, name: &str) -> Result<(), String> {
        let b = builtin_scene(name).ok_or_else(|| {
            format!(
                "no built-in scene \"{name}\" (there are {})",
                Self::builtin_scene_names().join(", ")
            )
        })?;
        let scene = b.scene()?;
        self.doc = Document::new(scene, Some(builtin_dir(b.name)), None);
        self.doc.tree_path = b
            .trees
            .first()
            .map(|(t, _)| PathBuf::from(format!("{t}.mdsl")));
        self.scene_json = self.doc.scene.environment.to_json_string();
        self.scene_json_error = None;
        self.graph.select(None);
        self.breakpoints.clear();
        self.rebuild_world();
        self.status = format!("Opened the built-in {} scene.", b.name);
        Ok(())
    }

    /// Loads one of the scene's trees by name (file name without `.mdsl`) as an undoable edit.
    pub fn open_scene_tree(&mut self, name: &str) -> Result<(), String> {
        let name = name.trim().trim_end_matches(".mdsl");
        let text = self
            .doc
            .scene
            .trees
            .iter()
            .find(|t| t.name == name)
            .map(|t| t.text.clone())
            .ok_or_else(|| {
                let names: Vec<&str> = self
                    .doc
                    .scene
                    .trees
                    .iter()
                    .map(|t| t.name.as_str())
                    .collect();
                format!(
                    "the {} scene has no tree \"{name}\" (it has {})",
                    self.doc.scene.name,
                    if names.is_empty() {
                        "none".to_string()
                    } else {
                        names.join(", ")
                    }
                )
            })?;
        self.open_tree_text(&format!("{name}.mdsl"), &text)?;
        self.doc.mark_saved();
        Ok(())
    }

    /// Replaces the tree by `text` (MDSL, Mistreevous JSON or BehaviorTree.CPP XML, told apart by
    /// `file_name`'s extension, else by content) as one undoable step; a text that does not parse is
    /// refused with the reason and the tree stays.
    pub fn open_tree_text(&mut self, file_name: &str, text: &str) -> Result<(), String> {
        use crate::format::{btcpp, json, mdsl, Format};
        let name = Some(file_name).filter(|n| !n.is_empty());
        let parsed = match Format::detect(name, text) {
            Format::Mdsl => mdsl::parse(text),
            Format::Json => json::import(text),
            Format::BtCpp => btcpp::import(text),
        };
        let tree =
            parsed.map_err(|e| format!("{file_name}:{e} (the current tree is unchanged)"))?;
        self.doc.previous = Some(self.doc.tree().clone());
        self.doc.editor.replace("open tree", tree);
        self.doc.tree_changed();
        if let Some(n) = name {
            self.doc.tree_path = Some(PathBuf::from(n));
        }
        self.graph.select(None);
        self.breakpoints.clear();
        self.reset_run();
        self.status = format!("Opened {file_name}");
        Ok(())
    }

    /// Runs `n` ticks now (stopping early when the run ends or waits for a visual check) and pauses
    /// playback; returns the last tick.
    pub fn step_ticks(&mut self, n: u32) -> u64 {
        if let Some(r) = &mut self.run {
            r.playing = false;
            r.cursor = r.frames.len() - 1;
            for _ in 0..n {
                if r.finished() || r.run.waiting().is_some() {
                    break;
                }
                r.step_tick();
            }
            return r.shown().tick;
        }
        0
    }

    /// Starts playback (from the start again when the run has ended), or pauses it.
    pub fn set_playing(&mut self, on: bool) {
        if on && self.run.as_ref().is_some_and(|r| r.finished()) {
            self.reset_run();
        }
        if let Some(r) = &mut self.run {
            r.playing = on;
            r.paused_because = None;
        }
    }

    /// Sets the playback speed (simulated seconds per second, 0.25 to 64).
    pub fn set_speed(&mut self, speed: f32) {
        if speed.is_finite() {
            self.speed = speed.clamp(0.25, 64.0);
            if let Some(r) = &mut self.run {
                r.speed = self.speed;
            }
        }
    }

    /// Starts the run over (same tree, seed and perception).
    pub fn reset(&mut self) {
        self.reset_run();
    }

    /// The app's status line.
    pub fn status(&self) -> &str {
        &self.status
    }

    /// The run's state for the JavaScript handle and tests.
    pub fn run_summary(&self) -> RunSummary {
        let tree = self.doc.tree();
        let shown = self.run.as_ref().map(|r| r.shown());
        let nodes = tree
            .all_preorder()
            .into_iter()
            .map(|id| NodeSummary {
                id: id.0,
                label: tree.node(id).kind.label(),
                state: shown
                    .and_then(|f| f.states.get(id.0 as usize).copied().flatten())
                    .map(State::as_str)
                    .unwrap_or("none")
                    .to_string(),
            })
            .collect();
        let mut errors: Vec<String> = self
            .run
            .as_ref()
            .map(|r| r.run.errors().to_vec())
            .unwrap_or_default();
        if let Some(e) = &self.run_error {
            errors.push(e.clone());
        }
        if let Some(e) = &self.chat.visual_error {
            errors.push(e.clone());
        }
        RunSummary {
            scene: self.doc.scene.name.clone(),
            tree: self
                .doc
                .tree_path
                .as_ref()
                .and_then(|p| p.file_name())
                .map(|n| n.to_string_lossy().into_owned()),
            root: self
                .run
                .as_ref()
                .map(|r| r.root().as_str())
                .unwrap_or("none")
                .to_string(),
            tick: shown.map(|f| f.tick).unwrap_or(0),
            last_tick: self
                .run
                .as_ref()
                .and_then(|r| r.frames.last())
                .map(|f| f.tick)
                .unwrap_or(0),
            sim_time: shown.map(|f| f.snapshot.time).unwrap_or(0.0),
            playing: self.run.as_ref().is_some_and(|r| r.playing),
            finished: self.run.as_ref().is_some_and(|r| r.finished()),
            waiting: self.run.as_ref().is_some_and(|r| r.run.waiting().is_some()),
            step: shown.and_then(|f| f.step.clone()),
            paused_because: self.run.as_ref().and_then(|r| r.paused_because.clone()),
            errors,
            status: self.status.clone(),
            frames: self.frames_drawn,
            nodes,
            perception: if self.ask_person {
                "ask".into()
            } else if self.use_vlm {
                "vlm".into()
            } else if self.misjudge > 0.0 {
                format!("misjudge:{}", self.misjudge)
            } else {
                "truth".into()
            },
            chat: self.chat.entries.clone(),
        }
    }

    /// Sets who answers visual checks: `truth` (the simulator), `misjudge:<rate>` (truth that misjudges
    /// stained empty cups at that rate), `vlm` (the model in the chat settings) or `ask` (the person at
    /// the app, with Yes / No); the run starts over. Read by [`crate::sim::PerceptionSpec::parse`].
    pub fn set_perception(&mut self, kind: &str) -> Result<(), String> {
        use crate::sim::PerceptionSpec;
        let (vlm, misjudge, ask) = match PerceptionSpec::parse(kind)? {
            PerceptionSpec::Truth => (false, 0.0, false),
            PerceptionSpec::Misjudge(r) => (false, r, false),
            PerceptionSpec::Vlm(_) => (true, 0.0, false),
            PerceptionSpec::Ask => (false, 0.0, true),
            PerceptionSpec::Scripted { .. } => {
                return Err("scripted perception is for the command line (bt-builder run)".into())
            }
        };
        self.use_vlm = vlm;
        self.misjudge = misjudge;
        self.ask_person = ask;
        self.reset_run();
        Ok(())
    }

    /// Points the chat (and VLM visual checks) at an OpenAI-compatible server; an empty `api_key` leaves
    /// the key as it is. The key stays in memory (the browser build also keeps it in the tab's
    /// `sessionStorage`), never in a saved file.
    pub fn set_model(&mut self, base_url: &str, model: &str, api_key: &str) {
        self.chat.settings.provider = ProviderKind::OpenAi;
        self.chat.settings.base_url = base_url.trim().to_string();
        self.chat.settings.model = model.trim().to_string();
        if !api_key.is_empty() {
            self.chat.api_key = api_key.to_string();
        }
    }

    /// Switches the chat to the built-in recording of the current scene (if it has one) and types the
    /// recorded instruction into the chat box: sending it plans offline, without a key.
    pub fn use_builtin_replay(&mut self) -> Result<(), String> {
        let name = self.doc.scene.name.clone();
        let path = builtin_scene(&name)
            .and_then(|b| b.recording())
            .or_else(|| BUILTIN_RECORDINGS.first().map(|(p, _)| *p))
            .ok_or("no built-in recording")?;
        let text = builtin_recording(path).ok_or("no built-in recording")?;
        self.chat.settings.provider = ProviderKind::Replay(path.to_string());
        if let Some(i) = recorded_instruction(text) {
            self.chat.input = i;
        }
        self.left = super::LeftTab::Chat;
        Ok(())
    }

    /// The start options a demo link's query string asks for: a link with a scene opens it instead of
    /// the session saved in the browser, `session=0` neither restores nor saves one.
    pub fn start_options_for_query(query: &str) -> StartOptions {
        let link = DemoLink::parse(query);
        StartOptions {
            scene: link
                .scene
                .as_deref()
                .filter(|s| builtin_scene(s).is_some())
                .map(builtin_dir),
            no_session: link.no_session,
            first_launch_demo: !link.opens_something(),
            ..Default::default()
        }
    }

    /// The graphics API a demo link's query string asks for: `Some("webgl")`, `Some("webgpu")` or none
    /// (WebGPU where the browser has it, else WebGL2).
    pub fn gpu_for_query(query: &str) -> Option<String> {
        DemoLink::parse(query).gpu
    }

    /// Applies a demo link's query string (see [`BtApp::apply_link`]).
    pub fn apply_query(&mut self, query: &str) -> Vec<String> {
        self.apply_link(&DemoLink::parse(query))
    }

    /// The built-in scenes and their trees as JSON: `{"cafe": ["clear_cups"], ...}`.
    pub fn builtin_scene_trees_json() -> String {
        let map: serde_json::Map<String, serde_json::Value> = BUILTIN_SCENES
            .iter()
            .map(|b| {
                let trees = b.trees.iter().map(|(n, _)| (*n).into()).collect();
                (b.name.to_string(), serde_json::Value::Array(trees))
            })
            .collect();
        serde_json::Value::Object(map).to_string()
    }

    /// Applies a demo link; returns what could not be done (unknown parameters, names not found).
    pub fn apply_link(&mut self, link: &DemoLink) -> Vec<String> {
        let mut problems: Vec<String> = link
            .unknown
            .iter()
            .map(|u| format!("unknown parameter {u}"))
            .collect();
        if let Some(s) = &link.scene {
            if let Err(e) = self.open_builtin_scene(s) {
                problems.push(e);
            }
        }
        if let Some(t) = &link.tree {
            if let Err(e) = self.open_scene_tree(t) {
                problems.push(e);
            }
        }
        if let Some(seed) = link.seed {
            self.seed = seed;
            self.reset_run();
        }
        if let Some(speed) = link.speed {
            self.set_speed(speed);
        }
        if link.replay {
            if let Err(e) = self.use_builtin_replay() {
                problems.push(e);
            }
        }
        if link.autoplay {
            self.set_playing(true);
        }
        if !problems.is_empty() {
            self.status = format!("Demo link: {}", problems.join("; "));
        }
        problems
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn links_parse() {
        let l = DemoLink::parse("?scene=cafe&tree=clear_cups&autoplay=1&speed=16&x=%41+b");
        assert_eq!(l.scene.as_deref(), Some("cafe"));
        assert_eq!(l.tree.as_deref(), Some("clear_cups"));
        assert!(l.autoplay);
        assert_eq!(l.speed, Some(16.0));
        assert_eq!(l.unknown, vec!["x=A b".to_string()]);
        assert_eq!(percent_decode("100%"), "100%");
        assert_eq!(percent_decode("%zz%4"), "%zz%4");
    }
}
