//! A forgiving reader of the dictionary literals models write: JSON, Python and the mixtures between.
//!
//! Accepted beyond JSON: single, double and triple quotes (single-quoted strings may span lines, as
//! model replies do), Python and JSON escapes, `r"..."` raw strings, adjacent strings and `+` joining
//! strings, trailing and missing commas, `//`, `#` and `/* */` comments outside strings, bare keys,
//! Python's `True` / `False` / `None`, tuples read as lists, and MDSL written bare as a value (from an MDSL
//! keyword to the next `,` or `}` outside brackets). Every value keeps its byte offset in the text.

use crate::format::mdsl::{ATTRIBUTE_KEYWORDS, NODE_KEYWORDS};
use crate::format::LineIndex;

/// A value read from the text.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Lit {
    /// A string, unescaped.
    Str(String),
    /// A number, as written.
    Num(String),
    /// `true` / `True` / `false` / `False`.
    Bool(bool),
    /// `null` / `None`.
    Null,
    /// A list or tuple.
    List(Vec<Spanned>),
    /// A dictionary, entries in order (duplicates kept; readers take the last).
    Dict(Vec<(Spanned, Spanned)>),
    /// MDSL written without quotes, trimmed.
    Raw(String),
}

impl Lit {
    /// What the value is, for messages.
    pub(crate) fn type_name(&self) -> &'static str {
        match self {
            Lit::Str(_) => "a string",
            Lit::Num(_) => "a number",
            Lit::Bool(_) => "a boolean",
            Lit::Null => "null",
            Lit::List(_) => "a list",
            Lit::Dict(_) => "a dictionary",
            Lit::Raw(_) => "unquoted text",
        }
    }
}

/// A value and the byte offset where it starts.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Spanned {
    /// The value.
    pub lit: Lit,
    /// Byte offset of its first character in the whole text.
    pub start: usize,
    /// Byte offset just past its last character.
    pub end: usize,
}

/// A reading error: byte offset and message (the message may name other positions itself).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct LitError {
    /// Where the problem is.
    pub at: usize,
    /// What is wrong.
    pub message: String,
}

/// How deep dictionaries and lists may nest before the reader gives up (no stack overflow on any input).
const MAX_DEPTH: usize = 64;

pub(crate) struct Reader<'a> {
    /// The whole text (positions are reported in it).
    text: &'a str,
    /// Line and column lookups in it: a reply may hold many broken candidates, each error naming a place.
    lines: &'a LineIndex<'a>,
    /// Where reading must stop (end of a fenced block).
    end: usize,
    pos: usize,
    depth: usize,
}

