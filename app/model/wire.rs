//! The OpenAI chat-completions wire format: building request bodies, reading whole and streamed replies,
//! and pulling a readable message out of an error body. No network here, so all of it is plain functions.

use super::types::{ChatReply, ChatRequest, Message, ModelError, Part, Usage};
use serde_json::{json, Map, Value};

/// The JSON content of one message. A message whose only part is text is sent as a plain string (the form
/// every OpenAI-compatible server accepts, including those whose chat templates reject part arrays for
/// system or assistant turns); any other message is sent as an array of `text` and `image_url` parts.
pub fn message_json(m: &Message) -> Value {
    let content = match m.parts.as_slice() {
        [] => Value::String(String::new()),
        [Part::Text { text }] => Value::String(text.clone()),
        parts => Value::Array(
            parts
                .iter()
                .map(|p| match p {
                    Part::Text { text } => json!({"type": "text", "text": text}),
                    Part::Image { url } => json!({"type": "image_url", "image_url": {"url": url}}),
                })
                .collect(),
        ),
    };
    json!({"role": m.role.as_str(), "content": content})
}

/// The request body for `POST {base}/chat/completions`: `model`, `messages`, `stream`, and `temperature`,
/// `top_p` and `max_tokens` when the request sets them (a sampling value that is not a finite number is
/// left out). A streamed request also asks for the token counts in the stream's last chunk
/// (`stream_options: {include_usage: true}`).
pub fn request_json(model: &str, req: &ChatRequest, stream: bool) -> Value {
    let mut body = Map::new();
    body.insert("model".into(), Value::String(model.to_string()));
    body.insert(
        "messages".into(),
        Value::Array(req.messages.iter().map(message_json).collect()),
    );
    body.insert("stream".into(), Value::Bool(stream));
    if stream {
        body.insert("stream_options".into(), json!({"include_usage": true}));
    }
    for (key, value) in [("temperature", req.temperature), ("top_p", req.top_p)] {
        if let Some(t) = value.filter(|t| t.is_finite()) {
            // Through the shortest decimal form, so 0.2f32 goes out as 0.2 and not 0.20000000298023224.
            let v = t.to_string().parse::<f64>().unwrap_or(f64::from(t));
            if let Some(n) = serde_json::Number::from_f64(v) {
                body.insert(key.into(), Value::Number(n));
            }
        }
    }
    if let Some(n) = req.max_tokens {
        body.insert("max_tokens".into(), Value::from(n));
    }
    Value::Object(body)
}

/// At most `max` characters of `s` with whitespace runs collapsed, and `…` when something was cut.
pub(crate) fn short(s: &str, max: usize) -> String {
    let collapsed = s.split_whitespace().collect::<Vec<_>>().join(" ");
    if collapsed.chars().count() <= max {
        collapsed
    } else {
        let mut out: String = collapsed.chars().take(max).collect();
        out.push('…');
        out
    }
}

/// The message of an error object (`{"error":{"message":..}}`, `{"error":".."}`, `{"message":..}` or
/// FastAPI's `{"detail":..}`), when the value is one.
fn error_object_message(v: &Value) -> Option<String> {
    let s = match v.get("error") {
        Some(Value::Object(e)) => e.get("message").and_then(Value::as_str),
        Some(Value::String(s)) => Some(s.as_str()),
        _ => v
            .get("message")
            .and_then(Value::as_str)
            .or_else(|| v.get("detail").and_then(Value::as_str)),
    }?;
    Some(short(s, 500))
}

/// A readable message from an error reply's body: OpenAI's `error.message` when present, else the first
/// 200 characters of the body, else `fallback` (the status's reason phrase) for an empty body.
pub fn error_message(body: &[u8], fallback: &str) -> String {
    if let Ok(v) = serde_json::from_slice::<Value>(body) {
        if let Some(m) = error_object_message(&v) {
            return m;
        }
    }
    let text = String::from_utf8_lossy(body);
    let s = short(&text, 200);
    if s.is_empty() {
        fallback.to_string()
    } else {
        s
    }
}

/// Checks that a whole body is UTF-8.
fn utf8(body: &[u8]) -> Result<&str, ModelError> {
    std::str::from_utf8(body).map_err(|e| {
        ModelError::Malformed(format!(
            "the reply is not valid UTF-8 (invalid bytes at byte {})",
            e.valid_up_to()
        ))
    })
}

/// The text of a `content` value: a string, or an array of parts whose `text` fields are joined.
fn content_text(c: &Value) -> Option<String> {
    match c {
        Value::String(s) => Some(s.clone()),
        Value::Array(parts) => Some(
            parts
                .iter()
                .filter_map(|p| p.get("text").and_then(Value::as_str))
                .collect::<Vec<_>>()
                .join(""),
        ),
        _ => None,
    }
}

