//! The planner's prompts as editable text files, and the messages built from them.
//!
//! # File format
//! A prompt file holds one or more turns, each introduced by a line `[system]`, `[user]` or `[assistant]`
//! standing alone (case and surrounding spaces do not matter). Text before the first marker is a user
//! turn (a system turn in `system.txt`), so a file without markers is one such turn; an empty file
//! contributes no turns. Each turn's text is trimmed. Placeholders are written `{{name}}` (spaces inside
//! the braces allowed); which ones a file may use is fixed per part (see [`PromptPart::placeholders`]),
//! and any other `{{word}}` is an error that names the file and line. Values are inserted in one pass, so
//! a value that itself contains `{{...}}` (an instruction, say) is sent as written.
//!
//! # The paper's prompt folder
//! The folder the paper published works unchanged: its file names (`role_prompt.txt`,
//! `environment_prompt.txt`, `output_prompt.txt`, `action_prompt.txt`, `example_prompt.txt`; `system.txt`
//! and `query.txt` are shared) are read as the same parts, and its placeholders are filled as the paper's
//! code fills them: `[ENVIRONMENT]` with the environment's JSON on one line as Python's `json.dumps`
//! writes it (the five sections, not wrapped), `[INSTRUCTION]` with the instruction as typed, `NODE_DEFINITION_PLACEHOLDER` with the raw text of the
//! scene's node-definition file (`actions.json5`). A folder must hold the parts of the plan request
//! (system to query); the parts used on their own (self-prompt, feedback, edited tree) fall back to the
//! built-in ones when it lacks them ([`PromptSet::origins`] says which came from where).
//!
//! # Parts
//! The pre-prompt parts (role, environment, output, action, example) are sent in that order after the
//! system part; each that ends with a user turn gets the acknowledgement [`ACKNOWLEDGEMENT`] as an
//! assistant turn. Then comes the filled query. The self-prompt (a visual check), the automatic feedback
//! and the edited-tree turn are used on their own (see [`crate::planner::Conversation`]).

use crate::actions::{ActionSet, DefKind, Definition};
use crate::model::{ChatRequest, Message, Part, Role};
use crate::scene::Environment;
use serde_json::Value;
use std::collections::BTreeMap;
use std::fmt;

/// The assistant's canned answer after each pre-prompt part that ends with a user turn.
pub const ACKNOWLEDGEMENT: &str = "Understood. Waiting for the next input.";

/// The sampling temperature of plan requests unless the settings say otherwise: the paper's code asks
/// GPT-4 at 0.2, so replies vary a little around the most likely plan.
pub const DEFAULT_TEMPERATURE: f32 = 0.2;

/// The nucleus-sampling `top_p` of plan requests unless the settings say otherwise (the paper's code
/// uses 0.5).
pub const DEFAULT_TOP_P: f32 = 0.5;

/// The sampling temperature of visual checks (the self-prompt): a yes/no judgement of one image should
/// not vary from one call to the next.
pub const VISUAL_TEMPERATURE: f32 = 0.0;

/// The paper's placeholders (its code replaces these words) and the value each one takes.
const PAPER_TOKENS: [(&str, &str); 3] = [
    ("[ENVIRONMENT]", "environment_json"),
    ("[INSTRUCTION]", "instruction"),
    ("NODE_DEFINITION_PLACEHOLDER", "node_definitions_file"),
];

/// One prompt file of a [`PromptSet`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum PromptPart {
    /// `system.txt`: the system turn that opens a plan conversation.
    System,
    /// `role.txt`: what the model's job is (the paper's role prompt).
    Role,
    /// `environment.txt`: how the environment description is structured (the environment prompt).
    Environment,
    /// `output.txt`: the reply format and the compiled template (the output prompt); `{{retries}}`.
    Output,
    /// `action.txt`: the robot's nodes (the action prompt); `{{node_definitions}}`.
    Action,
    /// `example.txt`: example instructions and replies (the example prompt).
    Example,
    /// `query.txt`: the last user turn; `{{environment}}` and `{{instruction}}` (required).
    Query,
    /// `self_prompt.txt`: a visual check at run time; `{{question}}` (required), the image is attached to
    /// its last user turn.
    SelfPrompt,
    /// `feedback.txt`: the automatic feedback after an unusable reply; `{{reason}}` (required).
    Feedback,
    /// `edited_tree.txt`: a later turn when the user edited the tree; `{{tree}}` and `{{feedback}}`
    /// (both required).
    EditedTree,
}

