//! Node kinds, arguments and attributes: the vocabulary shared by every tree format.

use std::fmt;

/// One argument value of a leaf, guard or callback, as Mistreevous knows them.
///
/// Mistreevous rejects bare identifiers as arguments (only call names, root names and branch references are
/// identifiers), so there is no identifier variant.
#[derive(Debug, Clone, PartialEq)]
pub enum Arg {
    /// `null`.
    Null,
    /// `true` / `false`.
    Bool(bool),
    /// A number; Mistreevous numbers are JavaScript doubles.
    Number(f64),
    /// A double-quoted string.
    Str(String),
    /// `$name`: a reference to a property of the agent, resolved when the node runs.
    PropRef(String),
}

impl Arg {
    /// The argument as text, for leaves whose arguments name things (objects, assets, locations).
    pub fn as_text(&self) -> Option<&str> {
        match self {
            Arg::Str(s) => Some(s),
            _ => None,
        }
    }

    /// Whether two arguments are the same value (numbers compare by value, so `-0` equals `0`).
    pub fn same_value(&self, other: &Arg) -> bool {
        match (self, other) {
            (Arg::Number(a), Arg::Number(b)) => a == b || (a.is_nan() && b.is_nan()),
            _ => self == other,
        }
    }
}

impl fmt::Display for Arg {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Arg::Null => f.write_str("null"),
            Arg::Bool(b) => write!(f, "{b}"),
            Arg::Number(n) => f.write_str(&format_number(*n)),
            Arg::Str(s) => {
                f.write_str("\"")?;
                for c in s.chars() {
                    match c {
                        '"' => f.write_str("\\\"")?,
                        '\\' => f.write_str("\\\\")?,
                        c => write!(f, "{c}")?,
                    }
                }
                f.write_str("\"")
            }
            Arg::PropRef(s) => write!(f, "${s}"),
        }
    }
}

/// Formats a number the way JavaScript's `String(n)` does for the values trees use.
pub fn format_number(n: f64) -> String {
    if n.is_nan() {
        "NaN".into()
    } else if n.is_infinite() {
        if n > 0.0 { "Infinity" } else { "-Infinity" }.into()
    } else if n == n.trunc() && n.abs() < 1e21 {
        format!("{}", n as i128)
    } else {
        format!("{n}")
    }
}

/// A call of an agent function: the name and its arguments (leaves, guards and callbacks).
#[derive(Debug, Clone, PartialEq)]
pub struct Call {
    /// The function (action, condition, guard or callback) name.
    pub name: String,
    /// Its arguments in order.
    pub args: Vec<Arg>,
}

impl Call {
    /// A call with the given name and arguments.
    pub fn new(name: impl Into<String>, args: Vec<Arg>) -> Self {
        Call {
            name: name.into(),
            args,
        }
    }

    /// Whether two calls are equal once written to JSON.
    pub fn same_value(&self, other: &Call) -> bool {
        self.name == other.name
            && self.args.len() == other.args.len()
            && self
                .args
                .iter()
                .zip(&other.args)
                .all(|(a, b)| a.same_value(b))
    }
}

/// A guard attribute (`while` / `until`) with what the guarded node resolves to when it aborts.
#[derive(Debug, Clone, PartialEq)]
pub struct Guard {
    /// The condition function and its arguments.
    pub call: Call,
    /// `then succeed`: the aborted node resolves SUCCEEDED instead of FAILED.
    pub succeed_on_abort: bool,
}

/// The attributes a node may carry, each at most once.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Attributes {
    /// `while(...)`: the node keeps running only while this condition holds.
    pub while_: Option<Guard>,
    /// `until(...)`: the node keeps running only until this condition holds.
    pub until: Option<Guard>,
    /// `entry(...)`: called when the node starts running.
    pub entry: Option<Call>,
    /// `exit(...)`: called when the node resolves or is aborted.
    pub exit: Option<Call>,
    /// `step(...)`: called every time the node is updated.
    pub step: Option<Call>,
}

impl Attributes {
    /// Whether no attribute is set.
    pub fn is_empty(&self) -> bool {
        self.while_.is_none()
            && self.until.is_none()
            && self.entry.is_none()
            && self.exit.is_none()
            && self.step.is_none()
    }

    /// Whether two attribute sets are equal once written to JSON.
    pub fn same_value(&self, other: &Attributes) -> bool {
        fn guard(a: &Option<Guard>, b: &Option<Guard>) -> bool {
            match (a, b) {
                (None, None) => true,
                (Some(a), Some(b)) => {
                    a.succeed_on_abort == b.succeed_on_abort && a.call.same_value(&b.call)
                }
                _ => false,
            }
        }
        fn call(a: &Option<Call>, b: &Option<Call>) -> bool {
            match (a, b) {
                (None, None) => true,
                (Some(a), Some(b)) => a.same_value(b),
                _ => false,
            }
        }
        guard(&self.while_, &other.while_)
            && guard(&self.until, &other.until)
            && call(&self.entry, &other.entry)
            && call(&self.exit, &other.exit)
            && call(&self.step, &other.step)
    }
}

/// A count or duration: absent (forever / unbounded), exact, or a range drawn at random when the node starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Count {
    /// No count given: repeat and retry go on forever, wait waits forever.
    #[default]
    Unbounded,
    /// An exact count (or milliseconds for wait).
    Exactly(u64),
    /// A range `[min, max]`, inclusive, drawn when the node starts.
    Range(u64, u64),
}

