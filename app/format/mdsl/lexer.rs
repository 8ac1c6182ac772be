//! Splits MDSL text into tokens with byte offsets, the way Mistreevous 4.3 tokenises.
//!
//! Mistreevous strips `/* */` comments, replaces string literals by placeholders, puts spaces around
//! `( ) { } [ ] ,` and splits on white space; every other character belongs to a word. This lexer does the
//! same in one pass and keeps each token's position. Two deliberate differences: a comment marker inside a
//! string is part of the string (Mistreevous would strip it), and `\\` in a string is one backslash, so any
//! string the printer writes reads back unchanged.

use crate::format::{line_col, ParseError};
use std::borrow::Cow;

/// What a token is.
#[derive(Debug, Clone, PartialEq)]
pub enum TokKind<'a> {
    /// One of `( ) { } [ ] ,`.
    Punct(char),
    /// A double-quoted string, unescaped (borrowed when it has no escapes).
    Str(Cow<'a, str>),
    /// Any other run of characters: keywords, names, numbers, `$refs`.
    Word(&'a str),
}

/// A token and where it stands in the source.
#[derive(Debug, Clone, PartialEq)]
pub struct Token<'a> {
    /// The token.
    pub kind: TokKind<'a>,
    /// Byte offset of its first character.
    pub start: usize,
    /// Byte offset just past its last character.
    pub end: usize,
}

impl Token<'_> {
    /// The token as Mistreevous would print it in a message.
    pub fn text(&self) -> String {
        match &self.kind {
            TokKind::Punct(c) => c.to_string(),
            TokKind::Str(s) => format!("\"{s}\""),
            TokKind::Word(w) => w.to_string(),
        }
    }

    /// Whether this is the punctuation character `c`.
    pub fn is(&self, c: char) -> bool {
        self.kind == TokKind::Punct(c)
    }

    /// Whether this is a word equal to `w`, ignoring ASCII case (keywords are case-insensitive).
    pub fn is_word(&self, w: &str) -> bool {
        matches!(&self.kind, TokKind::Word(x) if x.eq_ignore_ascii_case(w))
    }
}

fn is_space(c: char) -> bool {
    c.is_whitespace() || c == '\u{feff}'
}

fn is_punct(c: char) -> bool {
    matches!(c, '(' | ')' | '{' | '}' | '[' | ']' | ',')
}

/// Tokenises `text`; fails only on an unterminated comment or string.
pub fn tokenise(text: &str) -> Result<Vec<Token<'_>>, ParseError> {
    let bytes = text.as_bytes();
    let mut out = Vec::with_capacity(text.len() / 4);
    let mut i = 0;
    let err = |at: usize, msg: &str| {
        let (l, c) = line_col(text, at);
        ParseError::new(l, c, msg)
    };
    while i < text.len() {
        let c = text[i..].chars().next().expect("in bounds");
        if is_space(c) {
            i += c.len_utf8();
        } else if bytes[i] == b'/' && bytes.get(i + 1) == Some(&b'*') {
            match text[i + 2..].find("*/") {
                Some(k) => i = i + 2 + k + 2,
                None => return Err(err(i, "unterminated comment: '/*' has no closing '*/'")),
            }
        } else if c == '"' {
            let start = i;
            let mut j = i + 1;
            let mut escaped = false;
            let mut closed = false;
            while j < text.len() {
                match bytes[j] {
                    b'"' => {
                        closed = true;
                        break;
                    }
                    b'\\' => {
                        escaped = true;
                        j += 2;
                    }
                    _ => j += 1,
                }
            }
            if !closed {
                return Err(err(start, "unterminated string: '\"' has no closing quote"));
            }
            let raw = &text[start + 1..j];
            let value = if escaped {
                Cow::Owned(unescape(raw))
            } else {
                Cow::Borrowed(raw)
            };
            out.push(Token {
                kind: TokKind::Str(value),
                start,
                end: j + 1,
            });
            i = j + 1;
        } else if is_punct(c) {
            out.push(Token {
                kind: TokKind::Punct(c),
                start: i,
                end: i + 1,
            });
            i += 1;
        } else {
            let start = i;
            let mut j = i;
            while j < text.len() {
                let d = text[j..].chars().next().expect("in bounds");
                if is_space(d)
                    || is_punct(d)
                    || d == '"'
                    || (d == '/' && bytes.get(j + 1) == Some(&b'*'))
                {
                    break;
                }
                j += d.len_utf8();
            }
            out.push(Token {
                kind: TokKind::Word(&text[start..j]),
                start,
                end: j,
            });
            i = j;
        }
    }
    Ok(out)
}

