//! Action and condition definitions: the paper's JSON5 form, plus this project's structured fields.
//!
//! The paper's form, which loads as it is:
//!
//! ```json5
//! { "Actions": [ { "Node": "PickUp", //Navigate the robot to @location, look at @object, ...
//!                  "@object": "", "@asset": "", "@location": "" } ],
//!   "Conditions": [ { "Node": "VisualCheck", //Invoke a vision language model. ...
//!                     "@true_situation": "" } ] }
//! ```
//!
//! - `"Node"`: the name trees call (`action [PickUp, ...]`).
//! - `"@name"` keys: the arguments, in the order calls pass them (their values are ignored; the paper
//!   writes `""`).
//! - The description is the comment written after the `"Node"` member (up to the next member); when there
//!   is none, a comment before it.
//!
//! Structured fields this project adds beside them (all optional):
//!
//! - `"description"`: a string that overrides the comment.
//! - `"preconditions"`: a list of formulas that must all hold before the node runs, in the vocabulary of
//!   [`crate::actions::formula`], e.g. `["hand_empty or holding(@object)"]`.
//! - `"effects"`: a list of literals that hold after the node succeeds, e.g.
//!   `["holding(@object)", "robot_at(@location)"]`.
//! - `"on_failure"`: a list of literals that hold after the node *fails*, e.g. `["holding(@object)"]` for
//!   an action known to keep the object in hand when it fails. Without it, what a failed node's effects
//!   did is unknown: the verifier takes every part of the state its effects touch as "unchanged or as the
//!   effects set it" (see [`crate::verify`]); with it, the parts these literals name are as they say and
//!   the other parts the effects touch are still unknown.
//! - `"arg_roles"`: `{ "@where_to_check_goal": "location" }` to override what an argument names:
//!   `"object"`, `"asset"`, `"location"` or `"text"`. Without it the role follows the name: names with
//!   `object` are objects, `asset` assets, `location` or starting with `where` locations, others free text.
//!
//! Other members are kept in [`Definition::extra`] as JSON.

use super::formula::{self, Formula, Literal};
use super::json5::{self, Item, Member, Pos, Value};
use crate::format::ParseError;
use std::fmt;

/// Whether a definition is listed under `"Actions"` or `"Conditions"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DefKind {
    /// Listed under `"Actions"`: called with `action [...]`.
    Action,
    /// Listed under `"Conditions"`: called with `condition [...]` (visual checks may also be called as actions).
    Condition,
}

impl fmt::Display for DefKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            DefKind::Action => "action",
            DefKind::Condition => "condition",
        })
    }
}

/// What an argument names, which decides how the verifier checks it against the scene.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ArgRole {
    /// An object type (`cup`) or an object instance (`cup_1`).
    Object,
    /// An asset (`table`).
    Asset,
    /// A semantic-map location (`table_area`).
    Location,
    /// Free text, such as a visual condition for a vision-language model.
    Text,
}

impl ArgRole {
    /// The role an argument name implies: `@object` -> object, `@asset` -> asset, `@location` and
    /// `@where_to_check_goal` -> location, anything else (`@true_situation`, `@ultimate_goal`) -> text.
    pub fn infer(name: &str) -> ArgRole {
        let n = name.trim_start_matches('@').to_ascii_lowercase();
        if n.contains("location") || n.starts_with("where") {
            ArgRole::Location
        } else if n.contains("object") {
            ArgRole::Object
        } else if n.contains("asset") {
            ArgRole::Asset
        } else {
            ArgRole::Text
        }
    }

    /// Reads a role name as written in `"arg_roles"`.
    pub fn parse(s: &str) -> Option<ArgRole> {
        match s {
            "object" => Some(ArgRole::Object),
            "asset" => Some(ArgRole::Asset),
            "location" => Some(ArgRole::Location),
            "text" => Some(ArgRole::Text),
            _ => None,
        }
    }
}

impl fmt::Display for ArgRole {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            ArgRole::Object => "object",
            ArgRole::Asset => "asset",
            ArgRole::Location => "location",
            ArgRole::Text => "text",
        })
    }
}

/// One argument of a definition.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ArgDef {
    /// The name without `@`, e.g. `object`.
    pub name: String,
    /// What it names.
    pub role: ArgRole,
}

/// One node definition.
#[derive(Debug, Clone, PartialEq)]
pub struct Definition {
    /// The node name, e.g. `PickUp`.
    pub name: String,
    /// Action or condition.
    pub kind: DefKind,
    /// Arguments in call order.
    pub args: Vec<ArgDef>,
    /// What the node does, for people and for the planner's prompt.
    pub description: String,
    /// Formulas that must all hold before the node runs.
    pub preconditions: Vec<Formula>,
    /// Literals that hold after the node succeeds.
    pub effects: Vec<Literal>,
    /// Literals that hold after the node fails (`"on_failure"`); `None` when the file does not say, so
    /// what a failure leaves is unknown.
    pub on_failure: Option<Vec<Literal>>,
    /// Where the definition's `"Node"` member is in the file.
    pub pos: Pos,
    /// Members not modelled, as JSON.
    pub extra: serde_json::Map<String, serde_json::Value>,
}