/// Reads a whole (non-streamed) chat-completions reply: `choices[0].message.content`.
pub fn parse_completion(body: &[u8], fallback_model: &str) -> Result<ChatReply, ModelError> {
    let text = utf8(body)?;
    let v: Value = serde_json::from_str(text).map_err(|e| {
        ModelError::Malformed(format!("the reply is not JSON ({e}): {}", short(text, 120)))
    })?;
    if let Some(m) = error_object_message(&v).filter(|_| v.get("choices").is_none()) {
        return Err(ModelError::Malformed(format!(
            "the server sent an error instead of a reply: {m}"
        )));
    }
    let choice = v
        .get("choices")
        .and_then(Value::as_array)
        .and_then(|c| c.first())
        .ok_or_else(|| ModelError::Malformed("the reply has no choices".into()))?;
    let finish_reason = choice
        .get("finish_reason")
        .and_then(Value::as_str)
        .map(str::to_string);
    let content = choice
        .get("message")
        .and_then(|m| m.get("content"))
        .and_then(content_text)
        .ok_or_else(|| {
            ModelError::Malformed(format!(
                "the reply has no message text (choices[0].message.content is missing{})",
                finish_reason
                    .as_deref()
                    .map(|r| format!("; finish_reason {r}"))
                    .unwrap_or_default()
            ))
        })?;
    Ok(ChatReply {
        text: content,
        model: v
            .get("model")
            .and_then(Value::as_str)
            .filter(|m| !m.is_empty())
            .unwrap_or(fallback_model)
            .to_string(),
        finish_reason,
        usage: v.get("usage").and_then(Usage::from_json),
    })
}

/// What a streamed reply has said so far.
#[derive(Debug, Default)]
pub(crate) struct StreamState {
    /// The text so far.
    pub text: String,
    /// The model, from the first event that names it.
    pub model: Option<String>,
    /// The finish reason, once an event gives it.
    pub finish_reason: Option<String>,
    /// `[DONE]` was received.
    pub done: bool,
    /// The token counts, from the (last) event that carries `usage`.
    pub usage: Option<Usage>,
}

impl StreamState {
    /// Takes one event's data; a new piece of text is passed to `on_delta`.
    pub(crate) fn event(
        &mut self,
        data: &str,
        on_delta: &mut dyn FnMut(String),
    ) -> Result<(), ModelError> {
        let data = data.trim();
        if self.done || data.is_empty() {
            return Ok(());
        }
        if data == "[DONE]" {
            self.done = true;
            return Ok(());
        }
        let v: Value = serde_json::from_str(data).map_err(|e| {
            ModelError::Malformed(format!(
                "a stream event is not JSON ({e}): {}",
                short(data, 120)
            ))
        })?;
        if let Some(m) = error_object_message(&v).filter(|_| v.get("choices").is_none()) {
            return Err(ModelError::Malformed(format!(
                "the server reported an error in the middle of the reply after {} characters: {m}",
                self.text.chars().count()
            )));
        }
        if self.model.is_none() {
            self.model = v
                .get("model")
                .and_then(Value::as_str)
                .filter(|m| !m.is_empty())
                .map(str::to_string);
        }
        if let Some(u) = v.get("usage").and_then(Usage::from_json) {
            self.usage = Some(u);
        }
        // Azure sends a first event with empty `choices` (content filter results) and OpenAI, asked to, a
        // last one with usage only: both carry no text.
        let Some(choice) = v
            .get("choices")
            .and_then(Value::as_array)
            .and_then(|c| c.first())
        else {
            return Ok(());
        };
        if let Some(piece) = choice
            .get("delta")
            .and_then(|d| d.get("content"))
            .and_then(content_text)
            .filter(|p| !p.is_empty())
        {
            self.text.push_str(&piece);
            on_delta(piece);
        }
        if let Some(r) = choice.get("finish_reason").and_then(Value::as_str) {
            self.finish_reason = Some(r.to_string());
        }
        Ok(())
    }

    /// The reply once the stream has ended: an error when it ended with neither `[DONE]` nor a finish
    /// reason (the connection was cut), else the text gathered.
    pub(crate) fn finish(self, fallback_model: &str) -> Result<ChatReply, ModelError> {
        if !self.done && self.finish_reason.is_none() {
            return Err(cut_off(self.text.chars().count(), None));
        }
        Ok(ChatReply {
            text: self.text,
            model: self.model.unwrap_or_else(|| fallback_model.to_string()),
            finish_reason: self.finish_reason,
            usage: self.usage,
        })
    }
}

/// The error for a stream that ended early, with the connection error when there was one.
pub(crate) fn cut_off(chars: usize, why: Option<&str>) -> ModelError {
    let unit = if chars == 1 {
        "character"
    } else {
        "characters"
    };
    ModelError::Malformed(match why {
        Some(w) => format!("the reply stream was cut off after {chars} {unit} ({w})"),
        None => format!("the reply stream was cut off after {chars} {unit}"),
    })
}
