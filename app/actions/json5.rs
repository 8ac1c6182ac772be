//! A small JSON5 reader that keeps comments and positions.
//!
//! The paper's action files carry each node's description in a `//` comment after `"Node": "X",`, so a
//! reader that throws comments away loses the descriptions. This one keeps, for every object member and
//! array item, the comments written between its value and the next member (or the closing bracket), and
//! the line and column of every value and key.
//!
//! Supported, as JSON5 allows: `//` and `/* */` comments; single- and double-quoted strings with JSON5
//! escapes (`\x41`, `\u0041`, surrogate pairs, `\0`, line continuations); unquoted identifier keys (with
//! `\uXXXX` escapes); trailing commas; numbers with a leading `+`, leading or trailing decimal point,
//! hexadecimal `0x..`, `Infinity` and `NaN`. Errors carry the 1-based line and column (in characters).
//! Nesting deeper than [`MAX_DEPTH`] is refused rather than risking the stack.

use crate::format::ParseError;

/// The deepest nesting of arrays and objects accepted.
pub const MAX_DEPTH: usize = 128;

/// A 1-based line and column (columns count characters).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Pos {
    /// 1-based line.
    pub line: u32,
    /// 1-based column in characters.
    pub col: u32,
}

/// A comment, without its `//` or `/* */` markers and trimmed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Comment {
    /// The comment's text.
    pub text: String,
    /// Whether it was a `/* */` block comment.
    pub block: bool,
    /// Where the comment starts.
    pub pos: Pos,
}

/// A JSON5 value.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// `null`.
    Null,
    /// `true` / `false`.
    Bool(bool),
    /// A number (JSON5 numbers are doubles; may be infinite or NaN).
    Number(f64),
    /// A string.
    String(String),
    /// An array.
    Array(Vec<Item>),
    /// An object, members in source order (duplicates kept; lookups take the last).
    Object(Vec<Member>),
}

/// A value with its position and the comments around it.
#[derive(Debug, Clone, PartialEq)]
pub struct Item {
    /// The value.
    pub value: Value,
    /// Where the value starts.
    pub pos: Pos,
    /// Comments before the value: for the document's value, and for the first item of an array.
    pub comments_before: Vec<Comment>,
    /// Comments after the value, up to the next item or the closing bracket (or the end of the document).
    pub comments_after: Vec<Comment>,
}

/// One `key: value` member of an object.
#[derive(Debug, Clone, PartialEq)]
pub struct Member {
    /// The key, unquoted and unescaped.
    pub key: String,
    /// Where the key starts.
    pub key_pos: Pos,
    /// Comments before the key (only the first member of an object has any: later ones belong to the
    /// previous member's [`Item::comments_after`]), plus any between the key and the `:`.
    pub comments_before: Vec<Comment>,
    /// The value, whose `comments_after` holds the comments up to the next member: where the paper's
    /// files put each node's description.
    pub value: Item,
}

impl Value {
    /// The member `key` of an object (the last one if repeated).
    pub fn get(&self, key: &str) -> Option<&Member> {
        match self {
            Value::Object(m) => m.iter().rev().find(|m| m.key == key),
            _ => None,
        }
    }

    /// The string, if this is one.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            Value::String(s) => Some(s),
            _ => None,
        }
    }

    /// The items, if this is an array.
    pub fn as_array(&self) -> Option<&[Item]> {
        match self {
            Value::Array(a) => Some(a),
            _ => None,
        }
    }

    /// The members, if this is an object.
    pub fn as_object(&self) -> Option<&[Member]> {
        match self {
            Value::Object(m) => Some(m),
            _ => None,
        }
    }

    /// The JSON type name, for messages.
    pub fn type_name(&self) -> &'static str {
        match self {
            Value::Null => "null",
            Value::Bool(_) => "a boolean",
            Value::Number(_) => "a number",
            Value::String(_) => "a string",
            Value::Array(_) => "an array",
            Value::Object(_) => "an object",
        }
    }

    /// The value as plain JSON (comments dropped; infinite and NaN numbers, which JSON lacks, become null;
    /// repeated keys keep the last value).
    pub fn to_json(&self) -> serde_json::Value {
        match self {
            Value::Null => serde_json::Value::Null,
            Value::Bool(b) => serde_json::Value::Bool(*b),
            Value::Number(n) => {
                if n.fract() == 0.0 && n.abs() < 9.0e15 {
                    serde_json::Value::from(*n as i64)
                } else {
                    serde_json::Number::from_f64(*n)
                        .map(serde_json::Value::Number)
                        .unwrap_or(serde_json::Value::Null)
                }
            }
            Value::String(s) => serde_json::Value::String(s.clone()),
            Value::Array(a) => {
                serde_json::Value::Array(a.iter().map(|i| i.value.to_json()).collect())
            }
            Value::Object(m) => serde_json::Value::Object(
                m.iter()
                    .map(|m| (m.key.clone(), m.value.value.to_json()))
                    .collect(),
            ),
        }
    }
}

