//! Scenes: the paper's environment JSON with this project's simulation extension, and scene folders.
//!
//! A scene folder is laid out as
//!
//! ```text
//! scenes/<name>/environment.json   the environment (paper's sections + "simulation" extension)
//! scenes/<name>/actions.json5      the action and condition definitions (see crate::actions)
//! scenes/<name>/trees/*.mdsl       behavior trees for the scene
//! ```
//!
//! A folder holding the paper's published files under their own names (`environment_data_sample.json`,
//! `node_definitions_sample.json5`) is a scene too: without `environment.json` the environment is the
//! folder's one `*.json` file (other than `experiment.json`), and without `actions.json5` the definitions
//! are its one `*.json5` file ([`pick_scene_file`]). Two candidates are an error naming them. Without a
//! `simulation` block the simulator derives a default world from the environment ([`derive_world`]).
//!
//! Parsing works from `&str` everywhere (so the core builds for `wasm32-unknown-unknown`); only
//! [`Scene::load_dir`], [`Environment::load`] and [`Environment::save`] touch the filesystem, natively.

mod author;
pub mod builtin;
mod derive;
mod edit;
mod environment;
#[cfg(not(target_arch = "wasm32"))]
mod fsio;
mod json;
mod layout;
mod names;
mod relation;
mod simulation;
mod validate;

pub use author::{
    add_asset_at, add_asset_from, add_object_from, duplicate, free_name, free_spot_on,
    new_scene_environment, palette, palette_error, remove_instance, rename_instance,
    scene_uses_prefixes, spot_in_front_of, DuplicateKind, Palette, Template, NEW_SCENE_LOCATION,
};
pub use derive::{
    default_asset_body, default_object_body, derive_simulation, derive_world, DefaultBody,
    DerivedWorld, ASSET_GAP, CURRENT_LOC, EDGE_MARGIN, OBJECT_GAP, STAND_OFF,
};
pub use edit::*;
pub use environment::{
    AssetList, Catalog, Environment, Location, Metadata, RelationList, Situation, ENVIRONMENT_KEY,
    SECTIONS, SIMULATION_KEY,
};
#[cfg(not(target_arch = "wasm32"))]
pub use fsio::write_atomic;
pub use json::{is_unit, normalize, quat_norm, same_meaning, JsonPath, UNIT_TOLERANCE};
pub use layout::layout_findings;
pub use names::{Entry, NamedMap};
pub use relation::{ObjectState, Relation};
pub use simulation::{Body, Instance, RobotStart, Shape, Simulation};
pub use validate::{validate, SceneFinding, Severity};

use crate::actions::ActionSet;
use crate::format::ParseError;
use std::fmt;

/// Why a scene file could not be read or written.
#[derive(Debug, Clone, PartialEq)]
pub enum SceneError {
    /// The filesystem refused (missing file, permissions, ...).
    Io {
        /// The file concerned.
        path: String,
        /// The system's message.
        message: String,
    },
    /// A scene folder has several files that could each be its environment (or its definitions).
    Ambiguous {
        /// The folder.
        dir: String,
        /// What could not be told apart: `environment` or `node definitions`.
        what: String,
        /// The candidate file names, sorted.
        candidates: Vec<String>,
    },
    /// A file's text is malformed.
    Parse {
        /// The file concerned, when it came from one.
        file: Option<String>,
        /// Where and what.
        error: ParseError,
    },
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SceneError::Io { path, message } => write!(f, "{path}: {message}"),
            SceneError::Ambiguous {
                dir,
                what,
                candidates,
            } => {
                let (name, ext) = if what == "environment" {
                    (ENVIRONMENT_FILE, "json")
                } else {
                    (ACTIONS_FILE, "json5")
                };
                write!(
                    f,
                    "{dir}: cannot tell which file holds the {what}: {} all could; name the right one {name} \
                     or keep only one *.{ext} file in the folder",
                    candidates.join(", ")
                )
            }
            SceneError::Parse {
                file: Some(file),
                error,
            } => write!(f, "{file}:{error}"),
            SceneError::Parse { file: None, error } => write!(f, "{error}"),
        }
    }
}

impl std::error::Error for SceneError {}

/// A tree file of a scene folder, unparsed (parsing is the formats' job and may fail on its own terms).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TreeFile {
    /// The file name without `.mdsl`, e.g. `clear_cups`.
    pub name: String,
    /// The MDSL text.
    pub text: String,
}

