//! The scenes and model recordings built into the program (the files of `scenes/`, embedded at build
//! time): the one factory of built-in scenes for the app, the browser build and the command line, so the
//! cafe demo opens anywhere, with no files around it.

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
        environment: include_str!("../../scenes/cafe/environment.json"),
        actions: include_str!("../../scenes/cafe/actions.json5"),
        trees: &[(
            "clear_cups",
            include_str!("../../scenes/cafe/trees/clear_cups.mdsl"),
        )],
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
pub fn builtin_scene_at(dir: &std::path::Path) -> Option<&'static BuiltinScene> {
    builtin_scene(dir.file_name()?.to_str()?)
}

impl BuiltinScene {
    /// The scene with its trees.
    pub fn scene(&self) -> Result<super::Scene, String> {
        let mut s = super::Scene::from_strs(self.name, self.environment, self.actions)
            .map_err(|e| format!("built-in scene {}: {e}", self.name))?;
        s.trees = self
            .trees
            .iter()
            .map(|(name, text)| super::TreeFile {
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

/// The cafe demo the app opens on.
pub fn demo_scene() -> super::Scene {
    BUILTIN_SCENES[0]
        .scene()
        .expect("the built-in demo scene is valid (tests load it)")
}

/// A built-in scene by the name or folder a user gives (`cafe`, `scenes/cafe`, `./scenes/cafe/`).
pub fn scene_named(name_or_dir: &str) -> Option<&'static BuiltinScene> {
    let t = name_or_dir.trim().trim_end_matches('/');
    builtin_scene(t).or_else(|| builtin_scene_at(std::path::Path::new(t)))
}

/// The action sets a new scene can start with (`assets/actions/*.json5`), by name.
pub const ACTION_SETS: &[(&str, &str)] = &[(
    "cafe_general",
    include_str!("../../assets/actions/cafe_general.json5"),
)];

/// The text of action set `name` of [`ACTION_SETS`].
pub fn action_set_text(name: &str) -> Option<&'static str> {
    ACTION_SETS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
}

/// A new empty scene named `name` (File > New scene): the floor, the robot at its first location,
/// nothing else ([`super::new_scene_environment`]), with action set `action_set` of [`ACTION_SETS`].
pub fn new_scene(name: &str, action_set: &str) -> Result<super::Scene, String> {
    let actions = action_set_text(action_set).ok_or_else(|| {
        format!(
            "no action set '{action_set}' (there are: {})",
            ACTION_SETS
                .iter()
                .map(|(n, _)| *n)
                .collect::<Vec<_>>()
                .join(", ")
        )
    })?;
    let env = super::new_scene_environment()?;
    super::Scene::from_strs(name, &env.to_json_string(), actions)
        .map_err(|e| format!("new scene: {e}"))
}

/// Writes a new empty scene into folder `dir` (created when missing): `environment.json` and
/// `actions.json5` (a copy of action set `action_set`), each atomically, and an empty `trees/`. Refuses a
/// folder that already holds either file, so nothing is overwritten.
#[cfg(not(target_arch = "wasm32"))]
pub fn write_new_scene(dir: &std::path::Path, action_set: &str) -> Result<super::Scene, String> {
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "new_scene".into());
    let scene = new_scene(&name, action_set)?;
    let env_path = dir.join(super::ENVIRONMENT_FILE);
    let act_path = dir.join(super::ACTIONS_FILE);
    for p in [&env_path, &act_path] {
        if p.exists() {
            return Err(format!(
                "{} already exists; choose an empty folder for a new scene",
                p.display()
            ));
        }
    }
    std::fs::create_dir_all(dir.join("trees"))
        .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let actions = action_set_text(action_set).unwrap_or_default();
    super::write_atomic(&env_path, scene.environment.to_json_string().as_bytes())
        .map_err(|e| format!("cannot write {}: {e}", env_path.display()))?;
    super::write_atomic(&act_path, actions.as_bytes())
        .map_err(|e| format!("cannot write {}: {e}", act_path.display()))?;
    Ok(scene)
}