/// Parses a JSON5 document.
pub fn parse(text: &str) -> Result<Item, ParseError> {
    let mut p = Parser {
        chars: text.chars().collect(),
        i: 0,
        line: 1,
        col: 1,
    };
    let before = p.skip()?;
    if p.peek().is_none() {
        return Err(p.error("empty document: expected a value"));
    }
    let mut item = p.item(0)?;
    item.comments_before = before;
    item.comments_after = p.skip()?;
    if let Some(c) = p.peek() {
        return Err(p.error(format!("unexpected {} after the end of the value", show(c))));
    }
    Ok(item)
}

struct Parser {
    chars: Vec<char>,
    i: usize,
    line: u32,
    col: u32,
}

fn show(c: char) -> String {
    if c.is_control() {
        format!("character U+{:04X}", c as u32)
    } else {
        format!("'{c}'")
    }
}

fn is_line_break(c: char) -> bool {
    matches!(c, '\n' | '\r' | '\u{2028}' | '\u{2029}')
}

fn is_id_start(c: char) -> bool {
    c.is_alphabetic() || c == '$' || c == '_'
}

fn is_id_part(c: char) -> bool {
    c.is_alphanumeric() || c == '$' || c == '_' || c == '\u{200C}' || c == '\u{200D}'
}

impl Parser {
    fn peek(&self) -> Option<char> {
        self.chars.get(self.i).copied()
    }

    fn peek_at(&self, n: usize) -> Option<char> {
        self.chars.get(self.i + n).copied()
    }

    fn pos(&self) -> Pos {
        Pos {
            line: self.line,
            col: self.col,
        }
    }

    fn bump(&mut self) -> Option<char> {
        let c = self.peek()?;
        self.i += 1;
        let newline = match c {
            '\r' => self.peek() != Some('\n'),
            '\n' | '\u{2028}' | '\u{2029}' => true,
            _ => false,
        };
        if newline {
            self.line += 1;
            self.col = 1;
        } else {
            self.col += 1;
        }
        Some(c)
    }

    fn error(&self, msg: impl Into<String>) -> ParseError {
        ParseError::new(self.line, self.col, msg)
    }

    fn error_at(pos: Pos, msg: impl Into<String>) -> ParseError {
        ParseError::new(pos.line, pos.col, msg)
    }

    /// Skips whitespace and comments, returning the comments.
    fn skip(&mut self) -> Result<Vec<Comment>, ParseError> {
        let mut out = Vec::new();
        loop {
            match self.peek() {
                Some(c) if c.is_whitespace() || c == '\u{FEFF}' => {
                    self.bump();
                }
                Some('/') if self.peek_at(1) == Some('/') => {
                    let pos = self.pos();
                    self.bump();
                    self.bump();
                    let mut text = String::new();
                    while let Some(c) = self.peek() {
                        if is_line_break(c) {
                            break;
                        }
                        text.push(c);
                        self.bump();
                    }
                    out.push(Comment {
                        text: text.trim().to_string(),
                        block: false,
                        pos,
                    });
                }
                Some('/') if self.peek_at(1) == Some('*') => {
                    let pos = self.pos();
                    self.bump();
                    self.bump();
                    let mut text = String::new();
                    loop {
                        match self.peek() {
                            None => {
                                return Err(Self::error_at(pos, "unterminated /* comment"));
                            }
                            Some('*') if self.peek_at(1) == Some('/') => {
                                self.bump();
                                self.bump();
                                break;
                            }
                            Some(c) => {
                                text.push(c);
                                self.bump();
                            }
                        }
                    }
                    let text = text
                        .lines()
                        .map(|l| l.trim().trim_start_matches('*').trim())
                        .filter(|l| !l.is_empty())
                        .collect::<Vec<_>>()
                        .join(" ");
                    out.push(Comment {
                        text,
                        block: true,
                        pos,
                    });
                }
                _ => return Ok(out),
            }
        }
    }

