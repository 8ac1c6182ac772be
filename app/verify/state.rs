//! The verifier's abstract state: sets of symbolic robot states, each with a witness path.
//!
//! A symbolic state records where the robot is (a named location or unknown), what its hand holds (nothing,
//! a named object, or unknown) and which assets are known open or closed. Everything else (where objects
//! are, what cups contain) is not tracked: preconditions over it are assumed to hold.

use super::CURRENT_LOCATION;
use crate::actions::{Formula, Literal, Predicate, Term};
use crate::scene::Environment;
use std::collections::BTreeMap;

/// Where the robot base is.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub(crate) enum Loc {
    /// Not known (at the start, or after an interrupted navigation).
    Unknown,
    /// At this semantic-map location.
    At(String),
}

/// What the robot's hand holds.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub(crate) enum Hand {
    /// Nothing.
    Empty,
    /// The object (type or instance) named so by the tree.
    Holding(String),
    /// Not known.
    Unknown,
}

/// One symbolic state.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub(crate) struct Sym {
    pub loc: Loc,
    pub hand: Hand,
    /// Assets known open (true) or closed (false); absent = unknown.
    pub open: BTreeMap<String, bool>,
}

/// A witness: the outcomes that lead to a state, e.g. `["PickUp(cup, table, table_area) succeeded"]`.
pub(crate) type Path = Vec<String>;

/// A set of possible states, each with the shortest path found that reaches it.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct States(BTreeMap<Sym, Path>);

impl States {
    pub fn new() -> Self {
        States(BTreeMap::new())
    }

    pub fn single(s: Sym) -> Self {
        let mut m = BTreeMap::new();
        m.insert(s, Vec::new());
        States(m)
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// Adds a state, keeping the shorter witness if it is already present.
    pub fn insert(&mut self, s: Sym, p: Path) {
        match self.0.get_mut(&s) {
            Some(q) if p.len() < q.len() => *q = p,
            Some(_) => {}
            None => {
                self.0.insert(s, p);
            }
        }
    }

    /// Union (joins at merge points).
    pub fn join(&mut self, other: States) {
        for (s, p) in other.0 {
            self.insert(s, p);
        }
    }

    pub fn iter(&self) -> impl Iterator<Item = (&Sym, &Path)> {
        self.0.iter()
    }

    /// The same states with `step` appended to every witness.
    pub fn with_step(mut self, step: &str) -> States {
        for p in self.0.values_mut() {
            p.push(step.to_string());
        }
        self
    }

    /// Maps every state to zero or more states, keeping witnesses.
    pub fn flat_map(&self, f: impl Fn(&Sym) -> Vec<Sym>) -> States {
        let mut out = States::new();
        for (s, p) in &self.0 {
            for t in f(s) {
                out.insert(t, p.clone());
            }
        }
        out
    }
}

/// Three-valued truth: a state may leave a fact unknown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Tri {
    True,
    False,
    Unknown,
}

impl Tri {
    fn not(self) -> Tri {
        match self {
            Tri::True => Tri::False,
            Tri::False => Tri::True,
            Tri::Unknown => Tri::Unknown,
        }
    }
}

/// Resolves a term to the name the call passes: `@object` -> `"cup"`. `None` when the call passes
/// something that names nothing statically (a `$property`, a number).
pub(crate) type Bind<'a> = dyn Fn(&Term) -> Option<String> + 'a;

/// Whether a hand holding `held` holds `wanted`: the same name, or an instance of the wanted type; unknown
/// when the hand holds a type and an instance of it is wanted.
pub(crate) fn holds(env: &Environment, held: &str, wanted: &str) -> Tri {
    if held == wanted || env.instance_type(held) == Some(wanted) {
        Tri::True
    } else if env.instance_type(wanted) == Some(held) {
        Tri::Unknown
    } else {
        Tri::False
    }
}

