//! The verifier's abstract state: sets of symbolic robot states, each with a witness path.
//!
//! A symbolic state records where the robot is (a named location, somewhere between places, or unknown),
//! what its hand holds (nothing, a named object, or unknown) and which assets are known open or closed.
//! Everything else (where objects are, what cups contain) is not tracked: preconditions over it are assumed
//! to hold.
//!
//! Each of those parts is a [`Fact`]: either known, or — after an action failed — one of several values,
//! each with the story of how it came about ("ThrowAway(cup, ...) let go of 'cup' before failing"). A
//! precondition is then true, false, or unknown; and an unknown is told apart by its cause: a part that was
//! never known (the start location, a `$property` argument) or a failed action whose effects may or may not
//! have happened ([`Verdict`]).

use super::CURRENT_LOCATION;
use crate::actions::{Formula, Literal, Predicate, Term};
use crate::scene::Environment;
use std::collections::BTreeMap;

/// Where the robot base is.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub(crate) enum Loc {
    /// Not known (at the start, or after a navigation to a place named by a `$property`).
    Unknown,
    /// Stopped on the way somewhere: at no named location (only after a failed navigation).
    Between,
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

/// One part of the state: known, or one of several values after a failed action, each with how it came
/// about (a sentence naming the failed action).
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub(crate) enum Fact<T: Ord> {
    /// Known to be this value.
    Known(T),
    /// One of these values (at least two); each with the scenario that gives it.
    Doubt(BTreeMap<T, String>),
}

impl<T: Ord + Clone> Fact<T> {
    /// The fact with these possible values; the first scenario wins for a value listed twice, and a single
    /// value is known (whatever the failed action did, it ends there).
    fn from_options(options: Vec<(T, String)>) -> Fact<T> {
        let mut m: BTreeMap<T, String> = BTreeMap::new();
        for (v, s) in options {
            m.entry(v).or_insert(s);
        }
        if m.len() == 1 {
            let v = m.into_keys().next().expect("one value");
            Fact::Known(v)
        } else {
            Fact::Doubt(m)
        }
    }

    /// The value, when known.
    pub fn known(&self) -> Option<&T> {
        match self {
            Fact::Known(v) => Some(v),
            Fact::Doubt(_) => None,
        }
    }

    /// Every possible value, with its scenario (`None` when known).
    fn options(&self) -> Vec<(T, Option<String>)> {
        match self {
            Fact::Known(v) => vec![(v.clone(), None)],
            Fact::Doubt(m) => m
                .iter()
                .map(|(v, s)| (v.clone(), Some(s.clone())))
                .collect(),
        }
    }

    /// Every possible value changed by `f` (values that become equal merge).
    fn map(&self, f: impl Fn(&T) -> T) -> Fact<T> {
        match self {
            Fact::Known(v) => Fact::Known(f(v)),
            Fact::Doubt(m) => {
                Fact::from_options(m.iter().map(|(v, s)| (f(v), s.clone())).collect())
            }
        }
    }
}

/// One symbolic state.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub(crate) struct Sym {
    pub loc: Fact<Loc>,
    pub hand: Fact<Hand>,
    /// Assets known open (true) or closed (false); absent = unknown.
    pub open: BTreeMap<String, Fact<bool>>,
}

impl Sym {
    /// A state with every part known.
    pub fn known(loc: Loc, hand: Hand, open: BTreeMap<String, bool>) -> Sym {
        Sym {
            loc: Fact::Known(loc),
            hand: Fact::Known(hand),
            open: open.into_iter().map(|(a, o)| (a, Fact::Known(o))).collect(),
        }
    }

    /// What the hand holds (`Unknown` while in doubt).
    pub fn hand(&self) -> Hand {
        self.hand.known().cloned().unwrap_or(Hand::Unknown)
    }