/// The placeholders of the plan conversation's parts (`environment_json` is only reachable as the
/// paper's `[ENVIRONMENT]`).
const PLAN_PLACEHOLDERS: &[&str] = &[
    "node_definitions",
    "node_definitions_file",
    "environment",
    "environment_json",
    "instruction",
    "retries",
];

impl PromptPart {
    /// Every part, in the order a plan conversation sends the ones it uses.
    pub const ALL: [PromptPart; 10] = [
        PromptPart::System,
        PromptPart::Role,
        PromptPart::Environment,
        PromptPart::Output,
        PromptPart::Action,
        PromptPart::Example,
        PromptPart::Query,
        PromptPart::SelfPrompt,
        PromptPart::Feedback,
        PromptPart::EditedTree,
    ];

    /// The pre-prompt parts, in the order they are sent after the system part.
    pub const PRE_PROMPT: [PromptPart; 5] = [
        PromptPart::Role,
        PromptPart::Environment,
        PromptPart::Output,
        PromptPart::Action,
        PromptPart::Example,
    ];

    /// The file name, e.g. `role.txt`.
    pub fn file_name(self) -> &'static str {
        match self {
            PromptPart::System => "system.txt",
            PromptPart::Role => "role.txt",
            PromptPart::Environment => "environment.txt",
            PromptPart::Output => "output.txt",
            PromptPart::Action => "action.txt",
            PromptPart::Example => "example.txt",
            PromptPart::Query => "query.txt",
            PromptPart::SelfPrompt => "self_prompt.txt",
            PromptPart::Feedback => "feedback.txt",
            PromptPart::EditedTree => "edited_tree.txt",
        }
    }

    /// The file name of this part in the paper's published prompt folder (`role_prompt.txt`, ...), for
    /// the parts the paper has.
    pub fn paper_file_name(self) -> Option<&'static str> {
        match self {
            PromptPart::System => Some("system.txt"),
            PromptPart::Role => Some("role_prompt.txt"),
            PromptPart::Environment => Some("environment_prompt.txt"),
            PromptPart::Output => Some("output_prompt.txt"),
            PromptPart::Action => Some("action_prompt.txt"),
            PromptPart::Example => Some("example_prompt.txt"),
            PromptPart::Query => Some("query.txt"),
            PromptPart::SelfPrompt | PromptPart::Feedback | PromptPart::EditedTree => None,
        }
    }

    /// The part a file name stands for: this project's name (`role.txt`) or the paper's
    /// (`role_prompt.txt`), with or without the `.txt` extension.
    pub fn from_file_name(name: &str) -> Option<PromptPart> {
        let stem = name.strip_suffix(".txt").unwrap_or(name);
        let same = |n: &str| n.strip_suffix(".txt") == Some(stem);
        PromptPart::ALL
            .into_iter()
            .find(|p| same(p.file_name()) || p.paper_file_name().is_some_and(same))
    }

    /// Whether the part belongs to the first plan request (system to query). A prompt folder must
    /// hold these; the others fall back to the built-in text when it lacks them.
    pub fn is_plan_part(self) -> bool {
        self.paper_file_name().is_some()
    }

    /// The placeholders this part may use.
    pub fn placeholders(self) -> &'static [&'static str] {
        // (The paper's words `[ENVIRONMENT]`, `[INSTRUCTION]` and `NODE_DEFINITION_PLACEHOLDER` are
        // placeholders in the plan parts too.)
        match self {
            PromptPart::SelfPrompt => &["question"],
            PromptPart::Feedback => &["reason", "retries"],
            PromptPart::EditedTree => &["tree", "feedback"],
            _ => PLAN_PLACEHOLDERS,
        }
    }

    /// The placeholders this part must use (without them the value would never reach the model).
    pub fn required(self) -> &'static [&'static str] {
        match self {
            PromptPart::Query => &["instruction"],
            PromptPart::SelfPrompt => &["question"],
            PromptPart::Feedback => &["reason"],
            PromptPart::EditedTree => &["tree", "feedback"],
            _ => &[],
        }
    }

    /// Whether the part is sent as a request's last turn, so that its last turn must be a user turn.
    fn ends_request(self) -> bool {
        matches!(
            self,
            PromptPart::Query
                | PromptPart::SelfPrompt
                | PromptPart::Feedback
                | PromptPart::EditedTree
        )
    }

    /// The text shipped in `prompts/`, embedded in the program.
    fn builtin_text(self) -> &'static str {
        match self {
            PromptPart::System => include_str!("../../prompts/system.txt"),
            PromptPart::Role => include_str!("../../prompts/role.txt"),
            PromptPart::Environment => include_str!("../../prompts/environment.txt"),
            PromptPart::Output => include_str!("../../prompts/output.txt"),
            PromptPart::Action => include_str!("../../prompts/action.txt"),
            PromptPart::Example => include_str!("../../prompts/example.txt"),
            PromptPart::Query => include_str!("../../prompts/query.txt"),
            PromptPart::SelfPrompt => include_str!("../../prompts/self_prompt.txt"),
            PromptPart::Feedback => include_str!("../../prompts/feedback.txt"),
            PromptPart::EditedTree => include_str!("../../prompts/edited_tree.txt"),
        }
    }
}