/// Resolves `\\"` to `"` and `\\\\` to `\\`; any other backslash stays as written.
fn unescape(raw: &str) -> String {
    let mut out = String::with_capacity(raw.len());
    let mut chars = raw.chars();
    while let Some(c) = chars.next() {
        if c == '\\' {
            match chars.next() {
                Some(e @ ('"' | '\\')) => out.push(e),
                Some(e) => {
                    out.push('\\');
                    out.push(e);
                }
                None => out.push('\\'),
            }
        } else {
            out.push(c);
        }
    }
    out
}

/// A number as JavaScript's `Number(token)` / `parseFloat(token)` see it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JsNumber {
    /// `parseFloat(token)`: the value Mistreevous stores.
    pub value: f64,
    /// `parseFloat(token) === parseInt(token, 10)`: what Mistreevous calls an integer.
    pub is_integer: bool,
}

/// Reads a word as Mistreevous does: a number when `!isNaN(word)`, with `parseFloat`'s value.
pub fn js_number(word: &str) -> Option<JsNumber> {
    if !js_is_numeric(word) {
        return None;
    }
    let value = js_parse_float(word)?;
    let int = js_parse_int(word);
    Some(JsNumber {
        value,
        is_integer: int.is_some_and(|i| i == value),
    })
}

/// `!isNaN(word)` for a non-empty word without white space.
fn js_is_numeric(w: &str) -> bool {
    let lower = w.to_ascii_lowercase();
    for (prefix, radix) in [("0x", 16), ("0o", 8), ("0b", 2)] {
        if let Some(rest) = lower.strip_prefix(prefix) {
            return !rest.is_empty() && rest.chars().all(|c| c.is_digit(radix));
        }
    }
    let s = w.strip_prefix(['+', '-']).unwrap_or(w);
    if s == "Infinity" {
        return true;
    }
    decimal_literal_len(s) == s.len() && !s.is_empty()
}

/// Length of the longest prefix of `s` that is an unsigned JavaScript decimal literal (0 when none).
fn decimal_literal_len(s: &str) -> usize {
    let b = s.as_bytes();
    let mut i = 0;
    let int_digits = b.iter().take_while(|c| c.is_ascii_digit()).count();
    i += int_digits;
    let mut frac_digits = 0;
    if b.get(i) == Some(&b'.') {
        frac_digits = b[i + 1..].iter().take_while(|c| c.is_ascii_digit()).count();
        if int_digits > 0 || frac_digits > 0 {
            i += 1 + frac_digits;
        }
    }
    if int_digits == 0 && frac_digits == 0 {
        return 0;
    }
    if matches!(b.get(i), Some(b'e' | b'E')) {
        let mut j = i + 1;
        if matches!(b.get(j), Some(b'+' | b'-')) {
            j += 1;
        }
        let exp = b[j.min(b.len())..]
            .iter()
            .take_while(|c| c.is_ascii_digit())
            .count();
        if exp > 0 {
            i = j + exp;
        }
    }
    i
}

/// `parseFloat(w)`: the longest numeric prefix, or `None` for NaN.
fn js_parse_float(w: &str) -> Option<f64> {
    let (sign, s) = match w.as_bytes().first() {
        Some(b'-') => (-1.0, &w[1..]),
        Some(b'+') => (1.0, &w[1..]),
        _ => (1.0, w),
    };
    if s.starts_with("Infinity") {
        return Some(sign * f64::INFINITY);
    }
    let n = decimal_literal_len(s);
    if n == 0 {
        return None;
    }
    s[..n].parse::<f64>().ok().map(|v| sign * v)
}

/// `parseInt(w, 10)`: the leading decimal digits, or `None` for NaN.
fn js_parse_int(w: &str) -> Option<f64> {
    let (sign, s) = match w.as_bytes().first() {
        Some(b'-') => (-1.0, &w[1..]),
        Some(b'+') => (1.0, &w[1..]),
        _ => (1.0, w),
    };
    let n = s.bytes().take_while(|c| c.is_ascii_digit()).count();
    if n == 0 {
        return None;
    }
    s[..n].parse::<f64>().ok().map(|v| sign * v)
}