    fn item(&mut self, depth: usize) -> Result<Item, ParseError> {
        let pos = self.pos();
        let value = self.value(depth)?;
        Ok(Item {
            value,
            pos,
            comments_before: Vec::new(),
            comments_after: Vec::new(),
        })
    }

    fn value(&mut self, depth: usize) -> Result<Value, ParseError> {
        let Some(c) = self.peek() else {
            return Err(self.error("unexpected end of input: expected a value"));
        };
        match c {
            '{' | '[' if depth >= MAX_DEPTH => {
                Err(self.error(format!("nesting deeper than {MAX_DEPTH} levels")))
            }
            '{' => self.object(depth + 1),
            '[' => self.array(depth + 1),
            '"' | '\'' => Ok(Value::String(self.string()?)),
            '+' | '-' | '.' | '0'..='9' => self.number(),
            c if is_id_start(c) => {
                let pos = self.pos();
                let word = self.identifier()?;
                match word.as_str() {
                    "null" => Ok(Value::Null),
                    "true" => Ok(Value::Bool(true)),
                    "false" => Ok(Value::Bool(false)),
                    "Infinity" => Ok(Value::Number(f64::INFINITY)),
                    "NaN" => Ok(Value::Number(f64::NAN)),
                    _ => Err(Self::error_at(
                        pos,
                        format!("unexpected word '{word}': strings need quotes"),
                    )),
                }
            }
            c => Err(self.error(format!("unexpected {}: expected a value", show(c)))),
        }
    }

    fn object(&mut self, depth: usize) -> Result<Value, ParseError> {
        let open = self.pos();
        self.bump(); // '{'
        let mut members: Vec<Member> = Vec::new();
        let mut pending = self.skip()?;
        loop {
            match self.peek() {
                None => return Err(Self::error_at(open, "unclosed '{': expected '}'")),
                Some('}') => {
                    self.bump();
                    if let Some(last) = members.last_mut() {
                        last.value.comments_after.append(&mut pending);
                    }
                    return Ok(Value::Object(members));
                }
                _ => {}
            }
            let key_pos = self.pos();
            let key = match self.peek() {
                Some('"') | Some('\'') => self.string()?,
                Some(c) if is_id_start(c) || c == '\\' => self.identifier()?,
                Some(c) => {
                    return Err(
                        self.error(format!("unexpected {}: expected a key or '}}'", show(c)))
                    )
                }
                None => return Err(Self::error_at(open, "unclosed '{': expected '}'")),
            };
            let mut before = std::mem::take(&mut pending);
            before.extend(self.skip()?);
            if self.peek() != Some(':') {
                return Err(self.error(format!("expected ':' after key '{key}'")));
            }
            self.bump();
            before.extend(self.skip()?);
            if self.peek().is_none() {
                return Err(self.error(format!(
                    "unexpected end of input: expected the value of '{key}'"
                )));
            }
            let mut value = self.item(depth)?;
            value.comments_after = self.skip()?;
            members.push(Member {
                key,
                key_pos,
                comments_before: before,
                value,
            });
            match self.peek() {
                Some(',') => {
                    self.bump();
                    let more = self.skip()?;
                    if let Some(last) = members.last_mut() {
                        last.value.comments_after.extend(more);
                    }
                }
                Some('}') => {}
                None => return Err(Self::error_at(open, "unclosed '{': expected '}'")),
                Some(c) => {
                    return Err(self.error(format!("unexpected {}: expected ',' or '}}'", show(c))))
                }
            }
        }
    }

