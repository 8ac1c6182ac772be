//! The one factory of model providers: the CLI's `--provider`, the app's model settings and the browser's
//! handle all describe a provider as a [`ProviderSpec`] and build it here, so the key is looked up, a
//! recording is read and an Azure endpoint is recognised the same way everywhere.

#[cfg(not(target_arch = "wasm32"))]
use super::ApiKind;
use super::{ApiKey, Endpoint, Provider, Recording};
use serde::{Deserialize, Serialize};

/// Which provider answers.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub enum ProviderKind {
    /// An OpenAI-compatible server at the base URL.
    OpenAi,
    /// A recording file (no network).
    Replay(String),
}

/// A provider as settings describe it: everything but the key (which never leaves memory).
#[derive(Debug, Clone, PartialEq)]
pub struct ProviderSpec {
    /// Which provider.
    pub kind: ProviderKind,
    /// Base URL of the OpenAI-compatible server.
    pub base_url: String,
    /// Model name.
    pub model: String,
}

impl ProviderSpec {
    /// The OpenAI-compatible server the environment names (`OPENAI_BASE_URL`, `BT_BUILDER_MODEL`).
    pub fn from_env() -> ProviderSpec {
        let e = Endpoint::from_env();
        ProviderSpec {
            kind: ProviderKind::OpenAi,
            base_url: e.base_url,
            model: e.model,
        }
    }

    /// Reads a command-line spec: `openai` (the environment's server) or `replay:FILE`.
    pub fn parse(spec: &str) -> Result<ProviderSpec, String> {
        let spec = spec.trim();
        if spec == "openai" {
            Ok(ProviderSpec::from_env())
        } else if let Some(file) = spec.strip_prefix("replay:") {
            Ok(ProviderSpec {
                kind: ProviderKind::Replay(file.to_string()),
                ..ProviderSpec::from_env()
            })
        } else {
            Err(format!(
                "unknown provider '{spec}': use openai or replay:FILE"
            ))
        }
    }

    /// The model's name for tables, traces and status lines (`replay` for a recording).
    pub fn model_name(&self) -> String {
        match &self.kind {
            ProviderKind::OpenAi => self.model.clone(),
            ProviderKind::Replay(_) => "replay".into(),
        }
    }

    /// Builds the provider. `typed_key` is the key typed in the settings (memory only); when it is empty
    /// the environment's `OPENAI_API_KEY` is used. An Azure endpoint takes `OPENAI_API_VERSION` from the
    /// environment when set. A recording is read by [`read_recording`].
    pub fn build(&self, typed_key: &str) -> Result<Provider, String> {
        match &self.kind {
            ProviderKind::OpenAi => {
                let key = ApiKey::new(typed_key).or_else(|| Endpoint::from_env().api_key);
                #[cfg_attr(target_arch = "wasm32", allow(unused_mut))]
                let mut e = Endpoint::new(&self.base_url, &self.model, key);
                #[cfg(not(target_arch = "wasm32"))]
                if let (ApiKind::Azure { api_version }, Ok(v)) =
                    (&mut e.kind, std::env::var("OPENAI_API_VERSION"))
                {
                    if !v.trim().is_empty() {
                        *api_version = v.trim().to_string();
                    }
                }
                Ok(Provider::openai(e))
            }
            ProviderKind::Replay(file) => Ok(Provider::replay(read_recording(file)?)),
        }
    }
}

/// Reads a recording for the replay provider: a file natively.
#[cfg(not(target_arch = "wasm32"))]
pub fn read_recording(file: &str) -> Result<Recording, String> {
    if file.trim().is_empty() {
        return Err("no recording file is set".into());
    }
    Recording::load(file).map_err(|e| format!("{file}: {e}"))
}

#[cfg(target_arch = "wasm32")]
thread_local! {
    /// Recordings opened in this page, by file name (the browser has no files to read).
    static OPENED: std::cell::RefCell<std::collections::HashMap<String, String>> =
        std::cell::RefCell::new(std::collections::HashMap::new());
}

/// In the browser: remembers a recording opened in the page (File > Open files…, or dropped), so that
/// [`read_recording`] finds it by its file name.
#[cfg(target_arch = "wasm32")]
pub fn remember_opened_recording(name: &str, text: String) {
    OPENED.with(|o| o.borrow_mut().insert(name.trim().to_string(), text));
}

/// The text of a recording in the browser: a built-in one (`scenes/cafe/replays/clear_cups.json`), or
/// one opened in this page.
#[cfg(target_arch = "wasm32")]
pub fn recording_text(file: &str) -> Option<String> {
    if let Some(t) = crate::scene::builtin::builtin_recording(file) {
        return Some(t.to_string());
    }
    OPENED.with(|o| o.borrow().get(file.trim()).cloned())
}

/// In the browser: a built-in recording or one opened in the page.
#[cfg(target_arch = "wasm32")]
pub fn read_recording(file: &str) -> Result<Recording, String> {
    let text = recording_text(file).ok_or_else(|| {
        format!(
            "{file}: not a built-in recording and not opened in this page (File > Open files…); built in: {}",
            crate::scene::builtin::BUILTIN_RECORDINGS
                .iter()
                .map(|(p, _)| *p)
                .collect::<Vec<_>>()
                .join(", ")
        )
    })?;
    Recording::from_json_str(&text).map_err(|e| format!("{file}: {e}"))
}
