//! Opening and saving: scene folders and scene files, tree files in any of the three formats (through
//! the one tree reader, [`crate::format::read_tree`]), files handed over as bytes (the browser's file
//! picker and drops; native drops too), and the "discard unsaved changes?" guard in front of them.

use super::{AppCore, Document, Pending, ProviderKind};
use crate::scene::Scene;
use std::path::{Path, PathBuf};

/// Reads a scene: a folder natively; in the browser a folder stands for a built-in scene.
pub(super) fn load_scene(dir: &Path) -> Result<Scene, String> {
    #[cfg(not(target_arch = "wasm32"))]
    {
        Scene::load_dir(dir).map_err(|e| e.to_string())
    }
    #[cfg(target_arch = "wasm32")]
    match crate::scene::builtin::builtin_scene_at(dir) {
        Some(b) => b.scene(),
        None => Err(format!("{}: not a built-in scene", dir.display())),
    }
}

/// Remembers a recording handed over as bytes; returns the name the replay provider finds it by (in
/// the browser its file name; natively the replay provider reads files, so a copy in the temp folder).
fn remember_recording(name: &str, text: String) -> Result<String, String> {
    #[cfg(target_arch = "wasm32")]
    {
        crate::model::remember_opened_recording(name, text);
        Ok(name.to_string())
    }
    #[cfg(not(target_arch = "wasm32"))]
    {
        let base = Path::new(name)
            .file_name()
            .map(|n| n.to_string_lossy().into_owned());
        let path = std::env::temp_dir().join(format!(
            "bt-builder-{}-{}",
            std::process::id(),
            base.unwrap_or_else(|| "recording.json".into())
        ));
        crate::scene::write_atomic(&path, text.as_bytes())
            .map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(path.display().to_string())
    }
}

/// Whether `name` is a BehaviorTree.CPP log (`.btlog`, `.db3`) by its extension.
pub(super) fn is_log_name(name: &str) -> bool {
    let lower = name.to_ascii_lowercase();
    lower.ends_with(".btlog") || lower.ends_with(".db3")
}

#[cfg(not(target_arch = "wasm32"))]
fn is_log_file(p: &Path) -> bool {
    is_log_name(&p.to_string_lossy())
}

/// Whether `p` is a scene file rather than a tree: a `.json5` node-definition file, or a `.json` file that
/// reads as an environment ([`crate::scene::looks_like_environment`]).
#[cfg(not(target_arch = "wasm32"))]
fn is_scene_file(p: &Path) -> bool {
    match p
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
    {
        Some(e) if e == "json5" => true,
        Some(e) if e == "json" => {
            std::fs::read_to_string(p).is_ok_and(|t| crate::scene::looks_like_environment(&t))
        }
        _ => false,
    }
}

impl AppCore {
    /// Runs `what` now, or after the user agrees to discard unsaved changes.
    pub(super) fn guarded(&mut self, what: Pending) {
        if self.doc.is_dirty() {
            self.pending_discard = Some(what);
        } else {
            self.perform(what);
        }
    }

    /// Does what the discard guard held back.
    pub(super) fn perform(&mut self, what: Pending) {
        match what {
            Pending::Demo => {
                self.open_scene_value(crate::scene::builtin::demo_scene(), None);
                self.status = "Opened the cafe demo.".into();
            }
            Pending::NewScene { dir, actions } => self.new_scene(dir, &actions),
            #[cfg(not(target_arch = "wasm32"))]
            Pending::Open(p) => {
                if p.is_dir() {
                    self.open_scene(p);
                } else if is_scene_file(&p) {
                    // A scene's environment or node-definition file (dropped, say): open its folder.
                    let dir = p
                        .parent()
                        .filter(|d| !d.as_os_str().is_empty())
                        .map(Path::to_path_buf)
                        .unwrap_or_else(|| PathBuf::from("."));
                    self.open_scene(dir);
                } else if is_log_file(&p) {
                    match std::fs::read(&p) {
                        Ok(bytes) => {
                            let name = p.display().to_string();
                            let _ = self.apply(super::Command::OpenLog { name, bytes });
                        }
                        Err(e) => self.status = format!("Could not read {}: {e}", p.display()),
                    }
                } else {
                    self.open_tree(p);
                }
            }
            #[cfg(target_arch = "wasm32")]
            Pending::Open(p) => match crate::scene::builtin::builtin_scene_at(&p) {
                Some(b) => {
                    if let Err(e) = self.open_builtin_scene(b.name) {
                        self.status = e;
                    }
                }
                None => {
                    self.status = format!(
                        "{}: in the browser, open scene files with File > Open files…",
                        p.display()
                    )
                }
            },
        }
    }

    /// Starts a new empty scene with action set `actions`: written into `dir` and opened from there
    /// (native), or kept in memory without a folder.
    fn new_scene(&mut self, dir: Option<PathBuf>, actions: &str) {
        #[cfg(not(target_arch = "wasm32"))]
        if let Some(d) = dir {
            match crate::scene::builtin::write_new_scene(&d, actions) {
                Ok(_) => {
                    self.open_scene(d.clone());
                    self.status = format!(
                        "New scene in {}: add assets and objects in the Scene tab.",
                        d.display()
                    );
                }
                Err(e) => self.status = format!("Could not create the scene: {e}"),
            }
            return;
        }
        #[cfg(target_arch = "wasm32")]
        let _ = dir;
        match crate::scene::builtin::new_scene("new_scene", actions) {
            Ok(scene) => {
                self.open_scene_value(scene, None);
                self.status =
                    "New scene (not saved yet): add assets and objects in the Scene tab.".into();
            }
            Err(e) => self.status = format!("Could not create the scene: {e}"),
        }
    }

