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

/// A tokenised text: the tokens, and where its lines break.
#[derive(Debug, Clone, PartialEq)]
pub struct Lexed<'a> {
    /// The tokens in order.
    pub tokens: Vec<Token<'a>>,
    /// The byte offset of every `\n` in the text, in order (for line numbers without rescanning).
    pub newlines: Vec<usize>,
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
        matches!(self.kind, TokKind::Punct(p) if p == c)
    }

    /// Whether this is a word equal to `w`, ignoring ASCII case (keywords are case-insensitive).
    pub fn is_word(&self, w: &str) -> bool {
        matches!(&self.kind, TokKind::Word(x) if x.eq_ignore_ascii_case(w))
    }
}

#[inline]
fn is_space(c: char) -> bool {
    c.is_whitespace() || c == '\u{feff}'
}

/// What a byte can start or end, for the lexer's dispatch.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Class {
    /// ASCII white space (what `is_space` accepts among ASCII bytes).
    Space,
    /// `"`.
    Quote,
    /// One of `( ) { } [ ] ,`.
    Punct,
    /// `/`: a comment may start here.
    Slash,
    /// Any other ASCII byte: part of a word.
    Word,
    /// A byte of a multi-byte character: decode it to tell.
    NonAscii,
}

static CLASS: [Class; 256] = {
    let mut t = [Class::NonAscii; 256];
    let mut i = 0;
    while i < 128 {
        let b = i as u8;
        t[i] = match b {
            b' ' | b'\t' | b'\n' | b'\r' | 0x0B | 0x0C => Class::Space,
            b'"' => Class::Quote,
            b'(' | b')' | b'{' | b'}' | b'[' | b']' | b',' => Class::Punct,
            b'/' => Class::Slash,
            _ => Class::Word,
        };
        i += 1;
    }
    t
};

/// The character starting at byte `i` of `text` (a char boundary, in bounds), with an ASCII fast path.
#[inline]
fn char_at(text: &str, bytes: &[u8], i: usize) -> char {
    let b = bytes[i];
    if b.is_ascii() {
        b as char
    } else {
        text[i..].chars().next().expect("in bounds")
    }
}

/// Tokenises `text`; fails only on an unterminated string.
///
/// Comments are found as the text is read rather than blanked out first: a `/*` is looked at wherever
/// it stands (between tokens, inside a word, inside a string, right after a backslash), in text order, so
/// exactly the comments Mistreevous strips are skipped, and every other byte reads as it would after the
/// stripping (a comment ends a word; inside a string it is cut out of the value).
pub fn tokenise(text: &str) -> Result<Lexed<'_>, ParseError> {
    let bytes = text.as_bytes();
    let mut out = Vec::with_capacity(text.len() / 8);
    // Every byte is looked at below except inside words, which never hold a '\n' (comments are scanned
    // for theirs), so this finds them all.
    let mut newlines = Vec::with_capacity(text.len() / 64);
    let mut comments = Comments::new(text);
    let mut i = 0;
    let err = |at: usize, msg: &str| {
        let (l, c) = line_col(text, at);
        ParseError::new(l, c, msg)
    };
    while i < text.len() {
        match CLASS[bytes[i] as usize] {
            Class::Space => {
                if bytes[i] == b'\n' {
                    newlines.push(i);
                }
                i += 1;
                // Runs of spaces (indentation) are the bulk of most definitions: skip eight at a time.
                while let Some(eight) = bytes.get(i..i + 8) {
                    if eight != b"        " {
                        break;
                    }
                    i += 8;
                }
                continue;
            }
            Class::Punct => {
                out.push(Token {
                    kind: TokKind::Punct(bytes[i] as char),
                    start: i,
                    end: i + 1,
                });
                i += 1;
                continue;
            }
            Class::Slash => {
                if let Some(end) = comments.skip(i, &mut newlines) {
                    // A comment reads as white space.
                    i = end;
                    continue;
                }
            }
            Class::NonAscii => {
                let c = char_at(text, bytes, i);
                if is_space(c) {
                    i += c.len_utf8();
                    continue;
                }
            }
            Class::Quote => {
                i = string(text, i, &mut comments, &mut newlines, &mut out)
                    .ok_or_else(|| err(i, "unterminated string: '\"' has no closing quote"))?;
                continue;
            }
            Class::Word => {}
        }
        // A word: up to white space, punctuation, a quote or a comment (which reads as white space).
        let start = i;
        let mut j = i;
        while j < text.len() {
            match CLASS[bytes[j] as usize] {
                Class::Word => j += 1,
                Class::Slash if comments.at(j).is_none() => j += 1,
                Class::NonAscii => {
                    let d = char_at(text, bytes, j);
                    if is_space(d) {
                        break;
                    }
                    j += d.len_utf8();
                }
                _ => break,
            }
        }
        out.push(Token {
            kind: TokKind::Word(&text[start..j]),
            start,
            end: j,
        });
        i = j;
    }
    Ok(Lexed {
        tokens: out,
        newlines,
    })
}