/// Evaluates a precondition in a state. Untracked predicates, and atoms whose arguments name nothing
/// statically, count as true (they cannot be checked).
pub(crate) fn eval(env: &Environment, f: &Formula, s: &Sym, bind: &Bind) -> Tri {
    match f {
        Formula::Not(x) => eval(env, x, s, bind).not(),
        Formula::And(xs) => {
            let mut r = Tri::True;
            for x in xs {
                match eval(env, x, s, bind) {
                    Tri::False => return Tri::False,
                    Tri::Unknown => r = Tri::Unknown,
                    Tri::True => {}
                }
            }
            r
        }
        Formula::Or(xs) => {
            let mut r = Tri::False;
            for x in xs {
                match eval(env, x, s, bind) {
                    Tri::True => return Tri::True,
                    Tri::Unknown => r = Tri::Unknown,
                    Tri::False => {}
                }
            }
            r
        }
        Formula::Atom(a) => {
            let args: Option<Vec<String>> = a.args.iter().map(bind).collect();
            let Some(args) = args else {
                return Tri::True;
            };
            // Atoms are arity-checked when definitions are read; one built by hand without its argument
            // cannot be checked.
            if a.predicate.arity() > 0 && args.is_empty() {
                return Tri::True;
            }
            let a0 = args.first().map(String::as_str).unwrap_or_default();
            match a.predicate {
                Predicate::RobotAt => {
                    if a0 == CURRENT_LOCATION {
                        return Tri::True;
                    }
                    match &s.loc {
                        Loc::At(l) if l == a0 => Tri::True,
                        Loc::At(_) => Tri::False,
                        Loc::Unknown => Tri::Unknown,
                    }
                }
                Predicate::HandEmpty => match &s.hand {
                    Hand::Empty => Tri::True,
                    Hand::Holding(_) => Tri::False,
                    Hand::Unknown => Tri::Unknown,
                },
                Predicate::Holding => match &s.hand {
                    Hand::Empty => Tri::False,
                    Hand::Holding(h) => holds(env, h, a0),
                    Hand::Unknown => Tri::Unknown,
                },
                Predicate::AssetOpen | Predicate::AssetClosed => {
                    let want_open = a.predicate == Predicate::AssetOpen;
                    match s.open.get(a0) {
                        Some(&o) if o == want_open => Tri::True,
                        Some(_) => Tri::False,
                        None => Tri::Unknown,
                    }
                }
                _ => Tri::True,
            }
        }
    }
}

/// Which part of the state an effect changes; a failed action may have changed each part or not.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum Component {
    Location,
    Hand,
    Asset(String),
}

/// The component an effect literal changes, or `None` for untracked predicates.
pub(crate) fn component(l: &Literal, bind: &Bind) -> Option<Component> {
    match l.atom.predicate {
        Predicate::RobotAt => Some(Component::Location),
        Predicate::HandEmpty | Predicate::Holding => Some(Component::Hand),
        Predicate::AssetOpen | Predicate::AssetClosed => {
            let a = l.atom.args.first().and_then(bind)?;
            Some(Component::Asset(a))
        }
        _ => None,
    }
}

/// Applies one effect to a state.
pub(crate) fn apply(env: &Environment, l: &Literal, s: &Sym, bind: &Bind) -> Sym {
    let mut t = s.clone();
    let arg = l.atom.args.first().map(bind);
    match l.atom.predicate {
        Predicate::RobotAt => match arg.flatten() {
            Some(a) if a == CURRENT_LOCATION => {}
            Some(a) if l.positive => t.loc = Loc::At(a),
            Some(a) => {
                if t.loc == Loc::At(a) {
                    t.loc = Loc::Unknown;
                }
            }
            None => t.loc = Loc::Unknown,
        },
        Predicate::HandEmpty if l.positive => t.hand = Hand::Empty,
        Predicate::Holding => match arg.flatten() {
            Some(a) if l.positive => t.hand = Hand::Holding(a),
            Some(a) => {
                if let Hand::Holding(h) = &t.hand {
                    if holds(env, h, &a) != Tri::False {
                        t.hand = Hand::Empty;
                    }
                }
            }
            None => t.hand = Hand::Unknown,
        },
        Predicate::AssetOpen | Predicate::AssetClosed => {
            if let Some(a) = arg.flatten() {
                let open = (l.atom.predicate == Predicate::AssetOpen) == l.positive;
                t.open.insert(a, open);
            }
        }
        _ => {}
    }
    t
}

/// Applies every effect in order.
pub(crate) fn apply_all(env: &Environment, effects: &[Literal], s: &Sym, bind: &Bind) -> Sym {
    effects
        .iter()
        .fold(s.clone(), |acc, l| apply(env, l, &acc, bind))
}

/// The states a failed action may leave: each component its effects touch either unchanged or as the
/// effects set it (the action may have got that far), and, when it moves the robot, also stopped between
/// places (location unknown).
pub(crate) fn after_failure(
    env: &Environment,
    effects: &[Literal],
    s: &Sym,
    bind: &Bind,
) -> Vec<Sym> {
    let mut groups: Vec<Component> = effects.iter().filter_map(|l| component(l, bind)).collect();
    groups.sort();
    groups.dedup();
    let mut out: Vec<Sym> = Vec::new();
    let n = groups.len().min(8);
    for mask in 0u32..(1 << n) {
        let chosen: Vec<&Literal> = effects
            .iter()
            .filter(|l| {
                component(l, bind)
                    .and_then(|c| groups.iter().position(|g| *g == c))
                    .is_some_and(|i| i < n && mask & (1 << i) != 0)
            })
            .collect();
        let t = chosen
            .into_iter()
            .fold(s.clone(), |acc, l| apply(env, l, &acc, bind));
        if groups.contains(&Component::Location) {
            let mut u = t.clone();
            u.loc = Loc::Unknown;
            out.push(u);
        }
        out.push(t);
    }
    out.sort();
    out.dedup();
    out
}
