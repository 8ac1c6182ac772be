//! The planning conversation and the visual checks a VLM answers during a run, without any UI: the chat's
//! lines, the model settings (the key lives in memory only), the call in flight, the versions of the
//! tree. Model calls and renders run off the UI thread; [`super::AppCore::poll`] takes their results in.

mod plan;
mod visual;

pub use crate::model::ProviderKind;
pub use plan::DEMO_RECORDING;
#[cfg(not(target_arch = "wasm32"))]
pub use visual::start_on_worker;
pub use visual::VisualJob;

use crate::model::{Call, Endpoint, Provider, ProviderSpec, Recording, RecordingProvider};
use crate::planner::{Conversation, ConversationData, Settings};
use serde::{Deserialize, Serialize};
use std::sync::{Arc, Mutex};

/// One line of the chat as shown (and kept in the session; images are not kept).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Entry {
    /// What the user sent.
    User(String),
    /// The model's reply text.
    Model(String),
    /// A reply became tree version `version` (1-based in the display).
    Accepted {
        /// Index into the conversation's versions.
        version: usize,
        /// Verifier warnings, one per line.
        warnings: String,
    },
    /// A reply gave no usable tree; the tree stayed.
    Rejected(String),
    /// A reply compiled into a tree the verifier found errors in: shown with its findings and a
    /// "Load anyway" button that makes it a version marked unverified (the paper keeps a human in the
    /// loop instead of throwing the tree away).
    Unverified {
        /// The user's text of the turn.
        instruction: String,
        /// The model's reply.
        reply: String,
        /// The compiled tree, canonical MDSL.
        mdsl: String,
        /// The verifier's findings, one per line.
        findings: String,
        /// Index into the conversation's versions once loaded.
        version: Option<usize>,
    },
    /// A call failed.
    Error(String),
    /// A note from the app.
    Info(String),
    /// A visual check the model answered during a run.
    Visual {
        /// The node's text.
        question: String,
        /// `yes`, `no` or `cannot judge`.
        answer: String,
        /// The model's reason.
        reason: String,
        /// Index into [`ChatState::images`] of the image sent, while the app runs.
        #[serde(skip)]
        image: Option<usize>,
    },
}

/// The model settings kept in the session: everything but the key.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ModelSettings {
    /// Which provider.
    pub provider: ProviderKind,
    /// Base URL of the OpenAI-compatible server.
    pub base_url: String,
    /// Model name.
    pub model: String,
    /// The planner's settings (retries, automatic feedback and its rounds, temperature and top_p).
    pub planner: Settings,
    /// Stream replies token by token.
    pub stream: bool,
    /// Read the prose of the model's replies aloud (off by default).
    pub read_aloud: bool,
    /// Most visual checks the model answers in one run (a model that never says yes stops here).
    pub max_model_calls: u64,
    /// A prompt folder to read instead of the default ones (this project's layout or the paper's
    /// published one); empty: `BT_BUILDER_PROMPTS`, `./prompts`, else the built-in set.
    pub prompts_dir: String,
}

impl Default for ModelSettings {
    fn default() -> Self {
        let e = Endpoint::from_env();
        ModelSettings {
            provider: ProviderKind::OpenAi,
            base_url: e.base_url,
            model: e.model,
            planner: Settings::default(),
            stream: true,
            read_aloud: false,
            max_model_calls: crate::sim::Limits::default().max_model_calls,
            prompts_dir: String::new(),
        }
    }
}

/// What the chat keeps in the session file.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct ChatSession {
    /// The model settings (no key).
    pub settings: ModelSettings,
    /// The lines shown.
    pub entries: Vec<Entry>,
    /// The planning conversation (history and versions).
    pub conversation: Option<ConversationData>,
}

/// The chat's state.
pub struct ChatState {
    /// Settings kept in the session.
    pub settings: ModelSettings,
    /// The API key typed in Settings: memory only, never saved. Empty: `OPENAI_API_KEY` is used.
    pub api_key: String,
    /// The lines shown.
    pub entries: Vec<Entry>,
    /// PNG images of visual checks, for the entries that show them.
    pub images: Vec<Vec<u8>>,
    pub(in crate::appcore) conversation: Option<Conversation>,
    pub(in crate::appcore) restored: Option<ConversationData>,
    pub(in crate::appcore) call: Option<Call>,
    /// The reply streamed so far by the call in flight.
    pub streaming: String,
    /// What the call in flight is doing, for the panel.
    pub status: String,
    pub(in crate::appcore) visual: Option<VisualJob>,
    /// Why the last visual check could not be evaluated; the run waits until the user retries.
    pub visual_error: Option<String>,
    /// Prompt files opened in the page (the browser has no folders): file name -> text, in either
    /// layout; they replace the prompt folder while set. Memory only.
    pub prompt_files: Option<std::collections::BTreeMap<String, String>>,
    /// The prompt folder setting as last applied.
    pub prompts_applied: String,
    pub(in crate::appcore) replay: Option<(String, Arc<Provider>)>,
    /// The first-launch demo waits for the first poll.
    pub(in crate::appcore) demo_pending: bool,
    /// The call in flight replays the first-launch demo (its end says how to go on).
    pub(in crate::appcore) demo_call: bool,
    /// While recording: every successful exchange (requests without credentials), to save for replay.
    pub(in crate::appcore) record: Option<Arc<Mutex<Recording>>>,
}