impl fmt::Display for PromptPart {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.file_name())
    }
}

/// Why prompts could not be read or filled: the file (a path, or a name such as `role.txt`), the 1-based
/// line (0 when the problem concerns the whole file or no file) and what is wrong.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PromptError {
    /// The file concerned; empty when the problem is not in a file (e.g. an empty instruction).
    pub file: String,
    /// 1-based line in the file; 0 when not about one line.
    pub line: u32,
    /// What is wrong.
    pub message: String,
}

impl PromptError {
    fn new(file: impl Into<String>, line: u32, message: impl Into<String>) -> PromptError {
        PromptError {
            file: file.into(),
            line,
            message: message.into(),
        }
    }
}

impl fmt::Display for PromptError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.file.is_empty(), self.line) {
            (true, _) => write!(f, "{}", self.message),
            (false, 0) => write!(f, "{}: {}", self.file, self.message),
            (false, l) => write!(f, "{}:{}: {}", self.file, l, self.message),
        }
    }
}

impl std::error::Error for PromptError {}

/// One turn of a prompt file, placeholders not yet filled.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Turn {
    /// Who speaks it.
    pub role: Role,
    /// The trimmed text.
    pub text: String,
}

/// One prompt file: where it came from, its text and its turns.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PromptFile {
    /// Where the text came from: a path, a file name, or `prompts/<name> (built in)`.
    pub origin: String,
    /// The text as read.
    pub text: String,
    /// The turns it holds.
    pub turns: Vec<Turn>,
}

/// A full set of prompt files, checked: every part present, no unknown placeholder, the required ones
/// used. Build it with [`PromptSet::builtin`], [`PromptSet::from_files`] or [`PromptSet::load_dir`], and
/// lay a scenario's files over it with [`PromptSet::with_overrides`] / [`PromptSet::with_overrides_from`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PromptSet {
    files: BTreeMap<PromptPart, PromptFile>,
}

impl Default for PromptSet {
    fn default() -> Self {
        PromptSet::builtin()
    }
}

impl PromptSet {
    /// The prompts shipped in `prompts/`, embedded in the program (for the web build, and wherever no
    /// prompt folder is found).
    pub fn builtin() -> PromptSet {
        let files = PromptPart::ALL
            .into_iter()
            .map(|p| {
                let origin = format!("prompts/{} (built in)", p.file_name());
                let text = p.builtin_text();
                // The shipped files are checked by the tests; should one ever be wrong, it is still sent
                // as plain text rather than failing.
                let file = parse_file(p, &origin, text).unwrap_or_else(|_| PromptFile {
                    origin: origin.clone(),
                    text: text.to_string(),
                    turns: vec![Turn {
                        role: Role::User,
                        text: text.trim().to_string(),
                    }],
                });
                (p, file)
            })
            .collect();
        PromptSet { files }
    }

    /// A set from file name -> text, in either layout (`role.txt`, `role` or the paper's
    /// `role_prompt.txt`). The plan parts (system to query) must be there; the self-prompt, feedback
    /// and edited-tree parts fall back to the built-in ones. Works without a filesystem (the web build).
    pub fn from_files(files: &BTreeMap<String, String>) -> Result<PromptSet, PromptError> {
        let mut parts: BTreeMap<PromptPart, PromptFile> = BTreeMap::new();
        for (name, text) in files {
            let part = part_named(name, name)?;
            if let Some(first) = parts.get(&part) {
                return Err(PromptError::new(
                    name,
                    0,
                    format!(
                        "{} and {name} are the same part ({}): keep one",
                        first.origin,
                        part.file_name()
                    ),
                ));
            }
            parts.insert(part, parse_file(part, name, text)?);
        }
        let builtin = PromptSet::builtin();
        for p in PromptPart::ALL {
            if parts.contains_key(&p) {
                continue;
            }
            if p.is_plan_part() {
                return Err(PromptError::new(
                    p.file_name(),
                    0,
                    format!("missing: a prompt set needs every part of the plan request (system, role, environment, output, action, example, query; the paper's names such as {} work too)", p.paper_file_name().unwrap_or(p.file_name())),
                ));
            }
            let mut f = builtin.file(p).clone();
            f.origin = format!(
                "prompts/{} (built in; the files given have no {})",
                p.file_name(),
                p.file_name()
            );
            parts.insert(p, f);
        }
        Ok(PromptSet { files: parts })
    }