    fn array(&mut self, depth: usize) -> Result<Value, ParseError> {
        let open = self.pos();
        self.bump(); // '['
        let mut items: Vec<Item> = Vec::new();
        let mut before = self.skip()?;
        loop {
            match self.peek() {
                None => return Err(Self::error_at(open, "unclosed '[': expected ']'")),
                Some(']') => {
                    self.bump();
                    if let Some(last) = items.last_mut() {
                        last.comments_after.append(&mut before);
                    }
                    return Ok(Value::Array(items));
                }
                _ => {}
            }
            let mut item = self.item(depth)?;
            item.comments_before = std::mem::take(&mut before);
            item.comments_after = self.skip()?;
            items.push(item);
            match self.peek() {
                Some(',') => {
                    self.bump();
                    let more = self.skip()?;
                    if let Some(last) = items.last_mut() {
                        last.comments_after.extend(more);
                    }
                }
                Some(']') => {}
                None => return Err(Self::error_at(open, "unclosed '[': expected ']'")),
                Some(c) => {
                    return Err(self.error(format!("unexpected {}: expected ',' or ']'", show(c))))
                }
            }
        }
    }

    fn hex_digits(&mut self, n: usize) -> Result<u32, ParseError> {
        let mut v = 0u32;
        for _ in 0..n {
            match self.peek().and_then(|c| c.to_digit(16)) {
                Some(d) => {
                    v = v * 16 + d;
                    self.bump();
                }
                None => return Err(self.error(format!("expected {n} hexadecimal digits"))),
            }
        }
        Ok(v)
    }

    /// After a `\u`: four hex digits, joined with a following `\uDC00`-`\uDFFF` when they are a high
    /// surrogate. A lone surrogate becomes U+FFFD.
    fn unicode_escape(&mut self) -> Result<char, ParseError> {
        let hi = self.hex_digits(4)?;
        if (0xD800..0xDC00).contains(&hi)
            && self.peek() == Some('\\')
            && self.peek_at(1) == Some('u')
        {
            let save = (self.i, self.line, self.col);
            self.bump();
            self.bump();
            let lo = self.hex_digits(4)?;
            if (0xDC00..0xE000).contains(&lo) {
                let c = 0x10000 + ((hi - 0xD800) << 10) + (lo - 0xDC00);
                return Ok(char::from_u32(c).unwrap_or('\u{FFFD}'));
            }
            (self.i, self.line, self.col) = save;
            return Ok('\u{FFFD}');
        }
        Ok(char::from_u32(hi).unwrap_or('\u{FFFD}'))
    }

    fn string(&mut self) -> Result<String, ParseError> {
        let start = self.pos();
        let quote = self.bump().unwrap_or('"');
        let mut s = String::new();
        loop {
            let Some(c) = self.peek() else {
                return Err(Self::error_at(start, "unterminated string"));
            };
            if c == quote {
                self.bump();
                return Ok(s);
            }
            if c == '\n' || c == '\r' {
                return Err(self
                    .error("line break inside a string (end the string or escape it with '\\')"));
            }
            self.bump();
            if c != '\\' {
                s.push(c);
                continue;
            }
            let Some(e) = self.peek() else {
                return Err(Self::error_at(start, "unterminated string"));
            };
            match e {
                'b' => s.push('\u{8}'),
                'f' => s.push('\u{C}'),
                'n' => s.push('\n'),
                'r' => s.push('\r'),
                't' => s.push('\t'),
                'v' => s.push('\u{B}'),
                '0' if !self.peek_at(1).is_some_and(|d| d.is_ascii_digit()) => s.push('\0'),
                '0'..='9' => {
                    return Err(
                        self.error("octal and decimal escapes such as '\\1' are not allowed")
                    )
                }
                'x' => {
                    self.bump();
                    let v = self.hex_digits(2)?;
                    s.push(char::from_u32(v).unwrap_or('\u{FFFD}'));
                    continue;
                }
                'u' => {
                    self.bump();
                    let c = self.unicode_escape()?;
                    s.push(c);
                    continue;
                }
                '\r' => {
                    self.bump();
                    if self.peek() == Some('\n') {
                        self.bump();
                    }
                    continue;
                }
                '\n' | '\u{2028}' | '\u{2029}' => {}
                other => s.push(other),
            }
            self.bump();
        }
    }