impl ChatState {
    /// A chat restored from the session (or empty).
    pub fn new(session: Option<ChatSession>) -> ChatState {
        let s = session.unwrap_or_default();
        ChatState {
            settings: s.settings,
            api_key: String::new(),
            entries: s.entries,
            images: Vec::new(),
            conversation: None,
            restored: s.conversation,
            call: None,
            streaming: String::new(),
            status: String::new(),
            visual: None,
            visual_error: None,
            prompt_files: None,
            prompts_applied: String::new(),
            replay: None,
            demo_pending: false,
            demo_call: false,
            record: None,
        }
    }

    /// What goes into the session file.
    pub fn session(&self) -> ChatSession {
        ChatSession {
            settings: self.settings.clone(),
            entries: self.entries.clone(),
            conversation: self
                .conversation
                .as_ref()
                .map(|c| c.data().clone())
                .or_else(|| self.restored.clone()),
        }
    }

    /// The provider the settings describe (wrapped in a recorder while recording).
    pub fn provider(&mut self) -> Result<Arc<Provider>, String> {
        let inner = self.bare_provider()?;
        Ok(match &self.record {
            Some(log) => Arc::new(Provider::Recording(RecordingProvider::new(
                inner,
                log.clone(),
            ))),
            None => inner,
        })
    }

    /// Starts recording the exchanges (or stops and forgets them).
    pub fn set_recording(&mut self, on: bool) {
        self.record = on.then(|| {
            Arc::new(Mutex::new(Recording::new(format!(
                "recorded by the BT Builder app from {} at {}; requests without credentials",
                self.settings.model, self.settings.base_url
            ))))
        });
    }

    /// The exchanges recorded so far.
    pub fn recording(&self) -> Option<Recording> {
        self.record
            .as_ref()
            .and_then(|l| l.lock().ok().map(|r| r.clone()))
    }

    /// Whether a planning call is in flight.
    pub fn busy(&self) -> bool {
        self.call.is_some()
    }

    /// The provider the settings describe, without the recorder (voice uses it too).
    pub fn bare_provider(&mut self) -> Result<Arc<Provider>, String> {
        let spec = self.settings.provider_spec();
        if let ProviderKind::Replay(file) = &spec.kind {
            if let Some((f, p)) = &self.replay {
                if f == file {
                    return Ok(p.clone());
                }
            }
        }
        let p = Arc::new(spec.build(&self.api_key)?);
        if let ProviderKind::Replay(file) = &spec.kind {
            self.replay = Some((file.clone(), p.clone()));
        }
        Ok(p)
    }

    /// Forgets a cached replay provider (the recording file setting changed).
    pub fn forget_replay(&mut self) {
        self.replay = None;
    }

    /// Which tree versions are marked unverified (loaded anyway despite verifier errors), in order.
    pub fn versions_unverified(&self) -> Vec<bool> {
        let versions = match &self.conversation {
            Some(c) => c.versions(),
            None => match &self.restored {
                Some(d) => &d.versions[..],
                None => &[],
            },
        };
        versions.iter().map(|v| v.unverified).collect()
    }

    /// The MDSL text of tree version `i`.
    pub fn version_text(&self, i: usize) -> Option<String> {
        match &self.conversation {
            Some(c) => c.versions().get(i).map(|v| v.mdsl.clone()),
            None => self
                .restored
                .as_ref()
                .and_then(|d| d.versions.get(i).map(|v| v.mdsl.clone())),
        }
    }
}

impl ModelSettings {
    /// The provider these settings describe (for the one provider factory, [`ProviderSpec::build`]).
    pub fn provider_spec(&self) -> ProviderSpec {
        ProviderSpec {
            kind: self.provider.clone(),
            base_url: self.base_url.clone(),
            model: self.model.clone(),
        }
    }

    /// One line saying who answers, for the chat panel.
    pub fn describe(&self) -> String {
        match &self.provider {
            ProviderKind::OpenAi => format!("{} at {}", self.model, self.base_url),
            ProviderKind::Replay(f) => format!("replay of {f}"),
        }
    }
}
