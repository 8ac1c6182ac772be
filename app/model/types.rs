//! The data a chat-completions call carries: messages with text and image parts, the request, the reply,
//! the endpoint it goes to (with its key kept out of every serialised form), and the ways a call fails.

use serde::{Deserialize, Serialize};
use std::fmt;

/// Who speaks a turn of the conversation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    /// The system prompt.
    System,
    /// The user (or the pre-prompt's user turns).
    User,
    /// The model (or the pre-prompt's canned acknowledgements).
    Assistant,
}

impl Role {
    /// The role's name in the OpenAI wire format.
    pub fn as_str(self) -> &'static str {
        match self {
            Role::System => "system",
            Role::User => "user",
            Role::Assistant => "assistant",
        }
    }
}

/// One part of a message's content.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Part {
    /// Plain text.
    Text {
        /// The text.
        text: String,
    },
    /// An image, sent as a `data:` URL (the robot's camera image) or an `https:` URL.
    Image {
        /// `data:image/png;base64,...` or a URL.
        url: String,
    },
}

impl Part {
    /// A text part.
    pub fn text(s: impl Into<String>) -> Part {
        Part::Text { text: s.into() }
    }

    /// An image part holding PNG bytes as a base64 `data:` URL.
    pub fn png(bytes: &[u8]) -> Part {
        Part::Image {
            url: format!("data:image/png;base64,{}", base64_encode(bytes)),
        }
    }
}

/// One turn of a conversation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Message {
    /// Who speaks.
    pub role: Role,
    /// What is said: text and images in order.
    pub parts: Vec<Part>,
}

impl Message {
    /// A text-only turn.
    pub fn text(role: Role, text: impl Into<String>) -> Message {
        Message {
            role,
            parts: vec![Part::text(text)],
        }
    }

    /// The message's text parts joined by newlines (images left out).
    pub fn joined_text(&self) -> String {
        let mut out = String::new();
        for p in &self.parts {
            if let Part::Text { text } = p {
                if !out.is_empty() {
                    out.push('\n');
                }
                out.push_str(text);
            }
        }
        out
    }
}

/// A chat-completions request, independent of where it is sent.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ChatRequest {
    /// The conversation so far, ending with the turn to answer.
    pub messages: Vec<Message>,
    /// Sampling temperature; the server's default when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub temperature: Option<f32>,
    /// Nucleus sampling: only the most likely tokens whose probabilities add up to this are drawn from;
    /// the server's default when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub top_p: Option<f32>,
    /// Longest reply in tokens; the server's default when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_tokens: Option<u32>,
}

/// A finished reply.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChatReply {
    /// The assistant's text.
    pub text: String,
    /// The model that answered, as the server names it.
    pub model: String,
    /// Why the model stopped (`stop`, `length`, ...), when the server says.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub finish_reason: Option<String>,
    /// The tokens the call used, when the server says (whole replies carry `usage`; a stream carries it
    /// in its last chunk when asked with `stream_options.include_usage`). Absent in older recordings.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub usage: Option<Usage>,
}

/// The token counts of one call, as the server reports them (OpenAI's `usage` object); each count is
/// optional because compatible servers fill in some, all or none of them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Usage {
    /// Tokens of the request (messages, images included).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prompt_tokens: Option<u64>,
    /// Tokens of the reply.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub completion_tokens: Option<u64>,
    /// Both together, as the server counts them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub total_tokens: Option<u64>,
}

impl Usage {
    /// The call's total: `total_tokens`, else prompt plus completion tokens; `None` when the server
    /// gave no count at all.
    pub fn total(&self) -> Option<u64> {
        self.total_tokens
            .or(match (self.prompt_tokens, self.completion_tokens) {
                (None, None) => None,
                (p, c) => Some(p.unwrap_or(0).saturating_add(c.unwrap_or(0))),
            })
    }

    /// Reads an OpenAI `usage` object; `None` when the value is not an object with at least one count.
    pub fn from_json(v: &serde_json::Value) -> Option<Usage> {
        let n = |k: &str| v.get(k).and_then(serde_json::Value::as_u64);
        let u = Usage {
            prompt_tokens: n("prompt_tokens"),
            completion_tokens: n("completion_tokens"),
            total_tokens: n("total_tokens"),
        };
        (u != Usage::default()).then_some(u)
    }
}