impl Definition {
    /// The node's call form: `PickUp [@object, @asset, @location]`.
    pub fn signature(&self) -> String {
        let args: Vec<String> = self.args.iter().map(|a| format!("@{}", a.name)).collect();
        if args.is_empty() {
            self.name.clone()
        } else {
            format!("{} [{}]", self.name, args.join(", "))
        }
    }

    /// The index of argument `name` (without `@`).
    pub fn arg_index(&self, name: &str) -> Option<usize> {
        self.args.iter().position(|a| a.name == name)
    }
}

/// A robot's vocabulary: every action and condition a tree may call.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ActionSet {
    /// The definitions, actions first then conditions, each in file order.
    pub definitions: Vec<Definition>,
}

fn err_at(pos: Pos, msg: impl Into<String>) -> ParseError {
    ParseError::new(pos.line, pos.col, msg)
}

fn comment_text(comments: &[json5::Comment]) -> String {
    comments
        .iter()
        .map(|c| c.text.as_str())
        .filter(|t| !t.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
}

fn strings(m: &Member, what: &str) -> Result<Vec<(String, Pos)>, ParseError> {
    let items = m.value.value.as_array().ok_or_else(|| {
        err_at(
            m.value.pos,
            format!(
                "\"{}\" must be a list of strings, found {}",
                m.key,
                m.value.value.type_name()
            ),
        )
    })?;
    items
        .iter()
        .map(|i: &Item| match &i.value {
            Value::String(s) => Ok((s.clone(), i.pos)),
            v => Err(err_at(
                i.pos,
                format!("each {what} must be a string, found {}", v.type_name()),
            )),
        })
        .collect()
}

fn formula_pos(pos: Pos, offset: usize) -> Pos {
    Pos {
        line: pos.line,
        col: pos.col + 1 + offset as u32,
    }
}

impl ActionSet {
    /// Parses a definitions file (JSON5). Errors carry the line and column.
    pub fn from_json5(text: &str) -> Result<ActionSet, ParseError> {
        let root = json5::parse(text)?;
        let members = root.value.as_object().ok_or_else(|| {
            err_at(
                root.pos,
                format!(
                    "a definitions file must be an object with \"Actions\" and \"Conditions\" lists, found {}",
                    root.value.type_name()
                ),
            )
        })?;
        let mut set = ActionSet::default();
        // The line of each name's definition, to refuse a second one (in constant time per definition).
        let mut lines: std::collections::HashMap<String, u32> = std::collections::HashMap::new();
        let mut found = false;
        for (key, kind) in [
            ("Actions", DefKind::Action),
            ("Conditions", DefKind::Condition),
        ] {
            let lower = key.to_ascii_lowercase();
            let Some(m) = members
                .iter()
                .rev()
                .find(|m| m.key == key || m.key == lower)
            else {
                continue;
            };
            found = true;
            let entries = m.value.value.as_array().ok_or_else(|| {
                err_at(
                    m.value.pos,
                    format!(
                        "\"{key}\" must be a list, found {}",
                        m.value.value.type_name()
                    ),
                )
            })?;
            for e in entries {
                let def = read_definition(e, kind)?;
                if let Some(&first) = lines.get(&def.name) {
                    return Err(err_at(
                        def.pos,
                        format!("'{}' is defined twice (first at line {first})", def.name),
                    ));
                }
                lines.insert(def.name.clone(), def.pos.line);
                set.definitions.push(def);
            }
        }
        if !found {
            return Err(err_at(
                root.pos,
                "expected an \"Actions\" and/or a \"Conditions\" list",
            ));
        }
        Ok(set)
    }

    /// The definition named `name`.
    pub fn get(&self, name: &str) -> Option<&Definition> {
        self.definitions.iter().find(|d| d.name == name)
    }

    /// All definitions with their kind, arguments and description, in file order.
    pub fn definitions(&self) -> &[Definition] {
        &self.definitions
    }

    /// The definitions listed under `"Actions"`.
    pub fn actions(&self) -> impl Iterator<Item = &Definition> {
        self.definitions
            .iter()
            .filter(|d| d.kind == DefKind::Action)
    }

    /// The definitions listed under `"Conditions"`.
    pub fn conditions(&self) -> impl Iterator<Item = &Definition> {
        self.definitions
            .iter()
            .filter(|d| d.kind == DefKind::Condition)
    }

    /// The node names, in file order.
    pub fn names(&self) -> Vec<&str> {
        self.definitions.iter().map(|d| d.name.as_str()).collect()
    }
}

fn read_definition(e: &Item, kind: DefKind) -> Result<Definition, ParseError> {
    let members = e.value.as_object().ok_or_else(|| {
        err_at(
            e.pos,
            format!(
                "each definition must be an object with a \"Node\", found {}",
                e.value.type_name()
            ),
        )
    })?;
    let node_i = members
        .iter()
        .position(|m| m.key == "Node")
        .ok_or_else(|| err_at(e.pos, "definition has no \"Node\" name"))?;
    let node = &members[node_i];
    let name = match &node.value.value {
        Value::String(s) if !s.trim().is_empty() => s.trim().to_string(),
        Value::String(_) => return Err(err_at(node.value.pos, "\"Node\" name is empty")),
        v => {
            return Err(err_at(
                node.value.pos,
                format!("\"Node\" must be a string, found {}", v.type_name()),
            ))
        }
    };
    if !name
        .chars()
        .all(|c| c.is_alphanumeric() || c == '_' || c == '-' || c == '.')
    {
        return Err(err_at(
            node.value.pos,
            format!("node name '{name}' must be a single word (letters, digits, '_')"),
        ));
    }
    let mut description = comment_text(&node.value.comments_after);
    if description.is_empty() {
        description = comment_text(&node.comments_before);
    }
    let mut def = Definition {
        name,
        kind,
        args: Vec::new(),
        description,
        preconditions: Vec::new(),
        effects: Vec::new(),
        on_failure: None,
        pos: node.key_pos,
        extra: serde_json::Map::new(),
    };
    let mut roles: Vec<(String, ArgRole, Pos)> = Vec::new();
    let mut conditions: Vec<(String, Pos)> = Vec::new();
    let mut effects: Vec<(String, Pos)> = Vec::new();
    let mut on_failure: Option<Vec<(String, Pos)>> = None;
    for m in members {
        match m.key.as_str() {
            "Node" => {}
            k if k.starts_with('@') => {
                let arg = &k[1..];
                if arg.is_empty() {
                    return Err(err_at(m.key_pos, "argument name after '@' is empty"));
                }
                if def.arg_index(arg).is_some() {
                    return Err(err_at(m.key_pos, format!("argument '{k}' is listed twice")));
                }
                def.args.push(ArgDef {
                    name: arg.to_string(),
                    role: ArgRole::infer(arg),
                });
            }
            "description" => match &m.value.value {
                Value::String(s) => def.description = s.trim().to_string(),
                v => {
                    return Err(err_at(
                        m.value.pos,
                        format!("\"description\" must be a string, found {}", v.type_name()),
                    ))
                }
            },
            "preconditions" => conditions = strings(m, "precondition")?,
            "effects" => effects = strings(m, "effect")?,
            "on_failure" => on_failure = Some(strings(m, "on_failure literal")?),
            "arg_roles" => {
                let rm = m.value.value.as_object().ok_or_else(|| {
                    err_at(
                        m.value.pos,
                        "\"arg_roles\" must be an object such as {\"@where\": \"location\"}",
                    )
                })?;
                for r in rm {
                    let role =
                        r.value
                            .value
                            .as_str()
                            .and_then(ArgRole::parse)
                            .ok_or_else(|| {
                                err_at(
                            r.value.pos,
                            "a role must be \"object\", \"asset\", \"location\" or \"text\"",
                        )
                            })?;
                    roles.push((r.key.trim_start_matches('@').to_string(), role, r.key_pos));
                }
            }
            other => {
                def.extra.insert(other.to_string(), m.value.value.to_json());
            }
        }
    }
    for (arg, role, pos) in roles {
        let Some(i) = def.arg_index(&arg) else {
            return Err(err_at(
                pos,
                format!(
                    "'@{arg}' in \"arg_roles\" is not an argument of {}",
                    def.name
                ),
            ));
        };
        def.args[i].role = role;
    }
    for (text, pos) in conditions {
        let f = formula::parse_formula(&text).map_err(|e| {
            err_at(
                formula_pos(pos, e.offset),
                format!("precondition: {}", e.message),
            )
        })?;
        check_params(&def, f.params(), pos)?;
        def.preconditions.push(f);
    }
    for (text, pos) in effects {
        let l = literal(&def, &text, pos, "effect")?;
        def.effects.push(l);
    }
    if let Some(list) = on_failure {
        let mut lits = Vec::new();
        for (text, pos) in list {
            lits.push(literal(&def, &text, pos, "on_failure")?);
        }
        def.on_failure = Some(lits);
    }
    Ok(def)
}

/// Parses one effect-like literal of `def` (an `"effects"` or `"on_failure"` entry) and checks that its
/// `@` parameters are arguments of the definition.
fn literal(def: &Definition, text: &str, pos: Pos, what: &str) -> Result<Literal, ParseError> {
    let l = formula::parse_literal(text)
        .map_err(|e| err_at(formula_pos(pos, e.offset), format!("{what}: {}", e.message)))?;
    let params: Vec<&str> = l
        .atom
        .args
        .iter()
        .filter_map(|t| match t {
            formula::Term::Param(p) => Some(p.as_str()),
            formula::Term::Const(_) => None,
        })
        .collect();
    check_params(def, params, pos)?;
    Ok(l)
}

fn check_params(def: &Definition, params: Vec<&str>, pos: Pos) -> Result<(), ParseError> {
    for p in params {
        if def.arg_index(p).is_none() {
            return Err(err_at(
                pos,
                format!(
                    "'@{p}' is not an argument of {} ({})",
                    def.name,
                    def.signature()
                ),
            ));
        }
    }
    Ok(())
}
