//! Splits MDSL text into tokens with byte offsets, the way Mistreevous 4.3 tokenises.
//!
//! Mistreevous first strips `/* */` comments (before it looks for strings, so a comment marker inside a
//! string starts a comment too, and a comment that holds a carriage return is not a comment), then replaces
//! string literals by placeholders, puts spaces around `( ) { } [ ] ,` and splits on white space; every
//! other character belongs to a word. In a string only the first `\"` becomes `"`; other backslashes stay
//! as written. This lexer does exactly that, keeping each token's byte position: comments are blanked out
//! in place first, so line and column numbers stay those of the original text.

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
pub fn tokenise(original: &str) -> Result<Vec<Token<'_>>, ParseError> {
    let (blanked, removed) = blank_comments(original);
    let text: &str = match &blanked {
        Cow::Borrowed(t) => t,
        Cow::Owned(t) => t.as_str(),
    };
    // Tokens borrow from the original text: blanking only turns comment characters into spaces, so every
    // token's bytes are the same in both.
    let bytes = text.as_bytes();
    let mut out = Vec::with_capacity(text.len() / 4);
    let mut i = 0;
    let err = |at: usize, msg: &str| {
        let (l, c) = line_col(original, at);
        ParseError::new(l, c, msg)
    };
    while i < text.len() {
        let c = text[i..].chars().next().expect("in bounds");
        if is_space(c) {
            i += c.len_utf8();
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
            let raw = &original[start + 1..j];
            let cut: Vec<&(usize, usize)> = removed
                .iter()
                .filter(|(a, b)| *a < j && *b > start + 1)
                .collect();
            let raw: Cow<'_, str> = if cut.is_empty() {
                Cow::Borrowed(raw)
            } else {
                // A comment inside a string is removed from its value, as Mistreevous strips comments first.
                let mut kept = String::new();
                let mut at = start + 1;
                for (a, b) in cut {
                    if *a > at {
                        kept.push_str(&original[at..*a]);
                    }
                    at = at.max(*b);
                }
                if at < j {
                    kept.push_str(&original[at..j]);
                }
                Cow::Owned(kept)
            };
            let value = if escaped {
                Cow::Owned(raw.replacen("\\\"", "\"", 1))
            } else {
                raw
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
                if is_space(d) || is_punct(d) || d == '"' {
                    break;
                }
                j += d.len_utf8();
            }
            out.push(Token {
                kind: TokKind::Word(&original[start..j]),
                start,
                end: j,
            });
            i = j;
        }
    }
    Ok(out)
}

/// Blanks out comments the way Mistreevous's `/\/\*(.|\n)*?\*\//g` removes them, keeping every other
/// byte (and newlines inside comments) in place so positions do not move.
/// Also returns the byte ranges that were comments.
fn blank_comments(text: &str) -> (Cow<'_, str>, Vec<(usize, usize)>) {
    if !text.contains("/*") {
        return (Cow::Borrowed(text), Vec::new());
    }
    let mut removed = Vec::new();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < text.len() {
        if text[i..].starts_with("/*") {
            // The shortest comment from here whose body holds no \r, \u{2028} or \u{2029} (what `.` and
            // `\n` together do not match).
            let body = &text[i + 2..];
            let stop = body
                .find(['\r', '\u{2028}', '\u{2029}'])
                .unwrap_or(body.len());
            if let Some(k) = body[..stop].find("*/") {
                for ch in text[i..i + 2 + k + 2].chars() {
                    if ch == '\n' {
                        out.push('\n');
                    } else {
                        out.extend(std::iter::repeat_n(' ', ch.len_utf8()));
                    }
                }
                removed.push((i, i + 2 + k + 2));
                i += 2 + k + 2;
                continue;
            }
        }
        let ch = text[i..].chars().next().expect("in bounds");
        out.push(ch);
        i += ch.len_utf8();
    }
    (Cow::Owned(out), removed)
}

/// How the printer writes a string value so that Mistreevous reads it back unchanged, or `None` when no
/// MDSL text can (a string with two or more `"`, one that ends in a backslash, one holding `/*`, ...).
pub fn encode_string(value: &str) -> Option<String> {
    if value.matches('"').count() > 1 || value.contains("/*") {
        return None;
    }
    let raw = value.replacen('"', "\\\"", 1);
    // The raw text must lex as one string literal: backslashes pair with the next character, no bare quote.
    let b = raw.as_bytes();
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'\\' if i + 1 >= b.len() => return None,
            b'\\' => i += 2,
            b'"' => return None,
            _ => i += 1,
        }
    }
    let literal = format!("\"{raw}\"");
    (raw.replacen("\\\"", "\"", 1) == value).then_some(literal)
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