/// An API key. It prints as `***`, has no serde form, and is only ever read to build a request header, so
/// it cannot end up in a scene, tree, session, recording, trace or log by accident.
#[derive(Clone, PartialEq, Eq)]
pub struct ApiKey(String);

impl ApiKey {
    /// Wraps a key; `None` for an empty or blank one.
    pub fn new(key: impl Into<String>) -> Option<ApiKey> {
        let k = key.into();
        let t = k.trim();
        (!t.is_empty()).then(|| ApiKey(t.to_string()))
    }

    /// The key itself, for the request header only.
    pub fn expose(&self) -> &str {
        &self.0
    }
}

impl fmt::Debug for ApiKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("ApiKey(***)")
    }
}

/// Which dialect of the chat-completions API the endpoint speaks.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ApiKind {
    /// OpenAI and compatible servers (vLLM, Ollama, LM Studio): `Authorization: Bearer`, `/chat/completions`.
    OpenAi,
    /// Azure OpenAI: base URL `https://NAME.openai.azure.com/openai/deployments/DEPLOYMENT`, `api-key` header,
    /// `?api-version=` query.
    Azure {
        /// The `api-version` query value.
        api_version: String,
    },
}

/// Where model calls go. Serialisable without the key (settings keep the URL and model, never the key).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Endpoint {
    /// Base URL up to and including `/v1` (or the Azure deployment), without a trailing slash.
    pub base_url: String,
    /// The model name sent in the request (for Azure the deployment decides; the name is still sent).
    pub model: String,
    /// The API dialect.
    pub kind: ApiKind,
    /// The key; never serialised.
    #[serde(skip)]
    pub api_key: Option<ApiKey>,
}

/// The default base URL.
pub const DEFAULT_BASE_URL: &str = "https://api.openai.com/v1";
/// The default model.
pub const DEFAULT_MODEL: &str = "gpt-4o";
/// The Azure `api-version` used when `OPENAI_API_VERSION` is not set.
pub const DEFAULT_AZURE_API_VERSION: &str = "2024-10-21";

impl Endpoint {
    /// An endpoint from a base URL and model; the dialect is Azure when the host ends in `.azure.com`.
    pub fn new(base_url: &str, model: &str, api_key: Option<ApiKey>) -> Endpoint {
        let base = base_url.trim().trim_end_matches('/').to_string();
        let host = base
            .split("://")
            .nth(1)
            .unwrap_or(&base)
            .split('/')
            .next()
            .unwrap_or("")
            .to_ascii_lowercase();
        let kind = if host.ends_with(".azure.com") {
            ApiKind::Azure {
                api_version: DEFAULT_AZURE_API_VERSION.to_string(),
            }
        } else {
            ApiKind::OpenAi
        };
        Endpoint {
            base_url: base,
            model: model.trim().to_string(),
            kind,
            api_key,
        }
    }

    /// The host of the base URL, lowercased, without port, user info or IPv6 brackets.
    pub fn host(&self) -> String {
        let rest = self
            .base_url
            .trim()
            .split_once("://")
            .map(|(_, r)| r)
            .unwrap_or(self.base_url.trim());
        let authority = rest.split(['/', '?', '#']).next().unwrap_or("");
        let hostport = authority.rsplit('@').next().unwrap_or(authority);
        let host = if let Some(v6) = hostport.strip_prefix('[') {
            v6.split(']').next().unwrap_or("")
        } else {
            hostport.split(':').next().unwrap_or("")
        };
        host.to_ascii_lowercase()
    }

    /// Whether the server runs on this machine (`localhost`, `127.x.x.x`, `::1`): such a server may be
    /// called without a key (no authentication header is sent then); any other needs one.
    pub fn is_local(&self) -> bool {
        let host = self.host();
        match host.parse::<std::net::IpAddr>() {
            Ok(ip) => ip.is_loopback(),
            Err(_) => host == "localhost" || host.ends_with(".localhost"),
        }
    }