    fn identifier(&mut self) -> Result<String, ParseError> {
        let mut s = String::new();
        loop {
            match self.peek() {
                Some('\\') => {
                    let pos = self.pos();
                    self.bump();
                    if self.peek() != Some('u') {
                        return Err(Self::error_at(
                            pos,
                            "expected '\\u' escape in an identifier",
                        ));
                    }
                    self.bump();
                    let c = self.unicode_escape()?;
                    let ok = if s.is_empty() {
                        is_id_start(c)
                    } else {
                        is_id_part(c)
                    };
                    if !ok {
                        return Err(Self::error_at(
                            pos,
                            format!("{} cannot appear in an identifier", show(c)),
                        ));
                    }
                    s.push(c);
                }
                Some(c) if (s.is_empty() && is_id_start(c)) || (!s.is_empty() && is_id_part(c)) => {
                    s.push(c);
                    self.bump();
                }
                _ => break,
            }
        }
        Ok(s)
    }

    fn number(&mut self) -> Result<Value, ParseError> {
        let start = self.pos();
        let mut negative = false;
        if let Some(c @ ('+' | '-')) = self.peek() {
            negative = c == '-';
            self.bump();
        }
        let magnitude = match self.peek() {
            Some('I') | Some('N') => {
                let word = self.identifier()?;
                match word.as_str() {
                    "Infinity" => f64::INFINITY,
                    "NaN" => f64::NAN,
                    _ => return Err(Self::error_at(start, format!("invalid number '{word}'"))),
                }
            }
            Some('0') if matches!(self.peek_at(1), Some('x' | 'X')) => {
                self.bump();
                self.bump();
                let mut v = 0f64;
                let mut any = false;
                while let Some(d) = self.peek().and_then(|c| c.to_digit(16)) {
                    v = v * 16.0 + d as f64;
                    any = true;
                    self.bump();
                }
                if !any {
                    return Err(self.error("expected hexadecimal digits after '0x'"));
                }
                v
            }
            _ => {
                let mut text = String::new();
                let mut int_digits = 0;
                while let Some(c) = self.peek().filter(char::is_ascii_digit) {
                    text.push(c);
                    int_digits += 1;
                    self.bump();
                }
                if int_digits > 1 && text.starts_with('0') {
                    return Err(Self::error_at(start, "numbers cannot have leading zeros"));
                }
                let mut frac_digits = 0;
                if self.peek() == Some('.') {
                    text.push('.');
                    self.bump();
                    while let Some(c) = self.peek().filter(char::is_ascii_digit) {
                        text.push(c);
                        frac_digits += 1;
                        self.bump();
                    }
                }
                if int_digits == 0 && frac_digits == 0 {
                    return Err(Self::error_at(start, "invalid number: expected digits"));
                }
                if let Some(e @ ('e' | 'E')) = self.peek() {
                    text.push(e);
                    self.bump();
                    if let Some(s @ ('+' | '-')) = self.peek() {
                        text.push(s);
                        self.bump();
                    }
                    let mut exp_digits = 0;
                    while let Some(c) = self.peek().filter(char::is_ascii_digit) {
                        text.push(c);
                        exp_digits += 1;
                        self.bump();
                    }
                    if exp_digits == 0 {
                        return Err(self.error("expected digits in the exponent"));
                    }
                }
                if text.starts_with('.') {
                    text.insert(0, '0');
                }
                if text.ends_with('.') {
                    text.push('0');
                }
                text.replace(".e", ".0e")
                    .replace(".E", ".0E")
                    .parse::<f64>()
                    .map_err(|_| Self::error_at(start, format!("invalid number '{text}'")))?
            }
        };
        if let Some(c) = self.peek() {
            if is_id_part(c) || c == '.' {
                return Err(self.error(format!("unexpected {} after a number", show(c))));
            }
        }
        Ok(Value::Number(if negative { -magnitude } else { magnitude }))
    }
}
