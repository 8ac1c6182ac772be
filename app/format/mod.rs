//! Tree formats: MDSL text, Mistreevous JSON definitions and BehaviorTree.CPP v4 XML.

pub mod btcpp;
pub mod json;
pub mod mdsl;

use std::fmt;

/// A parse error with the 1-based line and column where it was found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParseError {
    /// 1-based line.
    pub line: u32,
    /// 1-based column, in characters.
    pub col: u32,
    /// What is wrong, in the user's terms.
    pub message: String,
}

impl ParseError {
    /// An error at a position.
    pub fn new(line: u32, col: u32, message: impl Into<String>) -> Self {
        ParseError {
            line,
            col,
            message: message.into(),
        }
    }
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: {}", self.line, self.col, self.message)
    }
}

impl std::error::Error for ParseError {}

/// Converts a byte offset in `text` to a 1-based (line, column) pair, columns counted in characters.
pub fn line_col(text: &str, offset: usize) -> (u32, u32) {
    let offset = offset.min(text.len());
    let mut line = 1u32;
    let mut col = 1u32;
    for (i, c) in text.char_indices() {
        if i >= offset {
            break;
        }
        if c == '\n' {
            line += 1;
            col = 1;
        } else {
            col += 1;
        }
    }
    (line, col)
}

/// The tree formats this program reads and writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Mistreevous MDSL text.
    Mdsl,
    /// Mistreevous JSON definition.
    Json,
    /// BehaviorTree.CPP v4 XML.
    BtCpp,
}

impl Format {
    /// The format named on a command line: `mdsl`, `json` or `btcpp` (also `xml`).
    pub fn from_name(name: &str) -> Option<Format> {
        match name.to_ascii_lowercase().as_str() {
            "mdsl" => Some(Format::Mdsl),
            "json" => Some(Format::Json),
            "btcpp" | "xml" => Some(Format::BtCpp),
            _ => None,
        }
    }

    /// The usual file extension, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Mdsl => "mdsl",
            Format::Json => "json",
            Format::BtCpp => "xml",
        }
    }

    /// Guesses the format from a file name's extension, then from the first non-blank character of its text.
    pub fn detect(file_name: Option<&str>, text: &str) -> Format {
        if let Some(ext) = file_name.and_then(|n| n.rsplit_once('.')).map(|(_, e)| e) {
            match ext.to_ascii_lowercase().as_str() {
                "mdsl" | "bt" | "tree" => return Format::Mdsl,
                "json" => return Format::Json,
                "xml" => return Format::BtCpp,
                _ => {}
            }
        }
        let body = strip_leading_comments(text);
        match body.chars().next() {
            Some('<') => Format::BtCpp,
            Some('{') | Some('[') => Format::Json,
            _ => Format::Mdsl,
        }
    }
}

/// Skips white space and `/* */` comments at the start of a text (MDSL files often open with a comment).
fn strip_leading_comments(text: &str) -> &str {
    let mut t = text.trim_start_matches(|c: char| c.is_whitespace() || c == '\u{feff}');
    while let Some(rest) = t.strip_prefix("/*") {
        t = match rest.find("*/") {
            Some(k) => rest[k + 2..].trim_start(),
            None => "",
        };
    }
    t
}