/// The environment file's name in a scene folder (preferred over any other `*.json` file).
pub const ENVIRONMENT_FILE: &str = "environment.json";
/// The node-definition file's name in a scene folder (preferred over any other `*.json5` file).
pub const ACTIONS_FILE: &str = "actions.json5";
/// The experiment's criteria in a scene folder; never taken for the environment.
pub const EXPERIMENT_FILE: &str = "experiment.json";

/// The two files a scene folder is found by.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SceneFileKind {
    /// The environment JSON.
    Environment,
    /// The node-definition JSON5.
    Actions,
}

impl SceneFileKind {
    /// The name the file has in this project's scene folders.
    pub fn preferred(self) -> &'static str {
        match self {
            SceneFileKind::Environment => ENVIRONMENT_FILE,
            SceneFileKind::Actions => ACTIONS_FILE,
        }
    }

    /// The extension a file of this kind has, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            SceneFileKind::Environment => "json",
            SceneFileKind::Actions => "json5",
        }
    }

    /// What the file holds, for messages.
    pub fn what(self) -> &'static str {
        match self {
            SceneFileKind::Environment => "environment",
            SceneFileKind::Actions => "node definitions",
        }
    }
}

/// Which of a folder's file names (top level, names only) is the scene's file of `kind`: the preferred
/// name ([`SceneFileKind::preferred`]) when present, else the one name with the kind's extension
/// (case-insensitive; hidden files and `experiment.json` never count). `Ok(None)` when there is none,
/// `Err(candidates)` (sorted) when there are several.
pub fn pick_scene_file<S: AsRef<str>>(
    names: &[S],
    kind: SceneFileKind,
) -> Result<Option<usize>, Vec<String>> {
    if let Some(i) = names.iter().position(|n| n.as_ref() == kind.preferred()) {
        return Ok(Some(i));
    }
    let suffix = format!(".{}", kind.extension());
    let found: Vec<usize> = (0..names.len())
        .filter(|&i| {
            let n = names[i].as_ref();
            let lower = n.to_ascii_lowercase();
            !n.starts_with('.') && lower.ends_with(&suffix) && lower != EXPERIMENT_FILE
        })
        .collect();
    match found.len() {
        0 => Ok(None),
        1 => Ok(Some(found[0])),
        _ => {
            let mut c: Vec<String> = found
                .iter()
                .map(|&i| names[i].as_ref().to_string())
                .collect();
            c.sort();
            Err(c)
        }
    }
}

/// Whether `text` reads as an environment file: a JSON object with one of the paper's sections, the
/// `"environment"` wrapper or a `"simulation"` block at the top (used to tell environments from trees and
/// recordings among files opened together in the browser).
pub fn looks_like_environment(text: &str) -> bool {
    match serde_json::from_str::<serde_json::Value>(text) {
        Ok(serde_json::Value::Object(m)) => {
            m.contains_key(ENVIRONMENT_KEY)
                || m.contains_key(SIMULATION_KEY)
                || SECTIONS.iter().any(|k| m.contains_key(*k))
        }
        _ => false,
    }
}

/// Where a scene folder's environment and node definitions are.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SceneFiles {
    /// The environment JSON.
    pub environment: std::path::PathBuf,
    /// The node-definition JSON5.
    pub actions: std::path::PathBuf,
}

/// Finds a scene folder's two files ([`pick_scene_file`] over the folder's top-level files). A folder that
/// cannot be listed gives the usual names, so reading them reports the folder's problem.
#[cfg(not(target_arch = "wasm32"))]
pub fn find_scene_files(dir: impl AsRef<std::path::Path>) -> Result<SceneFiles, SceneError> {
    let dir = dir.as_ref();
    let listed: Option<Vec<String>> = std::fs::read_dir(dir).ok().map(|entries| {
        entries
            .flatten()
            .filter(|e| e.path().is_file())
            .filter_map(|e| e.file_name().to_str().map(str::to_string))
            .collect()
    });
    let find = |kind: SceneFileKind| -> Result<std::path::PathBuf, SceneError> {
        let preferred = dir.join(kind.preferred());
        let Some(names) = &listed else {
            return Ok(preferred);
        };
        match pick_scene_file(names, kind) {
            Ok(Some(i)) => Ok(dir.join(&names[i])),
            Ok(None) => Err(SceneError::Io {
                path: preferred.display().to_string(),
                message: format!(
                    "no such file, and the folder has no other *.{} file to use as its {}",
                    kind.extension(),
                    kind.what()
                ),
            }),
            Err(candidates) => Err(SceneError::Ambiguous {
                dir: dir.display().to_string(),
                what: kind.what().to_string(),
                candidates,
            }),
        }
    };
    Ok(SceneFiles {
        environment: find(SceneFileKind::Environment)?,
        actions: find(SceneFileKind::Actions)?,
    })
}

