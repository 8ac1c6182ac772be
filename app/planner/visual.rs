//! Reading the answer to a visual check (the paper's self-prompting): yes or no, and why.
//!
//! `self_prompt.txt` asks for `{"answer": "yes" or "no", "reason": "..."}`. Also accepted: that object in
//! a fenced block or amid text, with `answer` / `result` / `value` / `satisfied` / `true` as the key
//! (`reason` / `explanation` / `why` for the reason) and a yes/no word or a boolean as the value; and
//! plain text that starts with yes or no (`Yes.`, `no - the cup is empty`, `**Yes**, ...`,
//! `Answer: no`), the rest being the reason.

use super::literal::{Lit, Reader};
use crate::format::LineIndex;
use serde::{Deserialize, Serialize};

/// The answer to a visual check.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct VisualAnswer {
    /// Whether the statement holds in the image.
    pub yes: bool,
    /// Why, as the model put it (may be empty).
    pub reason: String,
}

/// A yes/no word: `yes`, `no`, `true`, `false` (any case), with `y`/`n` only as whole answers.
fn yes_no(word: &str) -> Option<bool> {
    match word.to_ascii_lowercase().as_str() {
        "yes" | "true" | "y" | "affirmative" | "correct" => Some(true),
        "no" | "false" | "n" | "negative" | "incorrect" => Some(false),
        _ => None,
    }
}

const ANSWER_KEYS: [&str; 6] = ["answer", "result", "value", "satisfied", "true", "yes"];
const REASON_KEYS: [&str; 5] = ["reason", "explanation", "why", "reasoning", "rationale"];

fn from_dict(
    entries: &[(super::literal::Spanned, super::literal::Spanned)],
) -> Option<VisualAnswer> {
    let key_of = |k: &super::literal::Spanned| match &k.lit {
        Lit::Str(s) => Some(s.trim().to_ascii_lowercase()),
        _ => None,
    };
    let mut yes = None;
    let mut reason = String::new();
    for (k, v) in entries {
        let Some(k) = key_of(k) else { continue };
        if ANSWER_KEYS.contains(&k.as_str()) && yes.is_none() {
            yes = match &v.lit {
                Lit::Bool(b) => Some(*b),
                Lit::Str(s) => text_answer(s).map(|a| a.yes),
                _ => None,
            };
        } else if REASON_KEYS.contains(&k.as_str()) {
            if let Lit::Str(s) = &v.lit {
                reason = s.trim().to_string();
            }
        }
    }
    yes.map(|yes| VisualAnswer { yes, reason })
}

/// Plain text starting with a yes/no word (after Markdown emphasis, quotes and an `Answer:` label).
fn text_answer(text: &str) -> Option<VisualAnswer> {
    let mut t = text.trim_start();
    let strip = |s: &str| {
        s.trim_start_matches(|c: char| {
            c.is_whitespace() || matches!(c, '*' | '_' | '"' | '\'' | '`' | '>' | '-' | '#')
        })
        .to_string()
    };
    let mut owned = strip(t);
    for label in ["answer:", "answer is", "the answer is", "a:"] {
        if owned.to_ascii_lowercase().starts_with(label) {
            owned = strip(&owned[label.len()..]);
        }
    }
    t = &owned;
    let end = t.find(|c: char| !c.is_alphabetic()).unwrap_or(t.len());
    let word = &t[..end];
    let yes = yes_no(word)?;
    if word.len() == 1
        && !t[end..].trim().is_empty()
        && !t[end..].starts_with(['.', ',', ':', ';', '-', ')'])
    {
        // "Y" or "N" followed by more words is not an answer ("N cups are ...").
        return None;
    }
    let reason = t[end..]
        .trim_start_matches(|c: char| {
            c.is_whitespace()
                || matches!(
                    c,
                    '.' | ','
                        | ':'
                        | ';'
                        | '-'
                        | '*'
                        | '_'
                        | '"'
                        | '\''
                        | '!'
                        | ')'
                        | '\u{2013}'
                        | '\u{2014}'
                )
        })
        .trim()
        .to_string();
    Some(VisualAnswer { yes, reason })
}

/// Reads the model's answer to a visual check; see the module docs. Anything else is an error saying
/// why.
pub fn parse_visual_answer(reply: &str) -> Result<VisualAnswer, String> {
    let text = reply.trim();
    if text.is_empty() {
        return Err("the visual check's reply is empty".into());
    }
    let lines = LineIndex::new(text);
    let mut from = 0;
    let mut tries = 0;
    while let Some(i) = text[from..].find('{').map(|i| i + from) {
        tries += 1;
        if tries > 16 {
            break;
        }
        let mut r = Reader::new(&lines, i, text.len());
        if let Ok(v) = r.value() {
            if let Lit::Dict(entries) = &v.lit {
                if let Some(a) = from_dict(entries) {
                    return Ok(a);
                }
            }
        }
        from = i + 1;
    }
    // Text that may sit in a fence: drop the fence lines.
    let unfenced: String = text
        .lines()
        .filter(|l| !l.trim_start().starts_with("```"))
        .collect::<Vec<_>>()
        .join("\n");
    if let Some(a) = text_answer(&unfenced) {
        return Ok(a);
    }
    let shown: String = text.chars().take(80).collect();
    let more = if text.chars().count() > 80 { "..." } else { "" };
    Err(format!(
        "the visual check's reply is neither {{\"answer\": \"yes\"|\"no\", \"reason\": ...}} nor text starting with yes or no: \"{shown}{more}\""
    ))
}
