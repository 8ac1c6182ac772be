//! Recording model exchanges and replaying them: demos, tests and the web build work without a network or
//! a key, and a session with a real model can be kept and shown again.
//!
//! A [`Recording`] is JSON: a `note` (say there whether a real model produced it) and the `exchanges`, each
//! the request as sent (messages, temperature, max tokens: there is no key in a request) and the reply.
//! Long image data URLs are replaced by a short stand-in (`data:image/png;base64,<omitted N bytes>`) when
//! exchanges are recorded and when a recording is written: camera images would make files of megabytes,
//! and the replay matches on text only.

use super::call::{CallEvent, Provider};
use super::types::{ChatReply, ChatRequest, ModelError, Part, Role};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::sync::{Arc, Mutex, MutexGuard};

/// One recorded request and its reply.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Exchange {
    /// The request as sent (images possibly shortened).
    pub request: ChatRequest,
    /// The reply received.
    pub reply: ChatReply,
}

/// A file of recorded exchanges.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Recording {
    /// Where the recording comes from; files not produced by a real model say so here.
    #[serde(default)]
    pub note: String,
    /// The exchanges in the order they happened.
    #[serde(default)]
    pub exchanges: Vec<Exchange>,
}

/// Image URLs longer than this are shortened in recordings.
const LONG_URL: usize = 200;

/// The stand-in for a long image URL: a data URL keeps its media type and says how many bytes it held.
fn shorten_url(url: &str) -> Option<String> {
    if url.len() <= LONG_URL || url.contains("<omitted ") {
        return None;
    }
    if let Some(rest) = url.strip_prefix("data:") {
        if let Some((head, payload)) = rest.split_once(',') {
            let bytes = if head.ends_with(";base64") {
                let pad = payload.bytes().rev().take_while(|&b| b == b'=').count();
                (payload.len() / 4 * 3 + payload.len() % 4 * 3 / 4).saturating_sub(pad.min(2))
            } else {
                payload.len()
            };
            return Some(format!("data:{head},<omitted {bytes} bytes>"));
        }
    }
    None
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// The text a replay matches on: the last user message's text parts, trimmed (images ignored).
pub fn replay_key(req: &ChatRequest) -> String {
    req.messages
        .iter()
        .rev()
        .find(|m| m.role == Role::User)
        .map(|m| m.joined_text().trim().to_string())
        .unwrap_or_default()
}

impl Recording {
    /// An empty recording with a note.
    pub fn new(note: impl Into<String>) -> Recording {
        Recording {
            note: note.into(),
            exchanges: Vec::new(),
        }
    }

    /// Replaces long image data URLs by their short stand-in (see the module docs).
    pub fn shorten_images(&mut self) {
        for ex in &mut self.exchanges {
            shorten_request_images(&mut ex.request);
        }
    }

    /// Reads a recording from JSON.
    pub fn from_json_str(text: &str) -> Result<Recording, ModelError> {
        serde_json::from_str(text)
            .map_err(|e| ModelError::Replay(format!("not a recording of model exchanges: {e}")))
    }

    /// The recording as pretty JSON, long images shortened.
    pub fn to_json_string(&self) -> String {
        let mut r = self.clone();
        r.shorten_images();
        serde_json::to_string_pretty(&r).unwrap_or_else(|_| "{}".into()) + "\n"
    }

    /// Reads a recording file.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn load(path: impl AsRef<std::path::Path>) -> Result<Recording, ModelError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| {
            ModelError::Replay(format!("cannot read the recording {}: {e}", path.display()))
        })?;
        Recording::from_json_str(&text).map_err(|e| match e {
            ModelError::Replay(m) => ModelError::Replay(format!("{}: {m}", path.display())),
            other => other,
        })
    }

    /// Writes the recording atomically (see [`crate::scene::write_atomic`]).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn save(&self, path: impl AsRef<std::path::Path>) -> Result<(), ModelError> {
        let path = path.as_ref();
        crate::scene::write_atomic(path, self.to_json_string().as_bytes()).map_err(|e| {
            ModelError::Replay(format!(
                "cannot write the recording {}: {e}",
                path.display()
            ))
        })
    }
}

fn shorten_request_images(req: &mut ChatRequest) {
    for m in &mut req.messages {
        for p in &mut m.parts {
            if let Part::Image { url } = p {
                if let Some(s) = shorten_url(url) {
                    *url = s;
                }
            }
        }
    }
}

/// Answers requests from a [`Recording`]: the recorded reply whose request's [`replay_key`] equals this
/// one's; several such replies are served in recorded order, the last one repeating once all were served.
#[derive(Debug)]
pub struct ReplayProvider {
    recording: Recording,
    /// How many times each key was served.
    served: Mutex<HashMap<String, usize>>,
}

