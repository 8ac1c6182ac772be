//! The paper's state list and the entries of `asset_object_relations`: `"cup"` or `"(on_something)cup"`.

use std::fmt;

/// A state from the paper's state list, as written in a relation prefix such as `(on_something)`.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ObjectState {
    /// `on_something(<something>)`: the object is on something.
    OnSomething,
    /// `inside_something(<something>)`: the object is inside something.
    InsideSomething,
    /// `inside_hand()`: the object is held by a robot hand.
    InsideHand,
    /// `closed()`: the thing is closed and can be opened.
    Closed,
    /// `open()`: the thing is open and can be closed or kept open.
    Open,
    /// A state the paper does not list, kept as written (validation warns about it).
    Other(String),
}

impl ObjectState {
    /// Reads a state name: `on_something`, `on_something(table)` and `on_something()` all give `OnSomething`.
    pub fn parse(text: &str) -> ObjectState {
        let t = text.trim();
        let name = t.split('(').next().unwrap_or(t).trim();
        match name {
            "on_something" => ObjectState::OnSomething,
            "inside_something" => ObjectState::InsideSomething,
            "inside_hand" => ObjectState::InsideHand,
            "closed" => ObjectState::Closed,
            "open" => ObjectState::Open,
            _ => ObjectState::Other(t.to_string()),
        }
    }

    /// The state's name as written in files.
    pub fn name(&self) -> &str {
        match self {
            ObjectState::OnSomething => "on_something",
            ObjectState::InsideSomething => "inside_something",
            ObjectState::InsideHand => "inside_hand",
            ObjectState::Closed => "closed",
            ObjectState::Open => "open",
            ObjectState::Other(s) => s,
        }
    }

    /// Whether this is one of the paper's five states.
    pub fn is_known(&self) -> bool {
        !matches!(self, ObjectState::Other(_))
    }
}

impl fmt::Display for ObjectState {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// One entry of an asset's list in `asset_object_relations`: an object name with an optional state.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Relation {
    /// The state from the `(state)` prefix, if the entry has one.
    pub state: Option<ObjectState>,
    /// The argument written inside the state, as in `(on_something(table))cup`; rare.
    pub state_arg: Option<String>,
    /// The object (or asset) the entry names.
    pub object: String,
}

impl Relation {
    /// A relation without a state.
    pub fn plain(object: impl Into<String>) -> Self {
        Relation {
            state: None,
            state_arg: None,
            object: object.into(),
        }
    }

    /// A relation with a state.
    pub fn with_state(state: ObjectState, object: impl Into<String>) -> Self {
        Relation {
            state: Some(state),
            state_arg: None,
            object: object.into(),
        }
    }

    /// Reads `"cup"`, `"(on_something)cup"` or `"(on_something(table))cup"`.
    ///
    /// Fails with a message when a `(` prefix is not closed or names nothing.
    pub fn parse(text: &str) -> Result<Relation, String> {
        let t = text.trim();
        let Some(rest) = t.strip_prefix('(') else {
            if t.is_empty() {
                return Err("empty object name".into());
            }
            return Ok(Relation::plain(t));
        };
        // Find the ')' that closes the prefix, allowing one nested "(...)" for the state's argument.
        let mut depth = 1usize;
        let mut close = None;
        for (i, c) in rest.char_indices() {
            match c {
                '(' => depth += 1,
                ')' => {
                    depth -= 1;
                    if depth == 0 {
                        close = Some(i);
                        break;
                    }
                }
                _ => {}
            }
        }
        let Some(close) = close else {
            return Err(format!("the state prefix in '{t}' is not closed with ')'"));
        };
        let inner = rest[..close].trim();
        let object = rest[close + 1..].trim();
        if inner.is_empty() {
            return Err(format!("'{t}' has an empty state prefix"));
        }
        if object.is_empty() {
            return Err(format!("'{t}' has a state but names no object"));
        }
        let state = ObjectState::parse(inner);
        // `state(argument)` only: anything else around the parentheses is not an argument, and
        // [`Relation`]'s `Display` writes `(state(argument))` back.
        let state_arg = inner
            .split_once('(')
            .and_then(|(_, a)| a.strip_suffix(')'))
            .map(str::trim)
            .filter(|a| !a.is_empty() && !a.contains(['(', ')']))
            .map(str::to_string);
        Ok(Relation {
            state: Some(state),
            state_arg,
            object: object.to_string(),
        })
    }
}

impl fmt::Display for Relation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (&self.state, &self.state_arg) {
            (None, _) => f.write_str(&self.object),
            (Some(s), None) => write!(f, "({s}){}", self.object),
            (Some(s), Some(a)) => {
                let name = s.name().split('(').next().unwrap_or("");
                write!(f, "({name}({a})){}", self.object)
            }
        }
    }
}