    /// The endpoint the environment describes: `OPENAI_BASE_URL` (default [`DEFAULT_BASE_URL`]),
    /// `BT_BUILDER_MODEL` (default [`DEFAULT_MODEL`]), `OPENAI_API_KEY`, and for Azure `OPENAI_API_VERSION`.
    /// On the web there is no environment: the defaults, without a key.
    pub fn from_env() -> Endpoint {
        let var = |k: &str| {
            #[cfg(not(target_arch = "wasm32"))]
            {
                std::env::var(k).ok().filter(|v| !v.trim().is_empty())
            }
            #[cfg(target_arch = "wasm32")]
            {
                let _ = k;
                None::<String>
            }
        };
        let mut e = Endpoint::new(
            &var("OPENAI_BASE_URL").unwrap_or_else(|| DEFAULT_BASE_URL.into()),
            &var("BT_BUILDER_MODEL").unwrap_or_else(|| DEFAULT_MODEL.into()),
            var("OPENAI_API_KEY").and_then(ApiKey::new),
        );
        if let (ApiKind::Azure { api_version }, Some(v)) = (&mut e.kind, var("OPENAI_API_VERSION"))
        {
            *api_version = v;
        }
        e
    }
}

/// Why a model call failed; each variant's message says what to do about it.
#[derive(Debug, Clone, PartialEq)]
pub enum ModelError {
    /// No API key is configured for an endpoint that needs one.
    NoKey,
    /// The server could not be reached (connection refused, DNS, TLS).
    Unreachable(String),
    /// 401/403: the key was refused.
    Unauthorized(String),
    /// 429 after the last retry; `retry_after` in seconds when the server said.
    RateLimited {
        /// The server's `Retry-After`, seconds.
        retry_after: Option<f64>,
        /// The server's message.
        message: String,
    },
    /// Another HTTP error status.
    Status {
        /// The status code.
        code: u16,
        /// The server's message.
        message: String,
    },
    /// No answer within the time limit.
    Timeout(String),
    /// The reply could not be read (not JSON, no choices, invalid UTF-8, cut off mid-stream, too large).
    Malformed(String),
    /// The user cancelled.
    Cancelled,
    /// A replay recording has no reply for this request.
    Replay(String),
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ModelError::NoKey => write!(
                f,
                "no API key: set OPENAI_API_KEY or enter a key in Settings (a local server without keys: enter any text)"
            ),
            ModelError::Unreachable(m) => write!(f, "cannot reach the model server: {m}"),
            ModelError::Unauthorized(m) => write!(
                f,
                "the model server refused the API key (check the key and base URL): {m}"
            ),
            ModelError::RateLimited {
                retry_after,
                message,
            } => match retry_after {
                Some(s) => write!(
                    f,
                    "rate limited by the model server (retry after {s:.0} s): {message}"
                ),
                None => write!(f, "rate limited by the model server: {message}"),
            },
            ModelError::Status { code, message } => {
                write!(f, "the model server answered HTTP {code}: {message}")
            }
            ModelError::Timeout(m) => write!(f, "the model server did not answer in time: {m}"),
            ModelError::Malformed(m) => write!(f, "the model server's reply could not be read: {m}"),
            ModelError::Cancelled => write!(f, "cancelled"),
            ModelError::Replay(m) => write!(f, "replay: {m}"),
        }
    }
}

impl std::error::Error for ModelError {}

const B64: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

/// Standard base64 with padding, for image data URLs.
pub fn base64_encode(bytes: &[u8]) -> String {
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            chunk.get(1).copied().unwrap_or(0),
            chunk.get(2).copied().unwrap_or(0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        out.push(B64[(n >> 18) as usize & 63] as char);
        out.push(B64[(n >> 12) as usize & 63] as char);
        out.push(if chunk.len() > 1 {
            B64[(n >> 6) as usize & 63] as char
        } else {
            '='
        });
        out.push(if chunk.len() > 2 {
            B64[n as usize & 63] as char
        } else {
            '='
        });
    }
    out
}

/// Decodes standard base64 (padding optional, whitespace ignored); `None` on any other character.
pub fn base64_decode(text: &str) -> Option<Vec<u8>> {
    let mut out = Vec::with_capacity(text.len() / 4 * 3);
    let mut acc = 0u32;
    let mut bits = 0;
    for c in text.bytes() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            b'=' => break,
            b' ' | b'\n' | b'\r' | b'\t' => continue,
            _ => return None,
        };
        acc = (acc << 6) | u32::from(v);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Some(out)
}
