//! The HTTP client for OpenAI-compatible servers: chat completions (whole or streamed), transcription and
//! speech, with a total time limit, a stall limit, bounded retries with backoff, and a reply size limit.
//! The same code runs natively (reqwest over hyper and rustls, inside a tokio runtime) and in the browser
//! (reqwest over `fetch`).

use super::call::CallEvent;
use super::rt::{self, within};
use super::sse::SseDecoder;
use super::types::{ApiKind, ChatReply, ChatRequest, Endpoint, ModelError};
use super::wire::{self, StreamState};
use futures_util::{Stream, StreamExt};
use reqwest::header::{HeaderMap, HeaderName, HeaderValue, ACCEPT, AUTHORIZATION, CONTENT_TYPE};
use serde_json::{json, Value};
use std::fmt;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

/// Limits and retry policy of a client. The defaults suit a real model server; tests shorten them.
#[derive(Debug, Clone, PartialEq)]
pub struct ClientOptions {
    /// The longest a whole call may take, retries and their waits included (default 120 s).
    pub total_timeout: Duration,
    /// The longest the server may go silent once its reply has started (default 30 s). Waiting for the
    /// reply to start is bounded by the total limit only: a non-streamed reply starts when it is complete.
    pub stall_timeout: Duration,
    /// Attempts per call, the first included (default 3; 0 counts as 1).
    pub max_attempts: u32,
    /// The wait before the first retry; it doubles with each further retry, plus up to 50 % jitter
    /// (default 1 s).
    pub backoff: Duration,
    /// The longest wait before a retry, also capping a server's `Retry-After` (default 20 s).
    pub max_wait: Duration,
    /// The largest chat or transcription reply body read, in bytes (default 4 MiB).
    pub max_reply_bytes: usize,
    /// The largest speech (audio) reply body read, in bytes (default 32 MiB).
    pub max_audio_bytes: usize,
    /// Seed of the jitter sequence, so tests can make waits reproducible.
    pub jitter_seed: u64,
}

impl Default for ClientOptions {
    fn default() -> ClientOptions {
        use std::hash::{BuildHasher, Hasher};
        ClientOptions {
            total_timeout: Duration::from_secs(120),
            stall_timeout: Duration::from_secs(30),
            max_attempts: 3,
            backoff: Duration::from_secs(1),
            max_wait: Duration::from_secs(20),
            max_reply_bytes: 4 * 1024 * 1024,
            max_audio_bytes: 32 * 1024 * 1024,
            jitter_seed: std::collections::hash_map::RandomState::new()
                .build_hasher()
                .finish(),
        }
    }
}

/// A client for one OpenAI-compatible (or Azure OpenAI) endpoint. Cheap to share: calls only read it.
pub struct OpenAiClient {
    endpoint: Endpoint,
    options: ClientOptions,
    /// The HTTP client, or why it could not be set up (reported by every call instead of panicking).
    http: Result<reqwest::Client, String>,
    /// State of the jitter sequence.
    rng: AtomicU64,
}

impl fmt::Debug for OpenAiClient {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("OpenAiClient")
            .field("endpoint", &self.endpoint)
            .field("options", &self.options)
            .finish_non_exhaustive()
    }
}

/// Installs rustls's ring crypto provider once per process (reqwest is built without a provider of its
/// own, because aws-lc-rs needs cmake). An already installed provider is kept.
#[cfg(not(target_arch = "wasm32"))]
fn install_crypto_provider() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // Deprecated only as a hint towards aws-lc-rs's post-quantum key exchange, which needs cmake here.
        #[allow(deprecated)]
        let _ = rustls::crypto::ring::default_provider().install_default();
    });
}

/// Why a body read stopped early.
enum ReadStop {
    /// No bytes within the stall limit.
    Stalled,
    /// The connection broke.
    Broken(String),
}