/// A scene: its environment, the robot's action definitions, and its trees.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// The scene's name (its folder name when loaded from disk).
    pub name: String,
    /// The environment file.
    pub environment: Environment,
    /// The action and condition definitions.
    pub actions: ActionSet,
    /// The trees in `trees/`, sorted by name.
    pub trees: Vec<TreeFile>,
}

impl Scene {
    /// Builds a scene from the texts of its environment and action files (no filesystem; works on wasm).
    pub fn from_strs(
        name: &str,
        environment_json: &str,
        actions_json5: &str,
    ) -> Result<Scene, SceneError> {
        let environment =
            Environment::from_json_str(environment_json).map_err(|error| SceneError::Parse {
                file: Some("environment.json".into()),
                error,
            })?;
        let actions = ActionSet::from_json5(actions_json5).map_err(|error| SceneError::Parse {
            file: Some("actions.json5".into()),
            error,
        })?;
        Ok(Scene {
            name: name.to_string(),
            environment,
            actions,
            trees: Vec::new(),
        })
    }

    /// Loads a scene folder: its environment and node-definition files ([`find_scene_files`]) and every
    /// `trees/*.mdsl` (the trees folder is optional).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn load_dir(dir: impl AsRef<std::path::Path>) -> Result<Scene, SceneError> {
        let dir = dir.as_ref();
        let read = |p: std::path::PathBuf| {
            fsio::read_text(&p).map_err(|e| SceneError::Io {
                path: p.display().to_string(),
                message: e.to_string(),
            })
        };
        let files = find_scene_files(dir)?;
        let (env_path, act_path) = (files.environment, files.actions);
        let environment =
            Environment::from_json_str(&read(env_path.clone())?).map_err(|error| {
                SceneError::Parse {
                    file: Some(env_path.display().to_string()),
                    error,
                }
            })?;
        let actions =
            ActionSet::from_json5(&read(act_path.clone())?).map_err(|error| SceneError::Parse {
                file: Some(act_path.display().to_string()),
                error,
            })?;
        let mut trees = Vec::new();
        let tree_dir = dir.join("trees");
        if tree_dir.is_dir() {
            let entries = std::fs::read_dir(&tree_dir).map_err(|e| SceneError::Io {
                path: tree_dir.display().to_string(),
                message: e.to_string(),
            })?;
            for entry in entries.flatten() {
                let p = entry.path();
                if p.extension().is_some_and(|x| x == "mdsl") {
                    let name = p
                        .file_stem()
                        .map(|s| s.to_string_lossy().into_owned())
                        .unwrap_or_default();
                    trees.push(TreeFile {
                        name,
                        text: read(p)?,
                    });
                }
            }
        }
        trees.sort_by(|a, b| a.name.cmp(&b.name));
        let name = dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        Ok(Scene {
            name,
            environment,
            actions,
            trees,
        })
    }

    /// The tree file named `name` (without `.mdsl`).
    pub fn tree(&self, name: &str) -> Option<&TreeFile> {
        self.trees.iter().find(|t| t.name == name)
    }
}

#[cfg(not(target_arch = "wasm32"))]
impl Environment {
    /// Reads an environment file from disk.
    pub fn load(path: impl AsRef<std::path::Path>) -> Result<Environment, SceneError> {
        let path = path.as_ref();
        let text = fsio::read_text(path).map_err(|e| SceneError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Environment::from_json_str(&text).map_err(|error| SceneError::Parse {
            file: Some(path.display().to_string()),
            error,
        })
    }

    /// Writes the environment to disk atomically (see [`write_atomic`]).
    pub fn save(&self, path: impl AsRef<std::path::Path>) -> Result<(), SceneError> {
        let path = path.as_ref();
        write_atomic(path, self.to_json_string().as_bytes()).map_err(|e| SceneError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })
    }
}