impl<'a> Reader<'a> {
    /// A reader of `text[start..end]` (the text `lines` indexes), reporting offsets in the whole of it.
    pub(crate) fn new(lines: &'a LineIndex<'a>, start: usize, end: usize) -> Reader<'a> {
        let text = lines.text();
        let end = end.min(text.len());
        Reader {
            text,
            lines,
            end,
            pos: start.min(end),
            depth: 0,
        }
    }

    /// Where the reader stands.
    pub(crate) fn pos(&self) -> usize {
        self.pos
    }

    /// Where `offset` is, as `line:col` (1-based, columns in characters).
    pub(crate) fn at(&self, offset: usize) -> String {
        let (l, c) = self.lines.line_col(offset);
        format!("{l}:{c}")
    }

    fn err<T>(&self, at: usize, message: impl Into<String>) -> Result<T, LitError> {
        Err(LitError {
            at,
            message: message.into(),
        })
    }

    fn rest(&self) -> &'a str {
        &self.text[self.pos..self.end]
    }

    fn peek(&self) -> Option<char> {
        self.rest().chars().next()
    }

    fn peek2(&self) -> Option<char> {
        self.rest().chars().nth(1)
    }

    fn bump(&mut self) -> Option<char> {
        let c = self.peek()?;
        self.pos += c.len_utf8();
        Some(c)
    }

    /// Skips white space and comments (`//` and `#` to the end of the line, `/* ... */`).
    pub(crate) fn skip_space(&mut self) {
        loop {
            let r = self.rest();
            if let Some(c) = r
                .chars()
                .next()
                .filter(|c| c.is_whitespace() || *c == '\u{feff}')
            {
                self.pos += c.len_utf8();
            } else if r.starts_with("//") || r.starts_with('#') {
                self.pos += r.find('\n').unwrap_or(r.len());
            } else if let Some(body) = r.strip_prefix("/*") {
                self.pos += 2 + body.find("*/").map(|k| k + 2).unwrap_or(body.len());
            } else {
                return;
            }
        }
    }

    /// Reads one value at the current position.
    pub(crate) fn value(&mut self) -> Result<Spanned, LitError> {
        self.skip_space();
        let start = self.pos;
        let Some(c) = self.peek() else {
            return self.err(start, "the text ends where a value should be");
        };
        let lit = match c {
            '{' => self.dict()?,
            '[' | '(' => self.list()?,
            '"' | '\'' => self.strings()?,
            c if string_prefix(self.rest()).is_some() && (c.is_ascii_alphabetic()) => {
                self.strings()?
            }
            c if c.is_ascii_digit() || matches!(c, '-' | '+' | '.') => self.number(),
            c if c.is_alphabetic() || c == '_' => self.word()?,
            c => {
                return self.err(start, format!("unexpected '{c}' at {}", self.at(start)));
            }
        };
        Ok(Spanned {
            lit,
            start,
            end: self.pos,
        })
    }

    fn enter(&mut self, at: usize) -> Result<(), LitError> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            return self.err(at, format!("nested more than {MAX_DEPTH} levels deep"));
        }
        Ok(())
    }

    fn dict(&mut self) -> Result<Lit, LitError> {
        let open = self.pos;
        self.enter(open)?;
        self.bump();
        let mut entries = Vec::new();
        loop {
            self.skip_space();
            let Some(c) = self.peek() else {
                return self.err(
                    open,
                    format!(
                        "the dictionary opened at {} is not closed with '}}'",
                        self.at(open)
                    ),
                );
            };
            match c {
                '}' => {
                    self.bump();
                    break;
                }
                ',' => {
                    self.bump();
                    continue;
                }
                _ => {}
            }
            let key = self.key()?;
            self.skip_space();
            match self.peek() {
                Some(':') | Some('=') => {
                    self.bump();
                }
                _ => {
                    let name = match &key.lit {
                        Lit::Str(s) | Lit::Num(s) => s.clone(),
                        other => other.type_name().to_string(),
                    };
                    let at = self.pos;
                    return self.err(
                        at,
                        format!(
                            "expected ':' after the key \"{name}\" (at {}), found {}",
                            self.at(key.start),
                            self.describe_here()
                        ),
                    );
                }
            }
            let value = self.value()?;
            entries.push((key, value));
        }
        self.depth -= 1;
        Ok(Lit::Dict(entries))
    }

    /// What stands at the current position, for messages.
    fn describe_here(&self) -> String {
        match self.peek() {
            None => "the end of the text".to_string(),
            Some(c) => format!("'{c}' at {}", self.at(self.pos)),
        }
    }

    fn key(&mut self) -> Result<Spanned, LitError> {
        let start = self.pos;
        let c = self.peek().unwrap_or(' ');
        let lit = if c == '"' || c == '\'' || string_prefix(self.rest()).is_some() {
            Lit::Str(self.string()?)
        } else if c.is_alphanumeric() || c == '_' {
            let r = self.rest();
            let n = r
                .find(|c: char| !(c.is_alphanumeric() || c == '_' || c == '-'))
                .unwrap_or(r.len());
            self.pos += n;
            Lit::Str(r[..n].to_string())
        } else {
            return self.err(
                start,
                format!(
                    "expected a key (a quoted string) at {}, found '{c}'",
                    self.at(start)
                ),
            );
        };
        Ok(Spanned {
            lit,
            start,
            end: self.pos,
        })
    }

    fn list(&mut self) -> Result<Lit, LitError> {
        let open = self.pos;
        self.enter(open)?;
        let close = if self.bump() == Some('(') { ')' } else { ']' };
        let mut items = Vec::new();
        loop {
            self.skip_space();
            match self.peek() {
                None => {
                    return self.err(
                        open,
                        format!(
                            "the list opened at {} is not closed with '{close}'",
                            self.at(open)
                        ),
                    )
                }
                Some(c) if c == close => {
                    self.bump();
                    break;
                }
                Some(',') => {
                    self.bump();
                }
                Some(c @ (']' | ')' | '}')) => {
                    let at = self.pos;
                    return self.err(
                        at,
                        format!(
                            "'{c}' at {} does not close the list opened at {}",
                            self.at(at),
                            self.at(open)
                        ),
                    );
                }
                Some(_) => items.push(self.value()?),
            }
        }
        self.depth -= 1;
        Ok(Lit::List(items))
    }

    /// One or more string literals joined (adjacent, or with `+` between them). A string followed by `:`
    /// is a key of the next entry (a comma was left out) and is not joined.
    fn strings(&mut self) -> Result<Lit, LitError> {
        let mut s = self.string()?;
        loop {
            let save = self.pos;
            self.skip_space();
            let plus = self.peek() == Some('+');
            if plus {
                self.bump();
                self.skip_space();
            }
            let next_is_string = matches!(self.peek(), Some('"') | Some('\''))
                || string_prefix(self.rest()).is_some();
            if !next_is_string {
                self.pos = save;
                break;
            }
            let before = self.pos;
            let more = self.string()?;
            if !plus {
                let after = self.pos;
                self.skip_space();
                let is_key = matches!(self.peek(), Some(':'));
                self.pos = after;
                if is_key {
                    self.pos = before;
                    break;
                }
            }
            s.push_str(&more);
        }
        Ok(Lit::Str(s))
    }

    /// One string literal: `'..'`, `".."`, `'''..'''`, `""".."""`, optionally prefixed (`r`, `u`, `b`, `f`).
    fn string(&mut self) -> Result<String, LitError> {
        let start = self.pos;
        let mut raw = false;
        if let Some(n) = string_prefix(self.rest()) {
            raw = self.rest()[..n].to_ascii_lowercase().contains('r');
            self.pos += n;
        }
        let Some(q) = self.bump() else {
            return self.err(start, "expected a string");
        };
        let triple = self.peek() == Some(q) && self.peek2() == Some(q);
        if triple {
            self.bump();
            self.bump();
        }
        let unterminated = |r: &Self| {
            r.err(
                start,
                format!("unterminated string starting at {}", r.at(start)),
            )
        };
        let mut out = String::new();
        loop {
            let Some(c) = self.bump() else {
                return unterminated(self);
            };
            if c == q {
                if triple {
                    if self.peek() == Some(q) && self.peek2() == Some(q) {
                        self.bump();
                        self.bump();
                        // A quote right before the closing three belongs to the string (`''''a''''`).
                        while self.peek() == Some(q) {
                            self.bump();
                            out.push(q);
                        }
                        return Ok(out);
                    }
                    out.push(c);
                    continue;
                }
                // An apostrophe inside a single-quoted string ('the cup's handle'): a real closing
                // quote is never followed directly by a letter.
                if q == '\'' && self.peek().is_some_and(|n| n.is_alphanumeric()) {
                    out.push(c);
                    continue;
                }
                return Ok(out);
            }
            if c == '\\' && !raw {
                let Some(e) = self.bump() else {
                    return unterminated(self);
                };
                match e {
                    'n' => out.push('\n'),
                    't' => out.push('\t'),
                    'r' => out.push('\r'),
                    'b' => out.push('\u{8}'),
                    'f' => out.push('\u{c}'),
                    '0' => out.push('\0'),
                    '\\' | '\'' | '"' | '/' => out.push(e),
                    '\n' => {}
                    'u' => {
                        let before = self.pos;
                        match self.hex(4).and_then(char::from_u32) {
                            Some(ch) => out.push(ch),
                            // Consumed digits that name no character (a lone surrogate).
                            None if self.pos > before => out.push('\u{fffd}'),
                            None => out.push_str("\\u"),
                        }
                    }
                    'x' => match self.hex(2).and_then(char::from_u32) {
                        Some(ch) => out.push(ch),
                        None => out.push_str("\\x"),
                    },
                    other => {
                        out.push('\\');
                        out.push(other);
                    }
                }
                continue;
            }
            out.push(c);
        }
    }

    /// Reads `n` hex digits (advancing past them); `None` when they are not all hex digits.
    fn hex(&mut self, n: usize) -> Option<u32> {
        let r = self.rest();
        let digits = r.get(..n)?;
        if !digits.chars().all(|c| c.is_ascii_hexdigit()) {
            return None;
        }
        let v = u32::from_str_radix(digits, 16).ok()?;
        self.pos += n;
        // A high surrogate followed by `\uDC00`-`\uDFFF`: combine the pair.
        if (0xD800..0xDC00).contains(&v) {
            let r = self.rest();
            if let Some(lo) = r
                .strip_prefix("\\u")
                .and_then(|x| x.get(..4))
                .filter(|x| x.chars().all(|c| c.is_ascii_hexdigit()))
                .and_then(|x| u32::from_str_radix(x, 16).ok())
                .filter(|lo| (0xDC00..0xE000).contains(lo))
            {
                self.pos += 6;
                return Some(0x10000 + ((v - 0xD800) << 10) + (lo - 0xDC00));
            }
            return None;
        }
        Some(v)
    }

    fn number(&mut self) -> Lit {
        let r = self.rest();
        let n = r
            .find(|c: char| !(c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '+' | '_')))
            .unwrap_or(r.len());
        let n = n.max(1);
        self.pos += n;
        Lit::Num(r[..n].to_string())
    }

    fn word(&mut self) -> Result<Lit, LitError> {
        let start = self.pos;
        let r = self.rest();
        let n = r
            .find(|c: char| !(c.is_alphanumeric() || c == '_'))
            .unwrap_or(r.len());
        let w = &r[..n];
        let lit = match w {
            "true" | "True" => Lit::Bool(true),
            "false" | "False" => Lit::Bool(false),
            "null" | "None" | "nil" | "undefined" => Lit::Null,
            w if NODE_KEYWORDS.iter().any(|k| k.eq_ignore_ascii_case(w)) => {
                return self.raw_mdsl();
            }
            w => {
                return self.err(
                    start,
                    format!(
                        "unexpected word '{w}' at {}: strings must be in quotes",
                        self.at(start)
                    ),
                )
            }
        };
        self.pos += n;
        Ok(lit)
    }

    /// MDSL written as a bare value: up to a `,` or closing bracket outside brackets and strings, or a
    /// quote outside brackets (the next key when a comma was left out).
    fn raw_mdsl(&mut self) -> Result<Lit, LitError> {
        let start = self.pos;
        let mut depth: Vec<(char, usize)> = Vec::new();
        while let Some(c) = self.peek() {
            let at = self.pos;
            match c {
                '"' if !depth.is_empty() => {
                    self.bump();
                    let r = self.rest();
                    match r.find('"') {
                        Some(k) => self.pos += k + 1,
                        None => {
                            return self.err(
                                at,
                                format!("unterminated string starting at {}", self.at(at)),
                            )
                        }
                    }
                    continue;
                }
                '"' | '\'' | ',' if depth.is_empty() => break,
                '\n' if depth.is_empty() && !self.mdsl_continues() => break,
                '{' | '[' | '(' => depth.push((c, at)),
                '}' | ']' | ')' if depth.is_empty() => break,
                '}' | ']' | ')' => {
                    depth.pop();
                }
                '/' if self.rest().starts_with("/*") => {
                    let body = &self.rest()[2..];
                    self.pos += 2 + body.find("*/").map(|k| k + 2).unwrap_or(body.len());
                    continue;
                }
                _ => {}
            }
            self.bump();
        }
        if let Some((c, at)) = depth.last() {
            return self.err(
                *at,
                format!(
                    "the '{c}' at {} in the unquoted MDSL is not closed",
                    self.at(*at)
                ),
            );
        }
        Ok(Lit::Raw(self.text[start..self.pos].trim().to_string()))
    }
}

impl Reader<'_> {
    /// At a line break of bare MDSL: whether the next line goes on with MDSL (a node or attribute
    /// keyword, a closing brace, a comment) rather than the next entry (`ULTIMATE_GOAL: ...`).
    fn mdsl_continues(&self) -> bool {
        let next = self.rest()[1..].trim_start();
        if next.starts_with(['}', ']', ')']) || next.starts_with("/*") {
            return true;
        }
        let word: String = next
            .chars()
            .take_while(|c| c.is_ascii_alphabetic())
            .collect();
        !word.is_empty()
            && NODE_KEYWORDS
                .iter()
                .chain(ATTRIBUTE_KEYWORDS.iter())
                .any(|k| k.eq_ignore_ascii_case(&word))
    }
}

/// The length of a string prefix (`r`, `u`, `b`, `f`, `rb`, ...) directly followed by a quote.
fn string_prefix(s: &str) -> Option<usize> {
    let b = s.as_bytes();
    let mut n = 0;
    while n < 2 && n < b.len() && matches!(b[n].to_ascii_lowercase(), b'r' | b'u' | b'b' | b'f') {
        n += 1;
    }
    (n > 0 && matches!(b.get(n), Some(b'"') | Some(b'\''))).then_some(n)
}