    /// Where the robot is (`Unknown` while in doubt).
    pub fn loc(&self) -> Loc {
        self.loc.known().cloned().unwrap_or(Loc::Unknown)
    }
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
/// statically, count as true (they cannot be checked). A part in doubt counts as unknown here; see
/// [`judge`] for the verdict that looks into each possibility.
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
                    match s.loc.known() {
                        Some(Loc::At(l)) if l == a0 => Tri::True,
                        Some(Loc::At(_)) | Some(Loc::Between) => Tri::False,
                        Some(Loc::Unknown) | None => Tri::Unknown,
                    }
                }
                Predicate::HandEmpty => match s.hand.known() {
                    Some(Hand::Empty) => Tri::True,
                    Some(Hand::Holding(_)) => Tri::False,
                    Some(Hand::Unknown) | None => Tri::Unknown,
                },
                Predicate::Holding => match s.hand.known() {
                    Some(Hand::Empty) => Tri::False,
                    Some(Hand::Holding(h)) => holds(env, h, a0),
                    Some(Hand::Unknown) | None => Tri::Unknown,
                },
                Predicate::AssetOpen | Predicate::AssetClosed => {
                    let want_open = a.predicate == Predicate::AssetOpen;
                    match s.open.get(a0).map(Fact::known) {
                        Some(Some(&o)) if o == want_open => Tri::True,
                        Some(Some(_)) => Tri::False,
                        _ => Tri::Unknown,
                    }
                }
                _ => Tri::True,
            }
        }
    }
}

/// What a precondition comes to in one symbolic state.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Verdict {
    /// True whatever any failed action did.
    Holds,
    /// False whatever any failed action did.
    Fails,
    /// Not known, for a reason other than a failed action (the start location is unknown, the hand holds
    /// "a cup" and a particular cup is wanted, ...).
    Unknown,
    /// True or false depending only on what failed actions did before failing: the scenarios in which it
    /// is false.
    Doubt(Vec<String>),
}

/// The outcome of [`judge`]: the verdict, a state in which the precondition is not true (every part it
/// reads known) when there is one, and whether the state had a part in doubt that the precondition reads.
pub(crate) struct Judgement {
    pub verdict: Verdict,
    pub witness: Option<Sym>,
    pub doubted: bool,
}

/// Most combinations of doubtful values looked into for one precondition; beyond, the precondition is
/// taken as unknown (reported as an error: a real error is never made a warning by giving up).
const MAX_COMBINATIONS: usize = 1024;

/// The state parts a formula reads.
fn reads(f: &Formula, bind: &Bind, out: &mut Vec<Component>) {
    match f {
        Formula::Not(x) => reads(x, bind, out),
        Formula::And(xs) | Formula::Or(xs) => xs.iter().for_each(|x| reads(x, bind, out)),
        Formula::Atom(a) => {
            let c = match a.predicate {
                Predicate::RobotAt => match a.args.first().and_then(bind) {
                    Some(l) if l == CURRENT_LOCATION => None,
                    _ => Some(Component::Location),
                },
                Predicate::HandEmpty | Predicate::Holding => Some(Component::Hand),
                Predicate::AssetOpen | Predicate::AssetClosed => {
                    a.args.first().and_then(bind).map(Component::Asset)
                }
                _ => None,
            };
            if let Some(c) = c {
                if !out.contains(&c) {
                    out.push(c);
                }
            }
        }
    }
}

/// Judges a precondition in a state, looking into every combination of the values a failed action may
/// have left in the parts the precondition reads.
pub(crate) fn judge(env: &Environment, f: &Formula, s: &Sym, bind: &Bind) -> Judgement {
    let mut parts = Vec::new();
    reads(f, bind, &mut parts);
    // Every combination: a state with the read parts known, and the scenarios chosen.
    let mut combos: Vec<(Sym, Vec<String>)> = vec![(s.clone(), Vec::new())];
    let mut doubted = false;
    for part in &parts {
        let options = match part {
            Component::Location => s
                .loc
                .options()
                .into_iter()
                .map(|(v, sc)| (Part::Loc(v), sc))
                .collect(),
            Component::Hand => s
                .hand
                .options()
                .into_iter()
                .map(|(v, sc)| (Part::Hand(v), sc))
                .collect(),
            Component::Asset(a) => match s.open.get(a) {
                Some(fact) => fact
                    .options()
                    .into_iter()
                    .map(|(v, sc)| (Part::Asset(a.clone(), v), sc))
                    .collect(),
                None => Vec::new(),
            },
        };
        if options.len() < 2 {
            continue;
        }
        doubted = true;
        if combos.len() * options.len() > MAX_COMBINATIONS {
            return Judgement {
                verdict: Verdict::Unknown,
                witness: Some(s.clone()),
                doubted,
            };
        }
        let mut next = Vec::with_capacity(combos.len() * options.len());
        for (c, scs) in &combos {
            for (v, sc) in &options {
                let mut t = c.clone();
                match v {
                    Part::Loc(l) => t.loc = Fact::Known(l.clone()),
                    Part::Hand(h) => t.hand = Fact::Known(h.clone()),
                    Part::Asset(a, o) => {
                        t.open.insert(a.clone(), Fact::Known(*o));
                    }
                }
                let mut scs = scs.clone();
                scs.extend(sc.clone());
                next.push((t, scs));
            }
        }
        combos = next;
    }
    let results: Vec<(Tri, Sym, Vec<String>)> = combos
        .into_iter()
        .map(|(t, scs)| (eval(env, f, &t, bind), t, scs))
        .collect();
    let first = |want: Tri| {
        results
            .iter()
            .find(|(r, _, _)| *r == want)
            .map(|(_, t, _)| t.clone())
    };
    let verdict = if results.iter().all(|(r, _, _)| *r == Tri::True) {
        Verdict::Holds
    } else if results.iter().any(|(r, _, _)| *r == Tri::Unknown) {
        return Judgement {
            verdict: Verdict::Unknown,
            witness: first(Tri::Unknown),
            doubted,
        };
    } else if results.iter().all(|(r, _, _)| *r == Tri::False) {
        Verdict::Fails
    } else {
        let mut why: Vec<String> = Vec::new();
        for (_, _, scs) in results.iter().filter(|(r, _, _)| *r == Tri::False) {
            let w = scs.join(" and ");
            if !why.contains(&w) {
                why.push(w);
            }
        }
        Verdict::Doubt(why)
    };
    Judgement {
        witness: first(Tri::False),
        verdict,
        doubted,
    }
}

