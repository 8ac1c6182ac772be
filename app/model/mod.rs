//! Talking to a vision-language model: OpenAI-compatible chat completions (native and web), and the
//! recording/replay provider that serves saved replies without a network.

mod types;

pub use types::{
    base64_decode, base64_encode, ApiKey, ApiKind, ChatReply, ChatRequest, Endpoint, Message,
    ModelError, Part, Role, DEFAULT_AZURE_API_VERSION, DEFAULT_BASE_URL, DEFAULT_MODEL,
};