impl ReplayProvider {
    /// A replay of `recording`.
    pub fn new(recording: Recording) -> ReplayProvider {
        ReplayProvider {
            recording,
            served: Mutex::new(HashMap::new()),
        }
    }

    /// The recording replayed.
    pub fn recording(&self) -> &Recording {
        &self.recording
    }

    /// Starts every request's sequence over.
    pub fn rewind(&self) {
        lock(&self.served).clear();
    }

    /// The recorded reply for `req`. With `stream`, its text is also given as a few deltas.
    pub fn chat(
        &self,
        req: &ChatRequest,
        stream: bool,
        on_event: &mut dyn FnMut(CallEvent),
    ) -> Result<ChatReply, ModelError> {
        let key = replay_key(req);
        let matches: Vec<&Exchange> = self
            .recording
            .exchanges
            .iter()
            .filter(|e| replay_key(&e.request) == key)
            .collect();
        let Some(last) = matches.last() else {
            let words: Vec<&str> = key.split_whitespace().collect();
            let mut first = words.iter().take(8).copied().collect::<Vec<_>>().join(" ");
            if words.len() > 8 {
                first.push_str(" …");
            }
            let n = self.recording.exchanges.len();
            return Err(ModelError::Replay(format!(
                "no recorded reply for \"{first}\" (the recording has {n} exchange{})",
                if n == 1 { "" } else { "s" }
            )));
        };
        let reply = {
            let mut served = lock(&self.served);
            let count = served.entry(key).or_insert(0);
            let pick = matches.get(*count).unwrap_or(last);
            *count += 1;
            pick.reply.clone()
        };
        if stream {
            for piece in split_deltas(&reply.text, 4) {
                on_event(CallEvent::Delta(piece));
            }
        }
        Ok(reply)
    }
}

/// `text` in at most `n` pieces of about equal length, cut after whitespace where possible.
fn split_deltas(text: &str, n: usize) -> Vec<String> {
    let chars: Vec<char> = text.chars().collect();
    if chars.is_empty() {
        return Vec::new();
    }
    let size = chars.len().div_ceil(n.max(1)).max(1);
    let mut out = Vec::new();
    let mut start = 0;
    while start < chars.len() {
        let mut end = (start + size).min(chars.len());
        // Move the cut to just after the next whitespace, if one is near.
        if let Some(off) = chars[end..]
            .iter()
            .take(size / 2 + 1)
            .position(|c| c.is_whitespace())
        {
            end += off + 1;
        }
        out.push(chars[start..end].iter().collect());
        start = end;
    }
    out
}

/// A provider that passes requests to another and records every successful exchange in a shared log.
#[derive(Debug)]
pub struct RecordingProvider {
    inner: Arc<Provider>,
    log: Arc<Mutex<Recording>>,
}

impl RecordingProvider {
    /// Records `inner`'s exchanges into `log` (appended to whatever it holds).
    pub fn new(inner: Arc<Provider>, log: Arc<Mutex<Recording>>) -> RecordingProvider {
        RecordingProvider { inner, log }
    }

    /// The provider that answers.
    pub fn inner(&self) -> &Provider {
        &self.inner
    }

    /// The shared log (save it with `log.lock().save(path)`).
    pub fn log(&self) -> Arc<Mutex<Recording>> {
        self.log.clone()
    }

    /// A copy of the exchanges recorded so far.
    pub fn snapshot(&self) -> Recording {
        lock(&self.log).clone()
    }

    /// Asks the inner provider and records the exchange when it succeeds.
    pub async fn chat(
        &self,
        req: &ChatRequest,
        stream: bool,
        on_event: &mut dyn FnMut(CallEvent),
    ) -> Result<ChatReply, ModelError> {
        let reply = Box::pin(self.inner.chat(req, stream, on_event)).await?;
        let mut request = req.clone();
        shorten_request_images(&mut request);
        lock(&self.log).exchanges.push(Exchange {
            request,
            reply: reply.clone(),
        });
        Ok(reply)
    }
}

impl Provider {
    /// A replay of `recording`.
    pub fn replay(recording: Recording) -> Provider {
        Provider::Replay(ReplayProvider::new(recording))
    }

    /// Wraps `inner` so its successful exchanges are recorded; returns the provider and the shared log.
    pub fn recording(
        inner: Arc<Provider>,
        note: impl Into<String>,
    ) -> (Provider, Arc<Mutex<Recording>>) {
        let log = Arc::new(Mutex::new(Recording::new(note)));
        (
            Provider::Recording(RecordingProvider::new(inner, log.clone())),
            log,
        )
    }
}