/// A value of one state part, for building combinations.
enum Part {
    Loc(Loc),
    Hand(Hand),
    Asset(String, bool),
}

/// Which part of the state an effect changes; a failed action may have changed each part or not.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum Component {
    Location,
    Hand,
    Asset(String),
}

/// The component an effect literal changes, or `None` for untracked predicates and for a move to
/// `current_loc` (which goes nowhere).
pub(crate) fn component(l: &Literal, bind: &Bind) -> Option<Component> {
    match l.atom.predicate {
        Predicate::RobotAt => match l.atom.args.first().and_then(bind) {
            Some(a) if a == CURRENT_LOCATION => None,
            _ => Some(Component::Location),
        },
        Predicate::HandEmpty | Predicate::Holding => Some(Component::Hand),
        Predicate::AssetOpen | Predicate::AssetClosed => {
            let a = l.atom.args.first().and_then(bind)?;
            Some(Component::Asset(a))
        }
        _ => None,
    }
}

fn apply_loc(l: &Literal, loc: &Loc, arg: Option<&str>) -> Loc {
    match arg {
        Some(a) if a == CURRENT_LOCATION => loc.clone(),
        Some(a) if l.positive => Loc::At(a.to_string()),
        Some(a) => {
            if *loc == Loc::At(a.to_string()) {
                Loc::Unknown
            } else {
                loc.clone()
            }
        }
        None => Loc::Unknown,
    }
}

fn apply_hand(env: &Environment, l: &Literal, hand: &Hand, arg: Option<&str>) -> Hand {
    match l.atom.predicate {
        Predicate::HandEmpty if l.positive => Hand::Empty,
        Predicate::Holding => match arg {
            Some(a) if l.positive => Hand::Holding(a.to_string()),
            Some(a) => match hand {
                Hand::Holding(h) if holds(env, h, a) != Tri::False => Hand::Empty,
                other => other.clone(),
            },
            None => Hand::Unknown,
        },
        _ => hand.clone(),
    }
}