    /// Opens a scene folder with its first tree.
    #[cfg(not(target_arch = "wasm32"))]
    fn open_scene(&mut self, dir: PathBuf) {
        match load_scene(&dir) {
            Ok(scene) => {
                self.remember(&dir);
                self.open_scene_value(scene, Some(dir.clone()));
                self.status = format!("Opened scene {}", dir.display());
            }
            Err(e) => self.status = format!("Could not open {}: {e}", dir.display()),
        }
    }

    /// Opens a tree file as one undoable replacement of the tree; a file that does not parse leaves the
    /// tree as it is and says where.
    #[cfg(not(target_arch = "wasm32"))]
    fn open_tree(&mut self, p: PathBuf) {
        match crate::format::read_tree_file(&p) {
            Ok(f) => {
                self.remember(&p);
                self.replace_tree("open tree", f.tree);
                self.doc.tree_path = Some(p.clone());
                self.doc.mark_saved();
                self.status = format!("Opened {}", p.display());
            }
            Err(e) => self.status = format!("{e} (the current tree is unchanged)"),
        }
    }

    /// Replaces the tree as one undoable step (node identity follows by tree matching).
    pub(super) fn replace_tree(&mut self, label: &str, tree: crate::tree::Tree) {
        self.doc.previous = Some(self.doc.tree().clone());
        self.doc.editor.replace(label, tree);
        self.doc.tree_changed();
        self.events.push(super::CoreEvent::TreeReplaced);
    }

    /// Saves the tree's text atomically (write, then rename).
    #[cfg(not(target_arch = "wasm32"))]
    pub(super) fn save_tree_to(&mut self, p: PathBuf) -> Result<(), String> {
        match crate::scene::write_atomic(&p, self.doc.text.as_bytes()) {
            Ok(()) => {
                self.remember(&p);
                self.doc.tree_path = Some(p.clone());
                self.doc.mark_saved();
                self.status = format!("Saved {}", p.display());
                Ok(())
            }
            Err(e) => {
                self.status = format!("Could not save {}: {e}", p.display());
                Err(self.status.clone())
            }
        }
    }

    /// Writes the environment into the scene folder's environment file (found as opening finds it), or
    /// `environment.json` in `dir` when given; the session then no longer needs to keep it.
    #[cfg(not(target_arch = "wasm32"))]
    pub(super) fn save_environment(&mut self, dir: Option<PathBuf>) -> Result<(), String> {
        let path = match (dir, &self.doc.scene_dir) {
            (Some(d), _) => d.join(crate::scene::ENVIRONMENT_FILE),
            (None, Some(d)) if d.is_dir() => crate::scene::find_scene_files(d)
                .map(|f| f.environment)
                .unwrap_or_else(|_| d.join(crate::scene::ENVIRONMENT_FILE)),
            _ => {
                return self.fail_files(
                    "the scene has no folder on disk: choose one (File > Save environment as…)"
                        .into(),
                )
            }
        };
        let text = self.doc.scene.environment.to_json_string();
        match crate::scene::write_atomic(&path, text.as_bytes()) {
            Ok(()) => {
                self.scene_edited = false;
                self.status = format!("Saved {}", path.display());
                Ok(())
            }
            Err(e) => self.fail_files(format!("Could not save {}: {e}", path.display())),
        }
    }

    #[cfg(not(target_arch = "wasm32"))]
    fn fail_files(&mut self, e: String) -> Result<(), String> {
        self.status = e.clone();
        Err(e)
    }

    /// Keeps `p` at the top of the recent files.
    #[cfg_attr(target_arch = "wasm32", allow(dead_code))]
    fn remember(&mut self, p: &Path) {
        self.recent.retain(|r| r != p);
        self.recent.insert(0, p.to_path_buf());
        self.recent.truncate(8);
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
    pub(crate) fn open_files(&mut self, files: Vec<(String, Vec<u8>)>) -> Result<String, String> {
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
            if is_log_name(&name) {
                match super::LogView::open(&name, &bytes) {
                    Ok(v) => {
                        notes.push(format!(
                            "opened the log {name} ({} transition(s))",
                            v.log().transitions.len()
                        ));
                        self.log_view = Some(v);
                        opened = true;
                    }
                    Err(e) => {
                        notes.push(e);
                        failed = true;
                    }
                }
                continue;
            }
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
                        Ok(_) => match remember_recording(&name, text) {
                            Ok(file) => {
                                self.chat.settings.provider = ProviderKind::Replay(file);
                                self.chat.forget_replay();
                                notes.push(format!("the chat now replays {name}"));
                                opened = true;
                            }
                            Err(e) => {
                                notes.push(e);
                                failed = true;
                            }
                        },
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
        let mut doc = Document::new(scene, None, tree_text);
        doc.tree_path = trees.first().map(|(n, _)| PathBuf::from(n));
        self.replace_document(doc);
        notes.insert(
            0,
            format!(
                "Opened the scene files ({} finding(s))",
                self.doc.scene_findings.len()
            ),
        );
        true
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
}