    /// Reads a set from a folder in this project's layout (`role.txt`, ...) or the paper's
    /// (`role_prompt.txt`, ...). The plan parts (system to query) must be there; the self-prompt,
    /// feedback and edited-tree parts fall back to the built-in ones. Other `.txt` files are an error (a
    /// misspelt part would otherwise be ignored), and so are both names of one part; other files are
    /// ignored.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn load_dir(dir: impl AsRef<std::path::Path>) -> Result<PromptSet, PromptError> {
        let dir = dir.as_ref();
        check_dir_names(dir)?;
        let builtin = PromptSet::builtin();
        let mut parts = BTreeMap::new();
        for p in PromptPart::ALL {
            match part_path(dir, p)? {
                Some(path) => {
                    let origin = path.display().to_string();
                    let text = read_text(&path)?;
                    parts.insert(p, parse_file(p, &origin, &text)?);
                }
                None if p.is_plan_part() => {
                    // Reading the missing file gives the error that names it.
                    let path = dir.join(p.file_name());
                    read_text(&path)?;
                }
                None => {
                    let mut f = builtin.file(p).clone();
                    f.origin = format!(
                        "prompts/{} (built in; {} has no {})",
                        p.file_name(),
                        dir.display(),
                        p.file_name()
                    );
                    parts.insert(p, f);
                }
            }
        }
        Ok(PromptSet { files: parts })
    }

    /// Where each part came from (a path, a file name, or `prompts/<name> (built in)`), in the order of
    /// [`PromptPart::ALL`].
    pub fn origins(&self) -> Vec<(PromptPart, String)> {
        PromptPart::ALL
            .into_iter()
            .map(|p| (p, self.file(p).origin.clone()))
            .collect()
    }

    /// This set with some parts replaced: file name (`action.txt` or `action`) -> text. An unknown name is
    /// an error. Works without a filesystem (the web build).
    pub fn with_overrides(
        &self,
        files: &BTreeMap<String, String>,
    ) -> Result<PromptSet, PromptError> {
        let mut out = self.clone();
        for (name, text) in files {
            let part = part_named(name, name)?;
            out.files.insert(part, parse_file(part, name, text)?);
        }
        Ok(out)
    }

    /// This set with the parts found in `dir` replaced (a scenario's `<scene>/prompts/`: the paper's
    /// customisation of the action and environment prompts per scenario). A missing folder changes
    /// nothing.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn with_overrides_from(
        &self,
        dir: impl AsRef<std::path::Path>,
    ) -> Result<PromptSet, PromptError> {
        let dir = dir.as_ref();
        if !dir.is_dir() {
            return Ok(self.clone());
        }
        check_dir_names(dir)?;
        let mut out = self.clone();
        for p in PromptPart::ALL {
            if let Some(path) = part_path(dir, p)? {
                let origin = path.display().to_string();
                let text = read_text(&path)?;
                out.files.insert(p, parse_file(p, &origin, &text)?);
            }
        }
        Ok(out)
    }

    /// One part's file.
    pub fn file(&self, part: PromptPart) -> &PromptFile {
        // Every constructor fills every part; the builtin text is the fallback all the same.
        match self.files.get(&part) {
            Some(f) => f,
            None => {
                static EMPTY: PromptFile = PromptFile {
                    origin: String::new(),
                    text: String::new(),
                    turns: Vec::new(),
                };
                &EMPTY
            }
        }
    }

    /// One part's turns with its placeholders filled from `values` (name -> value).
    pub fn fill(&self, part: PromptPart, values: &[(&str, &str)]) -> Vec<Message> {
        self.file(part)
            .turns
            .iter()
            .map(|t| Message::text(t.role, fill(&t.text, values)))
            .collect()
    }
}

fn part_named(name: &str, origin: &str) -> Result<PromptPart, PromptError> {
    PromptPart::from_file_name(name).ok_or_else(|| {
        let names: Vec<&str> = PromptPart::ALL.iter().map(|p| p.file_name()).collect();
        PromptError::new(
            origin,
            0,
            format!(
                "'{name}' is not a prompt part; the parts are {}",
                names.join(", ")
            ),
        )
    })
}

