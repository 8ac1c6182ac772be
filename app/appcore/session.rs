//! The autosaved session: what was open and the unsaved tree text, restored on the next launch.
//!
//! Written atomically (temp file, fsync, rename) a few seconds after each change, so a crash or a kill
//! loses at most those seconds. No secrets are ever part of it.

use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// What the session file holds.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Session {
    /// The scene folder, when one from disk was open (`None` for the built-in demo).
    pub scene_dir: Option<PathBuf>,
    /// The tree text as it was, saved or not.
    pub tree_text: Option<String>,
    /// The tree's file, if it has one.
    pub tree_path: Option<PathBuf>,
    /// Recently opened files, newest first.
    #[serde(default)]
    pub recent: Vec<PathBuf>,
    /// Run settings.
    #[serde(default)]
    pub seed: u64,
    /// Playback speed.
    #[serde(default = "default_speed")]
    pub speed: f32,
    /// Misjudgement rate (0 = ground truth).
    #[serde(default)]
    pub misjudge: f64,
    /// The chat: model settings (never the key), the lines shown, the conversation and its versions.
    #[serde(default)]
    pub chat: Option<super::ChatSession>,
    /// Visual checks are answered by the VLM.
    #[serde(default)]
    pub use_vlm: bool,
    /// The environment JSON as edited in the app (scene form, raw JSON, the 3D view), when it differs
    /// from the scene's files; restored over them on the next launch.
    #[serde(default)]
    pub environment: Option<String>,
}

fn default_speed() -> f32 {
    4.0
}

/// Where the session lives: `$BT_BUILDER_SESSION`, else `$XDG_DATA_HOME/bt-builder/session.json`, else
/// `~/.local/share/bt-builder/session.json`.
#[cfg(not(target_arch = "wasm32"))]
pub fn path() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("BT_BUILDER_SESSION") {
        return Some(PathBuf::from(p));
    }
    let base = std::env::var_os("XDG_DATA_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".local/share")))?;
    Some(base.join("bt-builder").join("session.json"))
}

/// Reads the session; a missing or unreadable file gives none (and says why on stderr when unreadable).
#[cfg(not(target_arch = "wasm32"))]
pub fn load() -> Option<Session> {
    let p = path()?;
    let text = std::fs::read_to_string(&p).ok()?;
    match serde_json::from_str(&text) {
        Ok(s) => Some(s),
        Err(e) => {
            eprintln!("{}: ignoring the session file: {e}", p.display());
            None
        }
    }
}

/// Writes the session atomically.
#[cfg(not(target_arch = "wasm32"))]
pub fn save(s: &Session) -> Result<(), String> {
    let p = path().ok_or("no place for the session file (HOME is not set)")?;
    if let Some(dir) = p.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let text = serde_json::to_string_pretty(s).map_err(|e| e.to_string())?;
    crate::scene::write_atomic(&p, text.as_bytes()).map_err(|e| format!("{}: {e}", p.display()))
}

/// Where the browser build keeps the session: this key of the page's `localStorage` (the API key is never
/// part of a session; the browser build keeps it in `sessionStorage` only).
#[cfg(target_arch = "wasm32")]
pub const WEB_STORAGE_KEY: &str = "bt-builder.session";

#[cfg(target_arch = "wasm32")]
fn local_storage() -> Option<web_sys::Storage> {
    web_sys::window()?.local_storage().ok()?
}

/// On the web: reads the session from `localStorage`; none when absent or unreadable.
#[cfg(target_arch = "wasm32")]
pub fn load() -> Option<Session> {
    let text = local_storage()?.get_item(WEB_STORAGE_KEY).ok()??;
    serde_json::from_str(&text).ok()
}

/// On the web: writes the session to `localStorage`.
#[cfg(target_arch = "wasm32")]
pub fn save(s: &Session) -> Result<(), String> {
    let text = serde_json::to_string(s).map_err(|e| e.to_string())?;
    local_storage()
        .ok_or("the browser's localStorage is not available")?
        .set_item(WEB_STORAGE_KEY, &text)
        .map_err(|_| {
            "the browser refused to store the session (storage full or disabled)".to_string()
        })
}
