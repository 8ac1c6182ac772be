//! Choosing the model provider on the command line: `openai` (the environment's endpoint), or
//! `replay:FILE` (a recording, no network), optionally recorded to a file.

use crate::model::{Provider, ProviderSpec, Recording};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// A provider with the recording log to save when the command ends, if `--record` was given.
pub struct Chosen {
    /// What answers requests.
    pub provider: Arc<Provider>,
    /// The exchanges recorded so far, and where to save them.
    pub record: Option<(Arc<Mutex<Recording>>, PathBuf)>,
    /// The model's name, for tables and traces.
    pub model: String,
}

/// Resolves `--provider`: absent means `openai` when `OPENAI_API_KEY` or `OPENAI_BASE_URL` is set, else an
/// error that says how to choose one.
pub fn choose(spec: Option<&str>, record: Option<&Path>) -> Result<Chosen, String> {
    let env_set = |k: &str| std::env::var(k).is_ok_and(|v| !v.trim().is_empty());
    let spec = match spec {
        Some(s) => s.to_string(),
        None if env_set("OPENAI_API_KEY") || env_set("OPENAI_BASE_URL") => "openai".into(),
        None => {
            return Err("no model provider: set OPENAI_API_KEY (and OPENAI_BASE_URL for another \
                        OpenAI-compatible server), or pass --provider replay:FILE to serve a recording"
                .into())
        }
    };
    let spec = ProviderSpec::parse(&spec)?;
    let model = spec.model_name();
    let inner = spec.build("")?;
    let inner = Arc::new(inner);
    Ok(match record {
        Some(path) => {
            let (p, log) = Provider::recording(
                inner,
                format!("recorded by bt-builder from {model}; requests without credentials"),
            );
            Chosen {
                provider: Arc::new(p),
                record: Some((log, path.to_path_buf())),
                model,
            }
        }
        None => Chosen {
            provider: inner,
            record: None,
            model,
        },
    })
}

impl Chosen {
    /// Saves the recording, if one was asked for; the message says where or why not.
    pub fn save_recording(&self) -> Result<Option<String>, String> {
        let Some((log, path)) = &self.record else {
            return Ok(None);
        };
        let rec = log.lock().map_err(|_| "the recording was lost")?.clone();
        rec.save(path)
            .map_err(|e| format!("{}: cannot save the recording: {e}", path.display()))?;
        Ok(Some(format!(
            "recorded {} exchange(s) to {}",
            rec.exchanges.len(),
            path.display()
        )))
    }
}