/// The file of `part` in `dir` under either name; both names at once is an error.
#[cfg(not(target_arch = "wasm32"))]
fn part_path(
    dir: &std::path::Path,
    part: PromptPart,
) -> Result<Option<std::path::PathBuf>, PromptError> {
    let ours = dir.join(part.file_name());
    let paper = part
        .paper_file_name()
        .filter(|n| *n != part.file_name())
        .map(|n| dir.join(n));
    match (ours.is_file(), paper.filter(|p| p.is_file())) {
        (true, Some(p)) => Err(PromptError::new(
            p.display().to_string(),
            0,
            format!(
                "{} is there too and is the same part: keep one",
                ours.display()
            ),
        )),
        (true, None) => Ok(Some(ours)),
        (false, Some(p)) => Ok(Some(p)),
        (false, None) => Ok(None),
    }
}

#[cfg(not(target_arch = "wasm32"))]
fn read_text(path: &std::path::Path) -> Result<String, PromptError> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        PromptError::new(path.display().to_string(), 0, format!("cannot read: {e}"))
    })?;
    Ok(text.replace("\r\n", "\n"))
}

#[cfg(not(target_arch = "wasm32"))]
fn check_dir_names(dir: &std::path::Path) -> Result<(), PromptError> {
    let entries = std::fs::read_dir(dir)
        .map_err(|e| PromptError::new(dir.display().to_string(), 0, format!("cannot read: {e}")))?;
    let mut names: Vec<String> = entries
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".txt"))
        .collect();
    names.sort();
    for n in names {
        part_named(&n, &dir.join(&n).display().to_string())?;
    }
    Ok(())
}

/// The role a marker line stands for: `[user]`, `[assistant]`, `[system]` alone on the line.
fn marker(line: &str) -> Option<Role> {
    match line.trim().to_ascii_lowercase().as_str() {
        "[user]" => Some(Role::User),
        "[assistant]" => Some(Role::Assistant),
        "[system]" => Some(Role::System),
        _ => None,
    }
}

/// The `{{name}}` placeholders of a line: (name, 1-based column of the braces).
fn placeholders_in(line: &str) -> Vec<(String, u32)> {
    let mut out = Vec::new();
    let mut rest = line;
    let mut offset = 0;
    while let Some(i) = rest.find("{{") {
        let after = &rest[i + 2..];
        if let Some(j) = after.find("}}") {
            let name = after[..j].trim();
            if !name.is_empty() && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                let col = line[..offset + i].chars().count() as u32 + 1;
                out.push((name.to_string(), col));
                offset += i + 2 + j + 2;
                rest = &line[offset..];
                continue;
            }
        }
        offset += i + 2;
        rest = &line[offset..];
    }
    out
}

/// Splits a file into turns and checks its placeholders.
fn parse_file(part: PromptPart, origin: &str, text: &str) -> Result<PromptFile, PromptError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let allowed = part.placeholders();
    // Text before the first marker: the system turn in system.txt (the paper's system.txt has no
    // marker), a user turn elsewhere.
    let first_role = if part == PromptPart::System {
        Role::System
    } else {
        Role::User
    };
    let mut used: Vec<String> = Vec::new();
    let mut turns: Vec<(Role, u32, Vec<&str>)> = Vec::new();
    let mut current: Option<(Role, u32, Vec<&str>)> = None;
    for (i, line) in text.lines().enumerate() {
        let n = i as u32 + 1;
        if let Some(role) = marker(line) {
            if let Some(t) = current.take() {
                turns.push(t);
            }
            current = Some((role, n, Vec::new()));
            continue;
        }
        for (name, col) in placeholders_in(line) {
            if !allowed.contains(&name.as_str()) {
                let list: Vec<String> = allowed.iter().map(|a| format!("{{{{{a}}}}}")).collect();
                return Err(PromptError::new(
                    origin,
                    n,
                    format!(
                        "unknown placeholder {{{{{name}}}}} at column {col}; {} may use {}",
                        part.file_name(),
                        list.join(", ")
                    ),
                ));
            }
            used.push(name);
        }
        if allowed.contains(&"instruction") {
            for (token, name) in PAPER_TOKENS {
                if line.contains(token) {
                    used.push(name.to_string());
                }
            }
        }
        match &mut current {
            Some((_, _, lines)) => lines.push(line),
            None if line.trim().is_empty() => {}
            None => current = Some((first_role, n, vec![line])),
        }
    }
    if let Some(t) = current.take() {
        turns.push(t);
    }
    let mut out = Vec::new();
    for (role, line, lines) in turns {
        let body = lines.join("\n").trim().to_string();
        if body.is_empty() {
            return Err(PromptError::new(
                origin,
                line,
                format!("the [{}] turn is empty", role.as_str()),
            ));
        }
        out.push(Turn { role, text: body });
    }
    for r in part.required() {
        if !used.iter().any(|u| u == r) {
            return Err(PromptError::new(
                origin,
                0,
                format!(
                    "{} must contain {{{{{r}}}}}{}, or the value would never reach the model",
                    part.file_name(),
                    PAPER_TOKENS
                        .iter()
                        .find(|(_, n)| n == r)
                        .map(|(t, _)| format!(" (or the paper's {t})"))
                        .unwrap_or_default()
                ),
            ));
        }
    }
    if part.ends_request() && out.last().is_some_and(|t| t.role != Role::User) {
        return Err(PromptError::new(
            origin,
            0,
            format!(
                "the last turn of {} must be a [user] turn: it is the turn the model answers",
                part.file_name()
            ),
        ));
    }
    Ok(PromptFile {
        origin: origin.to_string(),
        text: text.to_string(),
        turns: out,
    })
}