/// A reqwest error with its sources, which say what actually went wrong (refused, reset, DNS, TLS).
fn error_chain(e: &(dyn std::error::Error + 'static)) -> String {
    let mut out = e.to_string();
    let mut src = e.source();
    while let Some(s) = src {
        let m = s.to_string();
        if !out.contains(&m) {
            out.push_str(": ");
            out.push_str(&m);
        }
        src = s.source();
    }
    out
}

/// `300 ms`, `2 s`, `1.5 s`.
pub(crate) fn fmt_duration(d: Duration) -> String {
    let ms = d.as_millis();
    if ms < 1000 {
        format!("{ms} ms")
    } else if ms.is_multiple_of(1000) {
        format!("{} s", ms / 1000)
    } else {
        format!("{:.1} s", d.as_secs_f64())
    }
}

/// `4 MB` for whole mebibytes, else bytes.
fn fmt_bytes(n: usize) -> String {
    const MB: usize = 1024 * 1024;
    if n >= MB && n.is_multiple_of(MB) {
        format!("{} MB", n / MB)
    } else {
        format!("{n} bytes")
    }
}

fn too_large(limit: usize) -> ModelError {
    ModelError::Malformed(format!(
        "reply too large: more than {} (the reply size limit)",
        fmt_bytes(limit)
    ))
}

fn stalled(stall: Duration) -> ModelError {
    ModelError::Timeout(format!(
        "no data for {} while the reply was arriving (the stall limit)",
        fmt_duration(stall)
    ))
}

/// The server's requested wait in seconds: `retry-after-ms` or `Retry-After` in (possibly fractional)
/// seconds. The HTTP-date form is not read (the usual backoff applies then).
fn retry_after_secs(h: &HeaderMap) -> Option<f64> {
    let num = |name: &str| {
        h.get(name)
            .and_then(|v| v.to_str().ok())
            .and_then(|s| s.trim().parse::<f64>().ok())
            .filter(|s| s.is_finite() && *s >= 0.0)
    };
    num("retry-after-ms")
        .map(|ms| ms / 1000.0)
        .or_else(|| num("retry-after"))
}

/// The next chunk of a body, waiting at most `stall` for it.
async fn next_chunk<S, B>(s: &mut S, stall: Duration) -> Result<Option<B>, ReadStop>
where
    S: Stream<Item = reqwest::Result<B>> + Unpin,
{
    match within(stall, s.next()).await {
        None => Err(ReadStop::Stalled),
        Some(None) => Ok(None),
        Some(Some(Ok(b))) => Ok(Some(b)),
        Some(Some(Err(e))) => Err(ReadStop::Broken(error_chain(&e))),
    }
}

impl OpenAiClient {
    /// A client for `endpoint` with the default limits.
    pub fn new(endpoint: Endpoint) -> OpenAiClient {
        OpenAiClient::with_options(endpoint, ClientOptions::default())
    }

    /// A client for `endpoint` with the given limits.
    pub fn with_options(endpoint: Endpoint, options: ClientOptions) -> OpenAiClient {
        let http = Self::build_http(&endpoint);
        OpenAiClient {
            rng: AtomicU64::new(options.jitter_seed),
            endpoint,
            options,
            http,
        }
    }

    fn build_http(endpoint: &Endpoint) -> Result<reqwest::Client, String> {
        #[allow(unused_mut)]
        let mut b = reqwest::Client::builder();
        #[cfg(not(target_arch = "wasm32"))]
        {
            install_crypto_provider();
            b = b.connect_timeout(Duration::from_secs(20));
            // Each spawned call runs on its own short-lived runtime, and a pooled connection would belong
            // to the runtime of the call that opened it (dead once that call ends): keep none.
            b = b.pool_max_idle_per_host(0);
            if endpoint.is_local() {
                // A proxy from the environment must not capture calls to this machine's own server.
                b = b.no_proxy();
            }
            b = b.user_agent(concat!("bt-builder/", env!("CARGO_PKG_VERSION")));
        }
        #[cfg(target_arch = "wasm32")]
        let _ = endpoint;
        b.build().map_err(|e| error_chain(&e))
    }

    /// The endpoint calls go to.
    pub fn endpoint(&self) -> &Endpoint {
        &self.endpoint
    }

    /// The limits and retry policy.
    pub fn options(&self) -> &ClientOptions {
        &self.options
    }

    /// The JSON body a chat call sends (see [`super::request_json`]).
    pub fn request_json(&self, req: &ChatRequest, stream: bool) -> Value {
        wire::request_json(&self.endpoint.model, req, stream)
    }

    /// `{base}/{path}`, with `api-version` for Azure; an error for a base URL that is not http(s).
    fn url(&self, path: &str) -> Result<reqwest::Url, ModelError> {
        let base = self.endpoint.base_url.trim().trim_end_matches('/');
        let bad = |why: String| {
            ModelError::Unreachable(format!(
                "the base URL \"{}\" is not usable ({why})",
                wire::short(base, 100)
            ))
        };
        let mut url =
            reqwest::Url::parse(&format!("{base}/{path}")).map_err(|e| bad(e.to_string()))?;
        if url.scheme() != "http" && url.scheme() != "https" {
            return Err(bad("it must start with http:// or https://".into()));
        }
        if let ApiKind::Azure { api_version } = &self.endpoint.kind {
            url.query_pairs_mut()
                .append_pair("api-version", api_version);
        }
        Ok(url)
    }

    /// The authentication header: `Authorization: Bearer` (OpenAI) or `api-key` (Azure); none for a server
    /// on this machine without a key; [`ModelError::NoKey`] for any other server without one.
    fn auth(&self) -> Result<Option<(HeaderName, HeaderValue)>, ModelError> {
        let Some(key) = &self.endpoint.api_key else {
            return if self.endpoint.is_local() {
                Ok(None)
            } else {
                Err(ModelError::NoKey)
            };
        };
        let (name, value) = match self.endpoint.kind {
            ApiKind::OpenAi => (AUTHORIZATION, format!("Bearer {}", key.expose())),
            ApiKind::Azure { .. } => (HeaderName::from_static("api-key"), key.expose().to_string()),
        };
        let mut value = HeaderValue::from_str(&value).map_err(|_| {
            ModelError::Unauthorized(
                "the API key has characters that cannot be sent in an HTTP header".into(),
            )
        })?;
        value.set_sensitive(true);
        Ok(Some((name, value)))
    }

    /// A number in [0, 1) from the jitter sequence (splitmix64).
    fn jitter(&self) -> f64 {
        let mut z = self
            .rng
            .fetch_add(0x9E37_79B9_7F4A_7C15, Ordering::Relaxed)
            .wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }

    /// The wait before attempt `failed + 1`: the server's `Retry-After` when given, else exponential
    /// backoff with jitter; capped by [`ClientOptions::max_wait`].
    fn wait_before_retry(&self, failed: u32, retry_after: Option<f64>) -> Duration {
        let cap = self.options.max_wait;
        let wait = match retry_after {
            Some(s) => Duration::try_from_secs_f64(s).unwrap_or(cap),
            None => {
                let factor = 2f64.powi(failed.saturating_sub(1).min(30) as i32);
                let secs =
                    self.options.backoff.as_secs_f64() * factor * (1.0 + 0.5 * self.jitter());
                Duration::try_from_secs_f64(secs).unwrap_or(cap)
            }
        };
        wait.min(cap)
    }

    /// At most 64 KiB of an error reply's body (whatever arrived when reading stops early).
    async fn error_body(&self, resp: reqwest::Response) -> Vec<u8> {
        const LIMIT: usize = 64 * 1024;
        let mut out = Vec::new();
        let mut s = std::pin::pin!(resp.bytes_stream());
        while let Ok(Some(chunk)) = next_chunk(&mut s, self.options.stall_timeout).await {
            out.extend_from_slice(&chunk);
            if out.len() >= LIMIT {
                out.truncate(LIMIT);
                break;
            }
        }
        out
    }

    /// Sends the request `build` makes until it gets a success status: connection errors, 429 and 5xx are
    /// retried (each retry reported to `on_event`) up to [`ClientOptions::max_attempts`]; other statuses
    /// fail at once.
    async fn send(
        &self,
        build: &dyn Fn(&reqwest::Client) -> reqwest::RequestBuilder,
        on_event: &mut dyn FnMut(CallEvent),
    ) -> Result<reqwest::Response, ModelError> {
        let http = self.http.as_ref().map_err(|e| {
            ModelError::Unreachable(format!("the HTTP client could not be set up: {e}"))
        })?;
        let max = self.options.max_attempts.max(1);
        let mut attempt = 1;
        loop {
            let (err, retry_after) = match build(http).send().await {
                Err(e) => {
                    let err = ModelError::Unreachable(error_chain(&e));
                    if e.is_builder() {
                        return Err(err);
                    }
                    (err, None)
                }
                Ok(resp) => {
                    let status = resp.status();
                    if status.is_success() {
                        return Ok(resp);
                    }
                    let retry_after = retry_after_secs(resp.headers());
                    let code = status.as_u16();
                    let body = self.error_body(resp).await;
                    let message = wire::error_message(
                        &body,
                        status.canonical_reason().unwrap_or("no message"),
                    );
                    let err = match code {
                        401 | 403 => ModelError::Unauthorized(message),
                        429 => ModelError::RateLimited {
                            retry_after,
                            message,
                        },
                        _ => ModelError::Status { code, message },
                    };
                    if code != 429 && !(500..600).contains(&code) {
                        return Err(err);
                    }
                    (err, retry_after)
                }
            };
            if attempt >= max {
                return Err(err);
            }
            let wait = self.wait_before_retry(attempt, retry_after);
            attempt += 1;
            on_event(CallEvent::Retrying {
                attempt,
                max,
                wait_secs: wait.as_secs_f64(),
                reason: err.to_string(),
            });
            rt::sleep(wait).await;
        }
    }

    /// Runs `f` within the total time limit.
    async fn limited<T>(
        &self,
        f: impl std::future::Future<Output = Result<T, ModelError>>,
    ) -> Result<T, ModelError> {
        rt::runtime_ready()?;
        let total = self.options.total_timeout;
        within(total, f).await.unwrap_or_else(|| {
            Err(ModelError::Timeout(format!(
                "no complete reply within {} (the total time limit)",
                fmt_duration(total)
            )))
        })
    }

    /// A whole body, at most `limit` bytes.
    async fn read_whole(
        &self,
        resp: reqwest::Response,
        limit: usize,
    ) -> Result<Vec<u8>, ModelError> {
        if resp.content_length().is_some_and(|n| n > limit as u64) {
            return Err(too_large(limit));
        }
        let mut out = Vec::new();
        let mut s = std::pin::pin!(resp.bytes_stream());
        loop {
            match next_chunk(&mut s, self.options.stall_timeout).await {
                Ok(Some(chunk)) => {
                    if out.len() + chunk.len() > limit {
                        return Err(too_large(limit));
                    }
                    out.extend_from_slice(&chunk);
                }
                Ok(None) => return Ok(out),
                Err(ReadStop::Stalled) => return Err(stalled(self.options.stall_timeout)),
                Err(ReadStop::Broken(e)) => {
                    return Err(ModelError::Malformed(format!(
                        "the reply was cut off after {} bytes ({e})",
                        out.len()
                    )))
                }
            }
        }
    }

    /// Reads a streamed (server-sent events) reply, passing each piece of text on as it arrives.
    async fn read_stream(
        &self,
        resp: reqwest::Response,
        on_event: &mut dyn FnMut(CallEvent),
    ) -> Result<ChatReply, ModelError> {
        let limit = self.options.max_reply_bytes;
        if resp.content_length().is_some_and(|n| n > limit as u64) {
            return Err(too_large(limit));
        }
        let mut decoder = SseDecoder::new();
        let mut state = StreamState::default();
        let mut events = Vec::new();
        let mut received = 0usize;
        let mut s = std::pin::pin!(resp.bytes_stream());
        let mut on_delta = |d: String| on_event(CallEvent::Delta(d));
        loop {
            match next_chunk(&mut s, self.options.stall_timeout).await {
                Ok(Some(chunk)) => {
                    received += chunk.len();
                    if received > limit {
                        return Err(too_large(limit));
                    }
                    decoder.feed(&chunk, &mut events)?;
                    for e in events.drain(..) {
                        state.event(&e, &mut on_delta)?;
                    }
                    if state.done {
                        break;
                    }
                }
                Ok(None) => {
                    let tail = decoder.finish(&mut events)?;
                    for e in events.drain(..) {
                        state.event(&e, &mut on_delta)?;
                    }
                    // An event the server did not end with a blank line: used when it is whole.
                    if let Some(t) = tail {
                        let _ = state.event(&t, &mut on_delta);
                    }
                    break;
                }
                Err(ReadStop::Stalled) => return Err(stalled(self.options.stall_timeout)),
                Err(ReadStop::Broken(e)) => {
                    if state.finish_reason.is_some() {
                        break;
                    }
                    return Err(wire::cut_off(state.text.chars().count(), Some(&e)));
                }
            }
        }
        state.finish(&self.endpoint.model)
    }

    /// Sends a chat-completions request and returns the reply. With `stream`, the reply is requested as
    /// server-sent events and each piece of text is passed to `on_event` as [`CallEvent::Delta`] as soon as
    /// it arrives (a server that ignores `stream` and answers with one JSON reply gives one delta). Retries
    /// are reported as [`CallEvent::Retrying`]. Natively this must run inside a tokio runtime (as
    /// [`super::spawn`] does).
    pub async fn chat(
        &self,
        req: &ChatRequest,
        stream: bool,
        on_event: &mut dyn FnMut(CallEvent),
    ) -> Result<ChatReply, ModelError> {
        let url = self.url("chat/completions")?;
        let auth = self.auth()?;
        let body = self.request_json(req, stream);
        self.limited(async {
            let build_with = |http: &reqwest::Client, body: &Value| {
                let mut rb = http.post(url.clone()).json(body);
                if let Some((n, v)) = &auth {
                    rb = rb.header(n.clone(), v.clone());
                }
                if stream {
                    rb = rb.header(ACCEPT, "text/event-stream");
                }
                rb
            };
            let build = |http: &reqwest::Client| build_with(http, &body);
            let resp = match self.send(&build, on_event).await {
                // A server that refuses the usage request of a stream (older Azure API versions answer
                // 400 to fields they do not know) gets the same request once more without it.
                Err(ModelError::Status { code: 400, message })
                    if stream && message.contains("stream_options") =>
                {
                    let mut plain = body.clone();
                    if let Some(map) = plain.as_object_mut() {
                        map.remove("stream_options");
                    }
                    self.send(&|http: &reqwest::Client| build_with(http, &plain), on_event)
                        .await?
                }
                other => other?,
            };
            let content_type = resp
                .headers()
                .get(CONTENT_TYPE)
                .and_then(|v| v.to_str().ok())
                .unwrap_or("")
                .to_ascii_lowercase();
            let sse =
                content_type.contains("event-stream") || (stream && !content_type.contains("json"));
            if sse {
                return self.read_stream(resp, on_event).await;
            }
            let bytes = self.read_whole(resp, self.options.max_reply_bytes).await?;
            let reply = wire::parse_completion(&bytes, &self.endpoint.model)?;
            if stream && !reply.text.is_empty() {
                on_event(CallEvent::Delta(reply.text.clone()));
            }
            Ok(reply)
        })
        .await
    }

    /// Transcribes a WAV recording: a multipart `POST {base}/audio/transcriptions` with the fields `file`
    /// (`audio.wav`, `audio/wav`), `model` (e.g. `whisper-1`) and `response_format=json`; the reply's
    /// `text`. The same limits, retries and errors as [`OpenAiClient::chat`].
    pub async fn transcribe(&self, wav: Vec<u8>, model: &str) -> Result<String, ModelError> {
        let url = self.url("audio/transcriptions")?;
        let auth = self.auth()?;
        let model = model.trim().to_string();
        self.limited(async {
            let build = |http: &reqwest::Client| {
                let part = reqwest::multipart::Part::bytes(wav.clone()).file_name("audio.wav");
                let part = part.mime_str("audio/wav").unwrap_or_else(|_| {
                    reqwest::multipart::Part::bytes(wav.clone()).file_name("audio.wav")
                });
                let form = reqwest::multipart::Form::new()
                    .part("file", part)
                    .text("model", model.clone())
                    .text("response_format", "json");
                let mut rb = http.post(url.clone()).multipart(form);
                if let Some((n, v)) = &auth {
                    rb = rb.header(n.clone(), v.clone());
                }
                rb
            };
            let resp = self.send(&build, &mut |_| {}).await?;
            let bytes = self.read_whole(resp, self.options.max_reply_bytes).await?;
            let text = std::str::from_utf8(&bytes).map_err(|e| {
                ModelError::Malformed(format!(
                    "the transcription is not valid UTF-8 (invalid bytes at byte {})",
                    e.valid_up_to()
                ))
            })?;
            match serde_json::from_str::<Value>(text) {
                Ok(v) => v
                    .get("text")
                    .and_then(Value::as_str)
                    .map(|t| t.trim().to_string())
                    .ok_or_else(|| {
                        ModelError::Malformed(format!(
                            "the transcription reply has no text: {}",
                            wire::short(text, 120)
                        ))
                    }),
                // A server answering in `text` format regardless.
                Err(_) if !text.trim_start().starts_with(['{', '[']) => Ok(text.trim().to_string()),
                Err(e) => Err(ModelError::Malformed(format!(
                    "the transcription reply is not JSON ({e}): {}",
                    wire::short(text, 120)
                ))),
            }
        })
        .await
    }

    /// Speaks `text`: `POST {base}/audio/speech` with `{model, input, voice, response_format: "wav"}`; the
    /// WAV bytes (at most [`ClientOptions::max_audio_bytes`]). The same limits, retries and errors as
    /// [`OpenAiClient::chat`].
    pub async fn speech(
        &self,
        text: &str,
        voice: &str,
        model: &str,
    ) -> Result<Vec<u8>, ModelError> {
        let url = self.url("audio/speech")?;
        let auth = self.auth()?;
        let body = json!({
            "model": model.trim(),
            "input": text,
            "voice": voice.trim(),
            "response_format": "wav",
        });
        self.limited(async {
            let build = |http: &reqwest::Client| {
                let mut rb = http.post(url.clone()).json(&body);
                if let Some((n, v)) = &auth {
                    rb = rb.header(n.clone(), v.clone());
                }
                rb
            };
            let resp = self.send(&build, &mut |_| {}).await?;
            let json_reply = resp
                .headers()
                .get(CONTENT_TYPE)
                .and_then(|v| v.to_str().ok())
                .is_some_and(|c| c.to_ascii_lowercase().contains("json"));
            let bytes = self.read_whole(resp, self.options.max_audio_bytes).await?;
            if json_reply {
                return Err(ModelError::Malformed(format!(
                    "the speech reply is JSON, not audio: {}",
                    wire::error_message(&bytes, "empty")
                )));
            }
            if bytes.is_empty() {
                return Err(ModelError::Malformed("the speech reply is empty".into()));
            }
            Ok(bytes)
        })
        .await
    }
}
