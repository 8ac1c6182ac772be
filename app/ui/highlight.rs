//! MDSL syntax highlighting for the text editor, with the parser's and verifier's findings underlined.

use crate::format::mdsl::{ATTRIBUTE_KEYWORDS, NODE_KEYWORDS};
use egui::text::{LayoutJob, TextFormat};
use egui::{Color32, FontId, Stroke};

/// A span to underline: 1-based line and column where it starts, and whether it is an error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mark {
    /// 1-based line.
    pub line: u32,
    /// 1-based column.
    pub col: u32,
    /// Red (error) or amber (warning).
    pub error: bool,
}

#[derive(Clone, Copy, PartialEq)]
enum Class {
    Plain,
    Keyword,
    Attribute,
    Str,
    Number,
    Comment,
    Punct,
    Name,
}

fn color(c: Class, dark: bool) -> Color32 {
    match (c, dark) {
        (Class::Keyword, true) => Color32::from_rgb(0x82, 0xaa, 0xff),
        (Class::Keyword, false) => Color32::from_rgb(0x1f, 0x4f, 0xb8),
        (Class::Attribute, true) => Color32::from_rgb(0xc7, 0x92, 0xea),
        (Class::Attribute, false) => Color32::from_rgb(0x7a, 0x2f, 0xa8),
        (Class::Str, true) => Color32::from_rgb(0xc3, 0xe8, 0x8d),
        (Class::Str, false) => Color32::from_rgb(0x2c, 0x7a, 0x1c),
        (Class::Number, true) => Color32::from_rgb(0xf7, 0x8c, 0x6c),
        (Class::Number, false) => Color32::from_rgb(0xa8, 0x4a, 0x1c),
        (Class::Comment, _) => Color32::from_gray(128),
        (Class::Punct, true) => Color32::from_gray(170),
        (Class::Punct, false) => Color32::from_gray(90),
        (Class::Name, true) => Color32::from_rgb(0xff, 0xcb, 0x6b),
        (Class::Name, false) => Color32::from_rgb(0x8a, 0x5a, 0x00),
        (Class::Plain, true) => Color32::from_gray(220),
        (Class::Plain, false) => Color32::from_gray(30),
    }
}

/// Classifies each byte of `text` for colouring (comments, strings, keywords, call names, numbers).
fn classify(text: &str) -> Vec<Class> {
    let b = text.as_bytes();
    let mut out = vec![Class::Plain; b.len()];
    let mut i = 0;
    let mut after_open = false; // the word right after `[` or `(` is a name
    while i < b.len() {
        if b[i] == b'/' && b.get(i + 1) == Some(&b'*') {
            let end = text[i + 2..]
                .find("*/")
                .map(|k| i + 2 + k + 2)
                .unwrap_or(b.len());
            out[i..end].fill(Class::Comment);
            i = end;
        } else if b[i] == b'"' {
            let mut j = i + 1;
            while j < b.len() && b[j] != b'"' {
                j += if b[j] == b'\\' { 2 } else { 1 };
            }
            let end = (j + 1).min(b.len());
            out[i..end].fill(Class::Str);
            i = end;
            after_open = false;
        } else if b"()[]{},".contains(&b[i]) {
            out[i] = Class::Punct;
            after_open = b[i] == b'[' || b[i] == b'(';
            i += 1;
        } else if b[i].is_ascii_whitespace() {
            i += 1;
        } else {
            let mut j = i;
            while j < b.len() && !b[j].is_ascii_whitespace() && !b"()[]{},\"".contains(&b[j]) {
                j += 1;
            }
            let word = &text[i..j];
            let lower = word.to_ascii_lowercase();
            let class = if after_open
                && !word.starts_with(|c: char| c.is_ascii_digit() || c == '-' || c == '$')
            {
                Class::Name
            } else if NODE_KEYWORDS.contains(&lower.as_str()) {
                Class::Keyword
            } else if (ATTRIBUTE_KEYWORDS.contains(&lower.as_str()) || lower == "null")
                || word == "true"
                || word == "false"
            {
                Class::Attribute
            } else if word.starts_with(|c: char| c.is_ascii_digit() || c == '-' || c == '.') {
                Class::Number
            } else {
                Class::Plain
            };
            out[i..j].fill(class);
            after_open = false;
            i = j.max(i + 1);
        }
    }
    out
}

/// Lays out MDSL with colours; each mark underlines from its position to the end of that line.
pub fn layout(text: &str, marks: &[Mark], dark: bool, font: FontId) -> LayoutJob {
    let classes = classify(text);
    // Byte ranges to underline.
    let mut under: Vec<(usize, usize, bool)> = Vec::new();
    let mut line_starts = vec![0usize];
    for (i, c) in text.char_indices() {
        if c == '\n' {
            line_starts.push(i + 1);
        }
    }
    for m in marks {
        let Some(&start) = line_starts.get(m.line.saturating_sub(1) as usize) else {
            continue;
        };
        let line_end = text[start..]
            .find('\n')
            .map(|k| start + k)
            .unwrap_or(text.len());
        let col_off = text[start..line_end]
            .char_indices()
            .nth(m.col.saturating_sub(1) as usize)
            .map(|(k, _)| k)
            .unwrap_or(line_end - start);
        let from = start + col_off;
        let to = if from >= line_end {
            (from + 1).min(text.len())
        } else {
            line_end
        };
        under.push((from, to, m.error));
    }
    let mut job = LayoutJob::default();
    let mut i = 0;
    while i < text.len() {
        let class = classes[i];
        let u = under
            .iter()
            .find(|(a, b, _)| i >= *a && i < *b)
            .map(|(_, _, e)| *e);
        let mut j = i + 1;
        while j < text.len()
            && classes[j] == class
            && under
                .iter()
                .find(|(a, b, _)| j >= *a && j < *b)
                .map(|(_, _, e)| *e)
                == u
        {
            j += 1;
        }
        while !text.is_char_boundary(j) {
            j += 1;
        }
        let mut fmt = TextFormat::simple(font.clone(), color(class, dark));
        if let Some(err) = u {
            let c = if err {
                Color32::from_rgb(0xe5, 0x48, 0x48)
            } else {
                Color32::from_rgb(0xe0, 0xa0, 0x20)
            };
            fmt.underline = Stroke::new(1.5, c);
            fmt.background = c.gamma_multiply(0.12);
        }
        job.append(&text[i..j], 0.0, fmt);
        i = j;
    }
    job
}
