//! Talking to a vision-language model: OpenAI-compatible chat completions (native and web), and the
//! recording/replay provider that serves saved replies without a network.
//!
//! - [`OpenAiClient`]: chat completions (whole or streamed as server-sent events), transcription and speech
//!   against an OpenAI-compatible or Azure OpenAI server, with a total time limit, a stall limit, bounded
//!   retries with backoff on 429/5xx/connection errors, and a reply size limit ([`ClientOptions`]).
//! - [`Provider`]: what answers requests — a client, a [`ReplayProvider`] over a [`Recording`], or a
//!   [`RecordingProvider`] that records another provider's exchanges.
//! - [`spawn`] / [`Call`]: one call in the background (a thread with a small tokio runtime natively,
//!   the browser's event loop on the web); poll it from a UI, block on it from a CLI, cancel it any time.
//!
//! Wire format decisions: a message whose only part is text is sent with a plain string `content`, every
//! other message with an array of `text` / `image_url` parts (see [`message_json`]).

mod call;
mod client;
mod replay;
mod rt;
mod settings;
mod sse;
mod types;
mod wire;

pub use call::{
    spawn, spawn_speech, spawn_transcribe, spawn_with_wake, Call, CallEvent, Provider, Wake,
};
pub use client::{ClientOptions, OpenAiClient};
pub use replay::{replay_key, Exchange, Recording, RecordingProvider, ReplayProvider};
pub use settings::{read_recording, ProviderKind, ProviderSpec};
#[cfg(target_arch = "wasm32")]
pub use settings::{recording_text, remember_opened_recording};
pub use types::{
    base64_decode, base64_encode, ApiKey, ApiKind, ChatReply, ChatRequest, Endpoint, Message,
    ModelError, Part, Role, Usage, DEFAULT_AZURE_API_VERSION, DEFAULT_BASE_URL, DEFAULT_MODEL,
};
pub use wire::{error_message, message_json, parse_completion, request_json};

/// Reads a streamed reply that arrived in `chunks`, as the client does (SSE events, then each event's
/// JSON), for the fuzz targets; not part of the public API.
#[doc(hidden)]
pub fn fuzz_stream(chunks: &[&[u8]]) -> Result<ChatReply, ModelError> {
    let mut decoder = sse::SseDecoder::new();
    let mut state = wire::StreamState::default();
    let mut events = Vec::new();
    let mut on_delta = |_: String| {};
    for chunk in chunks {
        decoder.feed(chunk, &mut events)?;
        for e in events.drain(..) {
            state.event(&e, &mut on_delta)?;
        }
        if state.done {
            return state.finish("fallback-model");
        }
    }
    let tail = decoder.finish(&mut events)?;
    for e in events.drain(..) {
        state.event(&e, &mut on_delta)?;
    }
    if let Some(t) = tail {
        let _ = state.event(&t, &mut on_delta);
    }
    state.finish("fallback-model")
}
