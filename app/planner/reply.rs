//! Reading the model's plan reply: the dictionary of MAIN_SEQUENCE, ULTIMATE_GOAL and
//! WHERE_TO_CHECK_GOAL, wherever and however the model wrote it.
//!
//! Where: in a fenced block (```python, ```json, bare ``` or any other tag; an unclosed fence runs to the
//! end of the reply), else the first `{...}` of the reply that holds the keys. How: see
//! [`super::literal`] (single, double and triple quotes, multi-line single-quoted strings, escapes,
//! trailing and missing commas, comments outside strings, bare keys). Keys match ignoring case, spaces
//! and hyphens (`main_sequence`, `MAIN_SEQUENCE`, `Main Sequence`); a dictionary nested one or two levels
//! down (`{"plan": {...}}`) is found too, and so are the three keys written without a dictionary, as
//! assignments or labels at the start of lines (`MAIN_SEQUENCE = '''...'''`). MAIN_SEQUENCE is MDSL
//! text: a string, a list of lines, or MDSL written without quotes.

use super::literal::{Lit, LitError, Reader, Spanned};
use crate::format::line_col;
use crate::format::LineIndex;
use serde::{Deserialize, Serialize};
use std::fmt;

/// What the model answered, read from its reply.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct PlanReply {
    /// The main sequence as MDSL text: one or more nodes (or a full `root { ... }`).
    pub main_sequence: String,
    /// The visual state that shows the task is done (GoalCheck's first argument).
    pub ultimate_goal: String,
    /// The location from which the goal is checked (GoalCheck's second argument).
    pub where_to_check_goal: String,
}

/// Why a reply could not be read: what is wrong and, when it is about one place, where (1-based line
/// and column in the reply text; 0 when not about a place).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReplyError {
    /// 1-based line in the reply; 0 when the error is not about one place.
    pub line: u32,
    /// 1-based column in the reply, in characters; 0 when not about one place.
    pub col: u32,
    /// What is wrong; positions it mentions are `line:col` in the reply.
    pub message: String,
}

impl fmt::Display for ReplyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for ReplyError {}

/// The three keys, as the prompt writes them.
const KEYS: [&str; 3] = ["MAIN_SEQUENCE", "ULTIMATE_GOAL", "WHERE_TO_CHECK_GOAL"];

/// At most this many `{` are tried as the start of the dictionary in one region.
const MAX_ATTEMPTS: usize = 32;

/// A key as compared: lower case, spaces and hyphens as underscores, surrounding space dropped.
fn norm_key(k: &str) -> String {
    k.trim()
        .chars()
        .map(|c| match c {
            ' ' | '-' => '_',
            c => c.to_ascii_lowercase(),
        })
        .collect()
}

fn has_any_key(entries: &[(Spanned, Spanned)]) -> bool {
    entries.iter().any(|(k, _)| match &k.lit {
        Lit::Str(s) => KEYS.iter().any(|w| norm_key(s) == w.to_ascii_lowercase()),
        _ => false,
    })
}

/// The dictionary holding the keys: the value itself, or one nested at most two levels down.
fn find_plan_dict(v: &Spanned, depth: usize) -> Option<(&[(Spanned, Spanned)], usize)> {
    let Lit::Dict(entries) = &v.lit else {
        return None;
    };
    if has_any_key(entries) {
        return Some((entries, v.start));
    }
    if depth == 0 {
        return None;
    }
    entries
        .iter()
        .find_map(|(_, val)| find_plan_dict(val, depth - 1))
}

/// The fenced blocks of a reply: (content start, content end) byte ranges.
fn fences(text: &str) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut from = 0;
    while let Some(i) = text[from..].find("```") {
        let open = from + i;
        let mut after_ticks = open + 3;
        while text[after_ticks..].starts_with('`') {
            after_ticks += 1;
        }
        // The info string (language tag) runs to the end of the line.
        let content_start = match text[after_ticks..].find('\n') {
            Some(k) => after_ticks + k + 1,
            None => text.len(),
        };
        match text[content_start..].find("```") {
            Some(k) => {
                let end = content_start + k;
                out.push((content_start, end));
                from = end + 3;
            }
            None => {
                out.push((content_start, text.len()));
                break;
            }
        }
        if from >= text.len() {
            break;
        }
    }
    out
}