/// Replaces every `{{name}}` whose name is in `values`, and the paper's placeholders
/// (`[ENVIRONMENT]`, `[INSTRUCTION]`, `NODE_DEFINITION_PLACEHOLDER`) whose value is there, in one pass
/// (inserted values are not scanned again). Other text, including unknown placeholders, is kept.
pub fn fill(text: &str, values: &[(&str, &str)]) -> String {
    let value = |name: &str| values.iter().find(|(k, _)| *k == name).map(|(_, v)| *v);
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    loop {
        // The nearest of `{{` and the paper's words that have a value.
        let mut next: Option<(usize, &str, Option<&str>)> =
            rest.find("{{").map(|i| (i, "{{", None));
        for (token, name) in PAPER_TOKENS {
            if let (Some(i), Some(v)) = (rest.find(token), value(name)) {
                if next.is_none_or(|(j, _, _)| i < j) {
                    next = Some((i, token, Some(v)));
                }
            }
        }
        let Some((i, token, paper_value)) = next else {
            break;
        };
        out.push_str(&rest[..i]);
        let after = &rest[i + token.len()..];
        if let Some(v) = paper_value {
            out.push_str(v);
            rest = after;
            continue;
        }
        if let Some(j) = after.find("}}") {
            if let Some(v) = value(after[..j].trim()) {
                out.push_str(v);
                rest = &after[j + 2..];
                continue;
            }
        }
        out.push_str("{{");
        rest = after;
    }
    out.push_str(rest);
    out
}

/// An environment as the planner may see it; implemented for [`Environment`] and for its JSON.
pub trait EnvironmentView {
    /// The five sections (semantic_map_locations, objects_metadata, assets_metadata,
    /// asset_object_relations, location_asset_relations), without this project's simulation extension
    /// (which holds ground truth the robot must find out by looking) and without `_`-prefixed
    /// documentation members such as `_note`.
    fn planner_value(&self) -> Value;
}

impl EnvironmentView for Environment {
    fn planner_value(&self) -> Value {
        strip_doc_keys(self.planner_view())
    }
}

impl EnvironmentView for Value {
    fn planner_value(&self) -> Value {
        match Environment::from_value(self.clone()) {
            Ok(env) => env.planner_value(),
            Err(_) => strip_doc_keys(self.clone()),
        }
    }
}

fn strip_doc_keys(v: Value) -> Value {
    match v {
        Value::Object(m) => Value::Object(
            m.into_iter()
                .filter(|(k, _)| !k.starts_with('_'))
                .map(|(k, v)| (k, strip_doc_keys(v)))
                .collect(),
        ),
        Value::Array(a) => Value::Array(a.into_iter().map(strip_doc_keys).collect()),
        v => v,
    }
}

/// The `{{environment}}` text: the planner's view wrapped under `"environment"` as in the paper's
/// environment prompt, pretty-printed JSON.
pub fn environment_text(environment: &dyn EnvironmentView) -> String {
    let mut top = serde_json::Map::new();
    top.insert(
        crate::scene::ENVIRONMENT_KEY.to_string(),
        environment.planner_value(),
    );
    serde_json::to_string_pretty(&Value::Object(top)).unwrap_or_default()
}

