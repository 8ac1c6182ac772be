//! A server-sent-events decoder for streamed chat completions.
//!
//! Bytes arrive in arbitrary pieces: a line, an event, even one UTF-8 character may be split across network
//! chunks. The decoder keeps the unfinished line as raw bytes and decodes it only when the line is complete,
//! so split characters are reassembled before decoding. Lines end in LF, CRLF or CR (a CR at the end of one
//! chunk and an LF at the start of the next count as one line end); `data:` lines of one event are joined
//! with newlines; comments (`:` lines) and other fields (`event:`, `id:`, `retry:`) are ignored; a blank line
//! ends an event.

use super::types::ModelError;

/// Splits a byte stream into the `data` payloads of its events.
#[derive(Debug, Default)]
pub(crate) struct SseDecoder {
    /// The bytes of the line being read.
    line: Vec<u8>,
    /// The previous byte was a CR: an LF right after it belongs to the same line end.
    after_cr: bool,
    /// The data of the event being read.
    data: String,
    /// The event being read has at least one `data` line (possibly empty).
    has_data: bool,
    /// No line has been completed yet (a byte-order mark may start the first one).
    first_line: bool,
}

impl SseDecoder {
    /// A decoder at the start of a stream.
    pub(crate) fn new() -> SseDecoder {
        SseDecoder {
            first_line: true,
            ..SseDecoder::default()
        }
    }

    /// Feeds the next bytes; the data of every event completed by them is appended to `out`.
    pub(crate) fn feed(&mut self, bytes: &[u8], out: &mut Vec<String>) -> Result<(), ModelError> {
        let mut start = 0;
        for (i, &b) in bytes.iter().enumerate() {
            if self.after_cr {
                self.after_cr = false;
                if b == b'\n' {
                    start = i + 1;
                    continue;
                }
            }
            if b == b'\n' || b == b'\r' {
                self.line.extend_from_slice(&bytes[start..i]);
                self.end_line(out)?;
                self.after_cr = b == b'\r';
                start = i + 1;
            }
        }
        self.line.extend_from_slice(&bytes[start..]);
        Ok(())
    }

    /// Ends the stream: a last line without a line end is taken as complete, and the data of an event that
    /// was not ended by a blank line is returned (the caller decides whether it is usable).
    pub(crate) fn finish(&mut self, out: &mut Vec<String>) -> Result<Option<String>, ModelError> {
        if !self.line.is_empty() {
            self.end_line(out)?;
        }
        if self.has_data {
            self.has_data = false;
            return Ok(Some(std::mem::take(&mut self.data)));
        }
        Ok(None)
    }

    fn end_line(&mut self, out: &mut Vec<String>) -> Result<(), ModelError> {
        let raw = std::mem::take(&mut self.line);
        let text = match std::str::from_utf8(&raw) {
            Ok(t) => t,
            Err(e) => {
                return Err(ModelError::Malformed(format!(
                    "the reply is not valid UTF-8 (invalid bytes in a stream line after its first {} bytes)",
                    e.valid_up_to()
                )));
            }
        };
        let text = if self.first_line {
            self.first_line = false;
            text.strip_prefix('\u{feff}').unwrap_or(text)
        } else {
            text
        };
        if text.is_empty() {
            if self.has_data {
                self.has_data = false;
                out.push(std::mem::take(&mut self.data));
            }
            return Ok(());
        }
        if text.starts_with(':') {
            return Ok(());
        }
        let (field, value) = match text.split_once(':') {
            Some((f, v)) => (f, v.strip_prefix(' ').unwrap_or(v)),
            None => (text, ""),
        };
        if field == "data" {
            if self.has_data {
                self.data.push('\n');
            }
            self.data.push_str(value);
            self.has_data = true;
        }
        Ok(())
    }
}