/// A candidate failed to read: its error, and whether the text from its start mentions MAIN_SEQUENCE
/// (so that the error is about the plan and not about some other brace in the reply).
struct Failure {
    error: LitError,
    about_plan: bool,
}

/// Tries the `{` of `text[start..end]` in order until one reads as a dictionary holding a key.
fn search(
    lines: &LineIndex<'_>,
    start: usize,
    end: usize,
    failures: &mut Vec<Failure>,
    others: &mut Vec<usize>,
) -> Option<(Vec<(Spanned, Spanned)>, usize)> {
    let text = lines.text();
    let mut from = start;
    for _ in 0..MAX_ATTEMPTS {
        let i = from + text[from..end].find('{')?;
        let mut r = Reader::new(lines, i, end);
        match r.value() {
            Ok(v) => {
                if let Some((entries, at)) = find_plan_dict(&v, 2) {
                    return Some((entries.to_vec(), at));
                }
                others.push(v.start);
                from = r.pos().max(i + 1);
            }
            Err(error) => {
                let about_plan = text[i..end].to_ascii_lowercase().contains("main_sequence")
                    || text[i..end].to_ascii_lowercase().contains("main sequence");
                failures.push(Failure { error, about_plan });
                from = i + 1;
            }
        }
        if from >= end {
            return None;
        }
    }
    None
}

/// The keys written as assignments or labels at the start of lines, without a dictionary around them
/// (`MAIN_SEQUENCE = '''...'''`, `"ULTIMATE_GOAL": "..."`): the entries when all three are there.
fn assignments(lines: &LineIndex<'_>) -> Option<(Vec<(Spanned, Spanned)>, usize)> {
    let text = lines.text();
    let lower = text.to_ascii_lowercase();
    let mut entries = Vec::new();
    let mut first = text.len();
    for key in KEYS {
        let k = key.to_ascii_lowercase();
        let mut from = 0;
        let mut found = None;
        let mut attempts = 0;
        while let Some(i) = lower[from..].find(&k).map(|i| i + from) {
            from = i + k.len();
            // Only white space and quote or list marks between the start of the line and the key (looked at
            // backwards from the key, so the scan stops at the first other character, near the key).
            let lead_ok = text[..i]
                .chars()
                .rev()
                .take_while(|&c| c != '\n')
                .all(|c| c.is_whitespace() || matches!(c, '"' | '\'' | '*' | '-' | '`'));
            if !lead_ok {
                continue;
            }
            let after = &text[from..];
            let skip = after
                .find(|c: char| !matches!(c, '"' | '\'' | '*' | '`' | ' ' | '\t'))
                .unwrap_or(after.len());
            if !matches!(after[skip..].chars().next(), Some('=') | Some(':')) {
                continue;
            }
            // Each try may read to the end of the text: as many as for dictionaries, no more.
            attempts += 1;
            if attempts > MAX_ATTEMPTS {
                break;
            }
            let mut r = Reader::new(lines, from + skip + 1, text.len());
            if let Ok(v) = r.value() {
                let key_lit = Spanned {
                    lit: Lit::Str(key.to_string()),
                    start: i,
                    end: from,
                };
                found = Some((key_lit, v));
                break;
            }
        }
        let (k, v) = found?;
        first = first.min(k.start);
        entries.push((k, v));
    }
    Some((entries, first))
}

fn error_at(text: &str, at: usize, message: impl Into<String>) -> ReplyError {
    let (line, col) = line_col(text, at);
    ReplyError {
        line,
        col,
        message: message.into(),
    }
}

fn at(text: &str, offset: usize) -> String {
    let (l, c) = line_col(text, offset);
    format!("{l}:{c}")
}