/// Applies one effect to a state (to every value a part in doubt may have).
pub(crate) fn apply(env: &Environment, l: &Literal, s: &Sym, bind: &Bind) -> Sym {
    let mut t = s.clone();
    let arg = l.atom.args.first().map(bind);
    let a = arg.clone().flatten();
    match l.atom.predicate {
        Predicate::RobotAt => t.loc = s.loc.map(|v| apply_loc(l, v, a.as_deref())),
        Predicate::HandEmpty | Predicate::Holding => {
            t.hand = s.hand.map(|v| apply_hand(env, l, v, a.as_deref()))
        }
        Predicate::AssetOpen | Predicate::AssetClosed => {
            if let Some(a) = a {
                let open = (l.atom.predicate == Predicate::AssetOpen) == l.positive;
                t.open.insert(a, Fact::Known(open));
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

fn quoted_hand(h: &Hand) -> String {
    match h {
        Hand::Holding(x) => format!(" of '{x}'"),
        _ => String::new(),
    }
}

/// The state a failed action leaves.
///
/// A part the definition's `on_failure` literals set is set so. Every other part its effects touch is in
/// doubt: unchanged (the action failed before getting there) or as the effects set it (it got that far),
/// and a navigation may also have stopped on the way. Each possibility names the action, so a
/// precondition that is false in only some of them is reported as a warning that says which.
pub(crate) fn after_failure(
    env: &Environment,
    effects: &[Literal],
    on_failure: Option<&[Literal]>,
    label: &str,
    s: &Sym,
    bind: &Bind,
) -> Sym {
    let declared: Vec<Component> = on_failure
        .unwrap_or_default()
        .iter()
        .filter_map(|l| component(l, bind))
        .collect();
    let mut groups: Vec<Component> = effects
        .iter()
        .filter_map(|l| component(l, bind))
        .filter(|c| !declared.contains(c))
        .collect();
    groups.sort();
    groups.dedup();
    let mut t = s.clone();
    for g in groups {
        let mine: Vec<&Literal> = effects
            .iter()
            .filter(|l| component(l, bind).as_ref() == Some(&g))
            .collect();
        let done = |x: &Sym| {
            mine.iter()
                .fold(x.clone(), |acc, l| apply(env, l, &acc, bind))
        };
        match &g {
            Component::Location => {
                let mut options = Vec::new();
                for (v, sc) in s.loc.options() {
                    let mut only = s.clone();
                    only.loc = Fact::Known(v.clone());
                    let after = done(&only).loc();
                    if after == v {
                        options.push((v, sc.unwrap_or_else(|| format!("{label} failed"))));
                        continue;
                    }
                    let target = match &after {
                        Loc::At(x) => format!(" to '{x}'"),
                        _ => String::new(),
                    };
                    options.push((
                        v,
                        sc.unwrap_or_else(|| format!("{label} failed before setting off")),
                    ));
                    options.push((
                        Loc::Between,
                        format!("{label} stopped on its way{target} before failing"),
                    ));
                    let reached = match &after {
                        Loc::At(x) => format!("reached '{x}'"),
                        _ => "moved".to_string(),
                    };
                    options.push((after, format!("{label} {reached} before failing")));
                }
                t.loc = Fact::from_options(options);
            }
            Component::Hand => {
                let mut options = Vec::new();
                for (v, sc) in s.hand.options() {
                    let mut only = s.clone();
                    only.hand = Fact::Known(v.clone());
                    let after = done(&only).hand();
                    if after == v {
                        options.push((v, sc.unwrap_or_else(|| format!("{label} failed"))));
                        continue;
                    }
                    let (before_doing, did) = match &after {
                        Hand::Empty => (
                            format!("letting go{}", quoted_hand(&v)),
                            format!("let go{}", quoted_hand(&v)),
                        ),
                        Hand::Holding(x) => (format!("grasping '{x}'"), format!("grasped '{x}'")),
                        Hand::Unknown => (
                            "changing what the hand holds".to_string(),
                            "changed what the hand holds".to_string(),
                        ),
                    };
                    options.push((
                        v,
                        sc.unwrap_or_else(|| format!("{label} failed before {before_doing}")),
                    ));
                    options.push((after, format!("{label} {did} before failing")));
                }
                t.hand = Fact::from_options(options);
            }
            Component::Asset(a) => {
                // An asset whose state was not known stays not known.
                let Some(fact) = s.open.get(a) else { continue };
                let mut options = Vec::new();
                for (v, sc) in fact.options() {
                    let mut only = s.clone();
                    only.open.insert(a.clone(), Fact::Known(v));
                    let after = done(&only).open.get(a).and_then(|f| f.known().copied());
                    let Some(after) = after else { continue };
                    if after == v {
                        options.push((v, sc.unwrap_or_else(|| format!("{label} failed"))));
                        continue;
                    }
                    let verb = if after { "open" } else { "clos" };
                    options.push((
                        v,
                        sc.unwrap_or_else(|| format!("{label} failed before {verb}ing '{a}'")),
                    ));
                    options.push((after, format!("{label} {verb}ed '{a}' before failing")));
                }
                if options.is_empty() {
                    t.open.remove(a);
                } else {
                    t.open.insert(a.clone(), Fact::from_options(options));
                }
            }
        }
    }
    if let Some(lits) = on_failure {
        t = apply_all(env, lits, &t, bind);
    }
    t
}