/// How a definition is called in a tree: conditions that change the world (GoalCheck navigates) are
/// called as actions, as the paper's template does and the verifier requires.
fn call_keyword(d: &Definition) -> &'static str {
    match d.kind {
        DefKind::Action => "action",
        DefKind::Condition if d.effects.is_empty() => "condition",
        DefKind::Condition => "action",
    }
}

fn render_definition(d: &Definition, out: &mut String) {
    out.push_str("- ");
    out.push_str(call_keyword(d));
    out.push_str(" [");
    out.push_str(&d.name);
    for a in &d.args {
        out.push_str(", \"@");
        out.push_str(&a.name);
        out.push('"');
    }
    out.push(']');
    let desc = d.description.trim();
    if !desc.is_empty() {
        out.push_str("\n    ");
        out.push_str(desc);
    }
    if d.kind == DefKind::Condition && !d.effects.is_empty() {
        out.push_str("\n    (Written as an action because it moves the robot.)");
    }
    out.push('\n');
}

/// The `{{node_definitions}}` text: the actions, then the conditions, each with its call form (node
/// name and arguments in order) and its description.
pub fn node_definitions_text(actions: &ActionSet) -> String {
    let mut out = String::new();
    for (title, kind) in [
        ("Actions:", DefKind::Action),
        ("Conditions:", DefKind::Condition),
    ] {
        let defs: Vec<&Definition> = actions
            .definitions()
            .iter()
            .filter(|d| d.kind == kind)
            .collect();
        if defs.is_empty() {
            continue;
        }
        if !out.is_empty() {
            out.push('\n');
        }
        out.push_str(title);
        out.push('\n');
        for d in defs {
            render_definition(d, &mut out);
        }
    }
    out.trim_end().to_string()
}

/// JSON on one line as Python's `json.dumps` writes it (`{"a": [1, 2]}`): what the paper's code puts in
/// place of `[ENVIRONMENT]`.
fn python_json(v: &Value) -> String {
    match v {
        Value::Object(m) => {
            let items: Vec<String> = m
                .iter()
                .map(|(k, v)| {
                    format!(
                        "{}: {}",
                        serde_json::to_string(k).unwrap_or_default(),
                        python_json(v)
                    )
                })
                .collect();
            format!("{{{}}}", items.join(", "))
        }
        Value::Array(a) => {
            let items: Vec<String> = a.iter().map(python_json).collect();
            format!("[{}]", items.join(", "))
        }
        v => serde_json::to_string(v).unwrap_or_default(),
    }
}

/// The node-definition file as the paper writes it (JSON5: `"Actions"` and `"Conditions"`, each node's
/// description as the comment after `"Node"`, its arguments as `"@name": ""`), rendered from the
/// definitions: what `NODE_DEFINITION_PLACEHOLDER` stands for when the file's own text is not at hand
/// (a scene built in memory or edited in the app).
pub fn node_definitions_file_text(actions: &ActionSet) -> String {
    let mut out = String::from("{\n");
    let groups = [
        ("Actions", DefKind::Action),
        ("Conditions", DefKind::Condition),
    ];
    for (gi, (title, kind)) in groups.iter().enumerate() {
        out.push_str(&format!("    \"{title}\": [\n"));
        let defs: Vec<&Definition> = actions
            .definitions()
            .iter()
            .filter(|d| d.kind == *kind)
            .collect();
        for (i, d) in defs.iter().enumerate() {
            let name = serde_json::to_string(&d.name).unwrap_or_default();
            out.push_str(&format!("        {{\n            \"Node\": {name},"));
            let desc: Vec<&str> = d.description.split_whitespace().collect();
            if !desc.is_empty() {
                out.push_str(" //");
                out.push_str(&desc.join(" "));
            }
            out.push('\n');
            for a in &d.args {
                let key = serde_json::to_string(&format!("@{}", a.name)).unwrap_or_default();
                out.push_str(&format!("            {key}: \"\",\n"));
            }
            out.push_str("        }");
            if i + 1 < defs.len() {
                out.push(',');
            }
            out.push('\n');
        }
        out.push_str("    ]");
        if gi + 1 < groups.len() {
            out.push(',');
        }
        out.push('\n');
    }
    out.push('}');
    out
}