/// Reads the string literal whose opening quote is at `start`, pushing its token; returns where the text
/// goes on, or `None` when the string is not closed.
fn string<'a>(
    text: &'a str,
    start: usize,
    comments: &mut Comments<'a>,
    newlines: &mut Vec<usize>,
    out: &mut Vec<Token<'a>>,
) -> Option<usize> {
    let bytes = text.as_bytes();
    let mut j = start + 1;
    let mut escaped = false;
    // Comments inside the string, cut out of its value.
    let mut cut: Vec<(usize, usize)> = Vec::new();
    loop {
        match *bytes.get(j)? {
            b'"' => break,
            b'\\' => {
                escaped = true;
                if let Some(end) = comments.skip(j + 1, newlines) {
                    // The backslash "escapes" the comment's first (blanked) character.
                    cut.push((j + 1, end));
                    j = end;
                    continue;
                }
                if bytes.get(j + 1) == Some(&b'\n') {
                    newlines.push(j + 1);
                }
                j += 2;
            }
            b'\n' => {
                newlines.push(j);
                j += 1;
            }
            b'/' => match comments.skip(j, newlines) {
                Some(end) => {
                    cut.push((j, end));
                    j = end;
                }
                None => j += 1,
            },
            _ => j += 1,
        }
    }
    let raw = &text[start + 1..j];
    let raw: Cow<'_, str> = if cut.is_empty() {
        Cow::Borrowed(raw)
    } else {
        // A comment inside a string is removed from its value, as Mistreevous strips comments first.
        let mut kept = String::new();
        let mut at = start + 1;
        for (a, b) in cut {
            kept.push_str(&text[at..a]);
            at = b;
        }
        kept.push_str(&text[at..j]);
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
    Some(j + 1)
}

/// Finds comments the way Mistreevous's `/\/\*(.|\n)*?\*\//g` strips them: from a `/*`, the shortest run
/// up to `*/` whose body holds no `\r`, `\u{2028}` or `\u{2029}` (what `.` and `\n` together do not match).
/// Asked about positions in increasing order, it remembers what it searched so the whole scan stays linear.
struct Comments<'a> {
    text: &'a str,
    /// The first `*/` at or after some earlier comment body (`Some(None)`: there is none).
    close: Option<Option<usize>>,
    /// The first `\r`, `\u{2028}` or `\u{2029}` found at or after some earlier comment body.
    bad: Option<usize>,
    /// The text before this holds none of those, from the last body searched on.
    clean_to: usize,
}

impl<'a> Comments<'a> {
    fn new(text: &'a str) -> Self {
        Comments {
            text,
            close: None,
            bad: None,
            clean_to: 0,
        }
    }

    /// [`Comments::at`], noting the comment's newlines.
    fn skip(&mut self, at: usize, newlines: &mut Vec<usize>) -> Option<usize> {
        let end = self.at(at)?;
        let b = self.text.as_bytes();
        newlines.extend((at..end).filter(|&k| b[k] == b'\n'));
        Some(end)
    }

    /// Where the comment starting at `at` ends (just past its `*/`), if one starts there.
    fn at(&mut self, at: usize) -> Option<usize> {
        const BAD: [char; 3] = ['\r', '\u{2028}', '\u{2029}'];
        let text = self.text;
        let b = text.as_bytes();
        if b.get(at) != Some(&b'/') || b.get(at + 1) != Some(&b'*') {
            return None;
        }
        let body = at + 2;
        if self.close.is_some_and(|c| c.is_some_and(|c| c < body)) {
            self.close = None;
        }
        let close = *self
            .close
            .get_or_insert_with(|| find_pair(text, body, '*', b'/'));
        let c = close?;
        let broken = match self.bad {
            Some(x) if x >= body => x < c,
            _ => {
                let from = body.max(self.clean_to);
                match text[from..c].find(BAD) {
                    Some(p) => {
                        self.bad = Some(from + p);
                        true
                    }
                    None => {
                        self.clean_to = c;
                        false
                    }
                }
            }
        };
        (!broken).then_some(c + 2)
    }
}

/// The first position at or after `from` (a char boundary) where the ASCII characters `a`, `b` follow one
/// another: `text[from..].find("ab")`, searching for `a` with `memchr` (much faster than a substring search).
fn find_pair(text: &str, from: usize, a: char, b: u8) -> Option<usize> {
    let mut i = from;
    while let Some(k) = text[i..].find(a) {
        let p = i + k;
        if text.as_bytes().get(p + 1) == Some(&b) {
            return Some(p);
        }
        i = p + 1;
    }
    None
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
    let b = w.as_bytes();
    if b.len() >= 2 && b[0] == b'0' {
        let radix = match b[1].to_ascii_lowercase() {
            b'x' => Some(16),
            b'o' => Some(8),
            b'b' => Some(2),
            _ => None,
        };
        if let Some(radix) = radix {
            let rest = &w[2..];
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