/// What a node is. Composites have one or more children, decorators exactly one, leaves none.
#[derive(Debug, Clone, PartialEq)]
pub enum NodeKind {
    /// `root` / `root [Name]`: the top of a tree; named roots are reached through `branch`.
    Root {
        /// The root's name; `None` for the main (unnamed) root.
        name: Option<String>,
    },
    /// Runs children in order until one fails.
    Sequence,
    /// Runs children in order until one succeeds.
    Selector,
    /// Runs all children each step; fails as soon as one fails.
    Parallel,
    /// Runs all children each step; succeeds as soon as one succeeds.
    Race,
    /// Runs all children each step until all resolve; succeeds if any succeeded.
    All,
    /// Picks one child at random (weighted) when it starts and runs only that one.
    Lotto {
        /// Per-child weights; `None` means equal weights.
        weights: Option<Vec<u64>>,
    },
    /// Runs its child again each time it succeeds, `iterations` times (forever if unbounded).
    Repeat {
        /// How many successful iterations make the repeat succeed.
        iterations: Count,
    },
    /// Runs its child again each time it fails, `attempts` times (forever if unbounded).
    Retry {
        /// How many failed attempts make the retry fail.
        attempts: Count,
    },
    /// Inverts its child's result.
    Flip,
    /// Succeeds whenever its child resolves.
    Succeed,
    /// Fails whenever its child resolves.
    Fail,
    /// A leaf that calls an agent action, which may take many steps.
    Action(Call),
    /// A leaf that calls an agent condition, answered at once with true or false.
    Condition(Call),
    /// A leaf that waits a number of milliseconds of caller-supplied time.
    Wait {
        /// The duration in milliseconds; unbounded waits forever.
        duration: Count,
    },
    /// A leaf that runs the named root in its place.
    Branch {
        /// The name of the root it refers to.
        reference: String,
    },
}

/// The three families of node, which decide how many children a node takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Family {
    /// One or more children.
    Composite,
    /// Exactly one child.
    Decorator,
    /// No children.
    Leaf,
}

impl NodeKind {
    /// The node's family.
    pub fn family(&self) -> Family {
        match self {
            NodeKind::Sequence
            | NodeKind::Selector
            | NodeKind::Parallel
            | NodeKind::Race
            | NodeKind::All
            | NodeKind::Lotto { .. } => Family::Composite,
            NodeKind::Root { .. }
            | NodeKind::Repeat { .. }
            | NodeKind::Retry { .. }
            | NodeKind::Flip
            | NodeKind::Succeed
            | NodeKind::Fail => Family::Decorator,
            NodeKind::Action(_)
            | NodeKind::Condition(_)
            | NodeKind::Wait { .. }
            | NodeKind::Branch { .. } => Family::Leaf,
        }
    }

    /// The keyword MDSL and Mistreevous JSON use for this kind (`"sequence"`, `"action"`, ...).
    pub fn keyword(&self) -> &'static str {
        match self {
            NodeKind::Root { .. } => "root",
            NodeKind::Sequence => "sequence",
            NodeKind::Selector => "selector",
            NodeKind::Parallel => "parallel",
            NodeKind::Race => "race",
            NodeKind::All => "all",
            NodeKind::Lotto { .. } => "lotto",
            NodeKind::Repeat { .. } => "repeat",
            NodeKind::Retry { .. } => "retry",
            NodeKind::Flip => "flip",
            NodeKind::Succeed => "succeed",
            NodeKind::Fail => "fail",
            NodeKind::Action(_) => "action",
            NodeKind::Condition(_) => "condition",
            NodeKind::Wait { .. } => "wait",
            NodeKind::Branch { .. } => "branch",
        }
    }

    /// The call of an action or condition leaf.
    pub fn call(&self) -> Option<&Call> {
        match self {
            NodeKind::Action(c) | NodeKind::Condition(c) => Some(c),
            _ => None,
        }
    }

    /// Whether two kinds are the same, comparing numbers by value.
    pub fn same_value(&self, other: &NodeKind) -> bool {
        match (self, other) {
            (NodeKind::Action(a), NodeKind::Action(b))
            | (NodeKind::Condition(a), NodeKind::Condition(b)) => a.same_value(b),
            _ => self == other,
        }
    }

    /// A short human label: `sequence`, `action PickUp`, `retry [10]`, `branch [Sub]`.
    pub fn label(&self) -> String {
        match self {
            NodeKind::Root { name: Some(n) } => format!("root [{n}]"),
            NodeKind::Action(c) | NodeKind::Condition(c) => {
                format!("{} {}", self.keyword(), c.name)
            }
            NodeKind::Repeat { iterations: c }
            | NodeKind::Retry { attempts: c }
            | NodeKind::Wait { duration: c } => match c {
                Count::Unbounded => self.keyword().to_string(),
                Count::Exactly(n) => format!("{} [{n}]", self.keyword()),
                Count::Range(a, b) => format!("{} [{a}, {b}]", self.keyword()),
            },
            NodeKind::Branch { reference } => format!("branch [{reference}]"),
            _ => self.keyword().to_string(),
        }
    }
}