/// The messages of a first plan request: the system part, the pre-prompt parts (each followed by the
/// acknowledgement when it ends with a user turn), and the filled query as the last user turn. The
/// paper's `NODE_DEFINITION_PLACEHOLDER` gets [`node_definitions_file_text`]; use
/// [`build_plan_messages_with`] to give it the scene file's own text.
pub fn build_plan_messages(
    prompts: &PromptSet,
    environment: &dyn EnvironmentView,
    actions: &ActionSet,
    instruction: &str,
    retries: u32,
) -> Result<Vec<Message>, PromptError> {
    build_plan_messages_with(prompts, environment, actions, None, instruction, retries)
}

/// [`build_plan_messages`] with the raw text of the scene's node-definition file (`actions.json5`), which
/// the paper's `NODE_DEFINITION_PLACEHOLDER` (and `{{node_definitions_file}}`) stands for, as the paper's
/// code inserts it; `None` renders it from the definitions.
pub fn build_plan_messages_with(
    prompts: &PromptSet,
    environment: &dyn EnvironmentView,
    actions: &ActionSet,
    actions_file: Option<&str>,
    instruction: &str,
    retries: u32,
) -> Result<Vec<Message>, PromptError> {
    let instruction = instruction.trim();
    if instruction.is_empty() {
        return Err(PromptError::new("", 0, "the instruction is empty"));
    }
    let env = environment_text(environment);
    let env_json = python_json(&environment.planner_value());
    let defs = node_definitions_text(actions);
    let defs_file = match actions_file {
        Some(t) => t.trim().to_string(),
        None => node_definitions_file_text(actions),
    };
    let retries = retries.to_string();
    let values = [
        ("node_definitions", defs.as_str()),
        ("node_definitions_file", defs_file.as_str()),
        ("environment", env.as_str()),
        ("environment_json", env_json.as_str()),
        ("instruction", instruction),
        ("retries", retries.as_str()),
    ];
    let mut out = prompts.fill(PromptPart::System, &values);
    for part in PromptPart::PRE_PROMPT {
        let turns = prompts.fill(part, &values);
        let needs_ack = turns.last().is_some_and(|m| m.role == Role::User);
        out.extend(turns);
        if needs_ack {
            out.push(Message::text(Role::Assistant, ACKNOWLEDGEMENT));
        }
    }
    let query = prompts.fill(PromptPart::Query, &values);
    if query.last().is_none_or(|m| m.role != Role::User) {
        return Err(PromptError::new(
            prompts.file(PromptPart::Query).origin.clone(),
            0,
            "the query has no [user] turn",
        ));
    }
    out.extend(query);
    Ok(out)
}

/// The request for one visual check (the paper's self-prompting): the self-prompt with `question`
/// filled in and the camera image (PNG) attached to its last user turn, at [`VISUAL_TEMPERATURE`].
pub fn self_prompt_request(prompts: &PromptSet, question: &str, png: &[u8]) -> ChatRequest {
    let mut messages = prompts.fill(PromptPart::SelfPrompt, &[("question", question.trim())]);
    match messages.last_mut() {
        Some(m) if m.role == Role::User => m.parts.push(Part::png(png)),
        _ => messages.push(Message {
            role: Role::User,
            parts: vec![Part::text(question.trim()), Part::png(png)],
        }),
    }
    ChatRequest {
        messages,
        temperature: Some(VISUAL_TEMPERATURE),
        top_p: None,
        max_tokens: None,
    }
}

/// Where the CLI and the app read prompts from: `flag` (`--prompts DIR`), else the environment variable
/// `BT_BUILDER_PROMPTS`, else `./prompts` when it is a folder; `None` means the built-in set.
#[cfg(not(target_arch = "wasm32"))]
pub fn prompt_dir(flag: Option<&std::path::Path>) -> Option<std::path::PathBuf> {
    if let Some(f) = flag {
        return Some(f.to_path_buf());
    }
    if let Some(v) = std::env::var_os("BT_BUILDER_PROMPTS").filter(|v| !v.is_empty()) {
        return Some(v.into());
    }
    let local = std::path::PathBuf::from("prompts");
    local.is_dir().then_some(local)
}

/// The prompts for a scene: the set from [`prompt_dir`] (or the built-in set), with the scene folder's
/// `prompts/` overrides laid over it.
#[cfg(not(target_arch = "wasm32"))]
pub fn load_prompts(
    flag: Option<&std::path::Path>,
    scene_dir: Option<&std::path::Path>,
) -> Result<PromptSet, PromptError> {
    let base = match prompt_dir(flag) {
        Some(dir) => PromptSet::load_dir(dir)?,
        None => PromptSet::builtin(),
    };
    match scene_dir {
        Some(s) => base.with_overrides_from(s.join("prompts")),
        None => Ok(base),
    }
}
