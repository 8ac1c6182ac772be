//! Demo links (`?scene=cafe&tree=clear_cups&autoplay=1`) and what the browser's JavaScript handle reads
//! and asks for (open a built-in scene or one of its trees, step, play, the run's state), on every target:
//! native tests drive the same commands.

use super::{AppCore, Command, Document, PerceptionKind, ProviderKind, StartOptions};
use crate::exec::State;
use crate::scene::builtin::{
    builtin_dir, builtin_recording, builtin_scene, recorded_instruction, BUILTIN_RECORDINGS,
    BUILTIN_SCENES,
};
use serde::Serialize;
use std::path::PathBuf;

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

impl AppCore {
    /// The names of the built-in scenes.
    pub fn builtin_scene_names() -> Vec<&'static str> {
        BUILTIN_SCENES.iter().map(|s| s.name).collect()
    }

    /// Opens a built-in scene by name with its first tree (unsaved changes are dropped: this is the
    /// handle's and the demo links' way in, the menu asks first).
    pub(super) fn open_builtin_scene(&mut self, name: &str) -> Result<(), String> {
        let b = builtin_scene(name).ok_or_else(|| {
            format!(
                "no built-in scene \"{name}\" (there are {})",
                Self::builtin_scene_names().join(", ")
            )
        })?;
        let scene = b.scene()?;
        let mut doc = Document::new(scene, Some(builtin_dir(b.name)), None);
        doc.tree_path = b
            .trees
            .first()
            .map(|(t, _)| PathBuf::from(format!("{t}.mdsl")));
        self.replace_document(doc);
        self.status = format!("Opened the built-in {} scene.", b.name);
        Ok(())
    }

    /// Loads one of the scene's trees by name (file name without `.mdsl`) as an undoable edit.
    pub(super) fn open_scene_tree(&mut self, name: &str) -> Result<(), String> {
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
    pub(super) fn open_tree_text(&mut self, file_name: &str, text: &str) -> Result<(), String> {
        let name = Some(file_name).filter(|n| !n.is_empty());
        let (tree, _) = crate::format::read_tree(name, text)
            .map_err(|e| format!("{file_name}:{e} (the current tree is unchanged)"))?;
        self.replace_tree("open tree", tree);
        if let Some(n) = name {
            self.doc.tree_path = Some(PathBuf::from(n));
        }
        self.status = format!("Opened {file_name}");
        Ok(())
    }

    /// Runs `n` ticks now (stopping early when the run ends or waits for a visual check) and pauses
    /// playback; returns the last tick.
    pub(super) fn step_ticks(&mut self, n: u32) -> u64 {
        self.sync();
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
    pub(super) fn set_playing(&mut self, on: bool) {
        // Play the run of the tree as it is now (an edit earlier in the same command starts a new one).
        self.sync();
        if on && self.run.as_ref().is_some_and(|r| r.finished()) {
            self.reset_run();
        }
        if let Some(r) = &mut self.run {
            r.playing = on;
            r.paused_because = None;
        }
    }

    /// Sets the playback speed (simulated seconds per second, 0.25 to 64).
    pub(super) fn set_speed(&mut self, speed: f32) {
        if speed.is_finite() {
            self.settings.speed = speed.clamp(0.25, 64.0);
            if let Some(r) = &mut self.run {
                r.speed = self.settings.speed;
            }
        }
    }

    /// The run's state for the JavaScript handle and tests; `frames` is how many frames the view drew.
    pub fn run_summary(&self, frames: u64) -> RunSummary {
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
            frames,
            nodes,
            perception: match self.settings.perception {
                PerceptionKind::Ask => "ask".into(),
                PerceptionKind::Vlm => "vlm".into(),
                PerceptionKind::Misjudging(r) => format!("misjudge:{r}"),
                PerceptionKind::Truth => "truth".into(),
            },
            chat: self.chat.entries.clone(),
        }
    }

    /// Who answers visual checks, by name: `truth` (the simulator), `misjudge:<rate>` (truth that
    /// misjudges stained empty cups at that rate), `vlm` (the model in the chat settings) or `ask` (the
    /// person at the app, with Yes / No). Read by [`crate::sim::PerceptionSpec::parse`] (the one factory).
    pub fn perception_named(kind: &str) -> Result<PerceptionKind, String> {
        use crate::sim::PerceptionSpec;
        Ok(match PerceptionSpec::parse(kind)? {
            PerceptionSpec::Truth => PerceptionKind::Truth,
            PerceptionSpec::Misjudge(r) if r > 0.0 => PerceptionKind::Misjudging(r),
            PerceptionSpec::Misjudge(_) => PerceptionKind::Truth,
            PerceptionSpec::Vlm(_) => PerceptionKind::Vlm,
            PerceptionSpec::Ask => PerceptionKind::Ask,
            PerceptionSpec::Scripted { .. } => {
                return Err("scripted perception is for the command line (bt-builder run)".into())
            }
        })
    }

    /// Points the chat (and VLM visual checks) at an OpenAI-compatible server; an empty `api_key` leaves
    /// the key as it is. The key stays in memory (the browser build also keeps it in the tab's
    /// `sessionStorage`), never in a saved file.
    pub(super) fn set_model(&mut self, base_url: &str, model: &str, api_key: &str) {
        self.chat.settings.provider = ProviderKind::OpenAi;
        self.chat.settings.base_url = base_url.trim().to_string();
        self.chat.settings.model = model.trim().to_string();
        if !api_key.is_empty() {
            self.chat.api_key = api_key.to_string();
        }
        self.chat.forget_replay();
    }

    /// Switches the chat to the built-in recording of the current scene (if it has one) and types the
    /// recorded instruction into the chat box: sending it plans offline, without a key.
    pub(super) fn use_builtin_replay(&mut self) -> Result<(), String> {
        let name = self.doc.scene.name.clone();
        let path = builtin_scene(&name)
            .and_then(|b| b.recording())
            .or_else(|| BUILTIN_RECORDINGS.first().map(|(p, _)| *p))
            .ok_or("no built-in recording")?;
        let text = builtin_recording(path).ok_or("no built-in recording")?;
        self.chat.settings.provider = ProviderKind::Replay(path.to_string());
        self.chat.forget_replay();
        if let Some(i) = recorded_instruction(text) {
            self.events.push(super::CoreEvent::ChatDraft(i));
        }
        self.events.push(super::CoreEvent::ShowChat);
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

    /// Applies a demo link's query string (see [`AppCore::apply_link`]).
    pub(super) fn apply_query(&mut self, query: &str) -> Vec<String> {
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
    pub(super) fn apply_link(&mut self, link: &DemoLink) -> Vec<String> {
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
            let _ = self.apply(Command::SetSeed(seed));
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