/// Reads a plan reply; see the module docs for what is accepted. Errors say what is wrong and where.
pub fn parse_reply(text: &str) -> Result<PlanReply, ReplyError> {
    let mut failures = Vec::new();
    let mut others = Vec::new();
    let mut found = None;
    let lines = LineIndex::new(text);
    for (s, e) in fences(text) {
        found = search(&lines, s, e, &mut failures, &mut others);
        if found.is_some() {
            break;
        }
    }
    if found.is_none() {
        found = search(&lines, 0, text.len(), &mut failures, &mut others);
    }
    if found.is_none() {
        found = assignments(&lines);
    }
    let Some((entries, dict_at)) = found else {
        if let Some(f) = failures.iter().find(|f| f.about_plan).or(failures.first()) {
            return Err(error_at(text, f.error.at, f.error.message.clone()));
        }
        if let Some(&o) = others.first() {
            return Err(error_at(
                text,
                o,
                format!(
                    "no MAIN_SEQUENCE in the reply: the dictionary at {} has none of MAIN_SEQUENCE, ULTIMATE_GOAL, WHERE_TO_CHECK_GOAL",
                    at(text, o)
                ),
            ));
        }
        return Err(ReplyError {
            line: 0,
            col: 0,
            message: "no dictionary in the reply: expected {\"MAIN_SEQUENCE\": ..., \"ULTIMATE_GOAL\": ..., \"WHERE_TO_CHECK_GOAL\": ...}".into(),
        });
    };
    let get = |key: &str| {
        let want = key.to_ascii_lowercase();
        entries.iter().rev().find(|(k, _)| match &k.lit {
            Lit::Str(s) => norm_key(s) == want,
            _ => false,
        })
    };
    let mut missing = Vec::new();
    for k in KEYS {
        if get(k).is_none() {
            missing.push(k);
        }
    }
    if !missing.is_empty() {
        let present: Vec<&str> = KEYS
            .iter()
            .copied()
            .filter(|k| !missing.contains(k))
            .collect();
        return Err(error_at(
            text,
            dict_at,
            format!(
                "no {} in the reply (the dictionary at {} has {})",
                missing.join(" or "),
                at(text, dict_at),
                present.join(" and ")
            ),
        ));
    }
    let (main_key, main) = get(KEYS[0]).ok_or_else(|| ReplyError {
        line: 0,
        col: 0,
        message: "no MAIN_SEQUENCE in the reply".into(),
    })?;
    let main_sequence = match &main.lit {
        Lit::Str(s) | Lit::Raw(s) => s.clone(),
        Lit::List(items) => {
            let mut lines = Vec::new();
            for it in items {
                match &it.lit {
                    Lit::Str(s) | Lit::Raw(s) => lines.push(s.clone()),
                    other => {
                        return Err(error_at(
                            text,
                            it.start,
                            format!(
                                "MAIN_SEQUENCE must be MDSL text; its list holds {} at {}",
                                other.type_name(),
                                at(text, it.start)
                            ),
                        ))
                    }
                }
            }
            lines.join("\n")
        }
        other => {
            return Err(error_at(
                text,
                main.start,
                format!(
                    "MAIN_SEQUENCE (at {}) must be MDSL text in a string, found {}",
                    at(text, main_key.start),
                    other.type_name()
                ),
            ))
        }
    };
    if main_sequence.trim().is_empty() {
        return Err(error_at(
            text,
            main.start,
            format!("MAIN_SEQUENCE is empty (at {})", at(text, main.start)),
        ));
    }
    let mut strings = Vec::new();
    for k in &KEYS[1..] {
        let Some((_, v)) = get(k) else {
            return Err(ReplyError {
                line: 0,
                col: 0,
                message: format!("no {k} in the reply"),
            });
        };
        let s = match &v.lit {
            Lit::Str(s) => s.trim().to_string(),
            other => {
                return Err(error_at(
                    text,
                    v.start,
                    format!(
                        "{k} must be a string, found {} at {}",
                        other.type_name(),
                        at(text, v.start)
                    ),
                ))
            }
        };
        if s.is_empty() {
            return Err(error_at(
                text,
                v.start,
                format!("{k} is empty (at {})", at(text, v.start)),
            ));
        }
        strings.push(s);
    }
    let where_to_check_goal = strings.pop().unwrap_or_default();
    let ultimate_goal = strings.pop().unwrap_or_default();
    Ok(PlanReply {
        main_sequence,
        ultimate_goal,
        where_to_check_goal,
    })
}
