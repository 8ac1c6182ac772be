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
//! Parsing works from `&str` everywhere (so the core builds for `wasm32-unknown-unknown`); only
//! [`Scene::load_dir`], [`Environment::load`] and [`Environment::save`] touch the filesystem, natively.

mod edit;
mod environment;
#[cfg(not(target_arch = "wasm32"))]
mod fsio;
mod json;
mod names;
mod relation;
mod simulation;
mod validate;

pub use edit::*;
pub use environment::{
    AssetList, Catalog, Environment, Location, Metadata, RelationList, Situation, ENVIRONMENT_KEY,
    SECTIONS, SIMULATION_KEY,
};
#[cfg(not(target_arch = "wasm32"))]
pub use fsio::write_atomic;
pub use json::{is_unit, normalize, quat_norm, same_meaning, JsonPath, UNIT_TOLERANCE};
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

    /// Loads a scene folder: `environment.json`, `actions.json5` and every `trees/*.mdsl` (the trees
    /// folder is optional).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn load_dir(dir: impl AsRef<std::path::Path>) -> Result<Scene, SceneError> {
        let dir = dir.as_ref();
        let read = |p: std::path::PathBuf| {
            fsio::read_text(&p).map_err(|e| SceneError::Io {
                path: p.display().to_string(),
                message: e.to_string(),
            })
        };
        let env_path = dir.join("environment.json");
        let act_path = dir.join("actions.json5");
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
