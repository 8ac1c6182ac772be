//! The grammar of claims: a small recursive-descent reader of what a visual check says about the world.
//!
//! A claim is a clause or clauses joined by `and` / `or` / `either ... or`. A clause is
//! - `there is/are [not] NP [PREDICATE]` (`there are no cups left on the table`),
//! - `NP VERB-PHRASE` (`all cups are in the trash can`, `the robot is holding a cup`,
//!   `the cup on the table contains coffee`, `no liquid remains in the cup`), possibly without its verb
//!   (`cup in hand`, `no cups on the table`), or
//! - a yes/no question (`is the cup empty`, `does the cup contain liquid`).
//!
//! Noun phrases carry quantifiers (`a`, `any`, `some`, `all`, `every`, `each`, `both`, `no`, `none of`,
//! `not all`, numbers, `at least N`), modifiers (`the other cup`, `the held cup`, `the cup on the table`,
//! `the empty cup`, `a cup with coffee`) and the scene's names. Predicates: liquid (`contains coffee`,
//! `is full`, `is empty`), clean / dirty, open / closed, held (`in the hand`, `held by the robot`),
//! relations (`on`, `in`, `inside`, `under`, `next to`, `at`, `out of`, `thrown away`) and, from the other
//! side, `the robot holds X`, `the table has X on it`, `the table is clear of X`. Negation anywhere it
//! occurs in English: `not`, `n't`, `no`, `none`, `nothing`, `without`, `no longer`.

use super::lexer::POSSESSIVE;
use super::vocab::{Noun, Vocabulary};
use std::fmt;

/// What a claim says, ready to be checked against a world.
#[derive(Debug, Clone, PartialEq)]
pub enum Claim {
    /// One statement about a subject.
    Atom(Atom),
    /// The claim does not hold.
    Not(Box<Claim>),
    /// Every part holds.
    And(Vec<Claim>),
    /// At least one part holds.
    Or(Vec<Claim>),
}

/// `QUANTIFIER SUBJECT [not] PREDICATE`: e.g. every cup / is / in the trash can.
#[derive(Debug, Clone, PartialEq)]
pub struct Atom {
    /// How many of the subject's things must satisfy the predicate.
    pub quant: Quant,
    /// What the claim is about.
    pub subject: Subject,
    /// What is said of it.
    pub pred: Pred,
    /// Whether the predicate is denied of each thing (`the cup is not empty`).
    pub negated: bool,
}

/// How many things a claim is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quant {
    /// A definite singular: the one in focus or in hand, the only one, or (ambiguous) any of them.
    The,
    /// A definite plural (`the cups`): all of them, and there are some.
    ThePlural,
    /// At least one (`a`, `any`, `some`, `there is`).
    Some,
    /// All of them (`all`, `every`, `each`).
    Every,
    /// Both of exactly two.
    Both,
    /// None of them (`no`, `none of`, `nothing`).
    No,
    /// Not all of them (`not all`, `not every`).
    NotEvery,
    /// Exactly this many (`two cups`, `exactly one`).
    Exactly(u32),
    /// At least this many.
    AtLeast(u32),
    /// At most this many.
    AtMost(u32),
}

/// What a claim is about.
#[derive(Debug, Clone, PartialEq)]
pub enum Subject {
    /// Movable object instances.
    Objects(Objects),
    /// An asset, by name.
    Asset(String),
    /// A location of the scene, by name.
    Location(String),
    /// The robot.
    Robot,
    /// The robot's hand.
    Hand,
}

/// A set of object instances: a kind narrowed by modifiers.
#[derive(Debug, Clone, PartialEq)]
pub struct Objects {
    /// Which instances.
    pub kind: Kind,
    /// Restrictions: each instance must satisfy the predicate (or, when the flag is set, must not).
    pub mods: Vec<(Pred, bool)>,
    /// `the other cup`: not the one in focus.
    pub other: bool,
}

/// Which object instances a noun names.
#[derive(Debug, Clone, PartialEq)]
pub enum Kind {
    /// Every instance of a type.
    Type(String),
    /// One instance.
    Instance(String),
    /// Every object (`anything`, `objects`).
    Any,
}

/// What is said of a thing.
#[derive(Debug, Clone, PartialEq)]
pub enum Pred {
    /// Holds liquid (of the kind, if named).
    Liquid(Option<String>),
    /// Holds nothing: no liquid; for an asset also no object on or in it; for the robot an empty hand.
    Empty,
    /// Clean: an asset's top without dirt, an object without stains.
    Clean,
    /// Open (a door or lid; open-topped containers are open).
    Open,
    /// In the robot's hand.
    Held,
    /// Is there at all.
    Exists,
    /// In a relation to something.
    Rel(Rel, Target),
    /// The opposite of a predicate, said in one word (`stained`: not clean; `closed`: not open).
    Not(Box<Pred>),
}

/// A spatial relation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rel {
    /// On top of.
    On,
    /// Inside.
    In,
    /// Below, within the footprint.
    Under,
    /// Close by (`next to`, `near`, `beside`).
    Near,
    /// At (the robot at a place; an object at an asset is on or in it).
    At,
}

/// The other side of a relation.
#[derive(Debug, Clone, PartialEq)]
pub enum Target {
    /// An asset, by name.
    Asset(String),
    /// A location, by name.
    Location(String),
    /// Objects (`next to the other cup`).
    Object(Quant, Objects),
}

/// A noun phrase while reading.
#[derive(Debug, Clone, PartialEq)]
enum Np {
    Things {
        quant: Option<Quant>,
        definite: bool,
        plural: bool,
        objects: Objects,
    },
    Asset(String),
    Location(String),
    Robot,
    Hand,
    Substance {
        no: bool,
        kind: Option<String>,
    },
    Dirt {
        no: bool,
    },
}

impl Np {
    /// The quantifier of a subject: explicit, or `the` for a definite or bare singular, `the` plural for
    /// a definite plural, `some` for a bare plural.
    fn subject_quant(&self) -> Quant {
        match self {
            Np::Things { quant: Some(q), .. } => *q,
            Np::Things {
                definite, plural, ..
            } => match (definite, plural) {
                (true, true) => Quant::ThePlural,
                (false, true) => Quant::Some,
                _ => Quant::The,
            },
            _ => Quant::The,
        }
    }

    /// The quantifier after `there is`: a bare noun is existential.
    fn there_quant(&self) -> Quant {
        match self {
            Np::Things {
                quant: None,
                definite: false,
                ..
            } => Quant::Some,
            _ => self.subject_quant(),
        }
    }

    /// The quantifier of an object phrase (`holds a cup`): a bare noun is existential.
    fn object_quant(&self) -> Quant {
        self.there_quant()
    }
}

/// The result of a predicate: something said of the subject, or a whole claim already (the subject was the
/// other side of a relation: `the table has two cups on it`).
enum Said {
    /// A predicate; the flag: its opposite said in one word (`stained`, `closed`).
    Pred(Pred, bool),
    /// A predicate denied inside the verb phrase (`has no coffee`).
    Deny(Pred),
    Whole(Claim),
}

type R<T> = Result<T, ()>;

/// The quantifier a bound such as `at least N` makes of its number.
type BoundOf = fn(u32) -> Option<Quant>;

/// Words dropped before reading: they do not change whether a claim holds.
const FILLERS: [&str; 28] = [
    "still",
    "now",
    "already",
    "currently",
    "completely",
    "fully",
    "entirely",
    "totally",
    "visibly",
    "clearly",
    "actually",
    "indeed",
    "successfully",
    "properly",
    "correctly",
    "safely",
    "really",
    "definitely",
    "presently",
    "securely",
    "firmly",
    "physically",
    "obviously",
    "finally",
    "yet",
    "anymore",
    "please",
    "again",
];

/// Words before a claim that ask for it to be checked (`Visually check that ...`).
const REQUESTS: [&[&str]; 16] = [
    &["visually"],
    &["please"],
    &["check"],
    &["verify"],
    &["confirm"],
    &["ensure"],
    &["make", "sure"],
    &["determine"],
    &["see"],
    &["observe"],
    &["is", "it", "true"],
    &["it", "is", "true"],
    &["whether"],
    &["if"],
    &["that"],
    &["to"],
];

/// Prepares words for reading: request words at the start go, fillers go, and `no longer` becomes `not`.
pub fn normalise(words: &[String]) -> Vec<String> {
    let mut w: Vec<String> = Vec::new();
    let mut i = 0;
    while i < words.len() {
        let here = |k: usize| words.get(i + k).map(String::as_str);
        match (here(0), here(1)) {
            (Some("no" | "any"), Some("longer")) => {
                if here(0) == Some("no") {
                    w.push("not".into());
                }
                i += 2;
            }
            (Some("no"), Some("more")) if here(2) != Some("than") => {
                w.push("no".into());
                i += 2;
            }
            (Some("any"), Some("more")) => {
                if here(2).is_some() {
                    w.push("any".into());
                }
                i += 2;
            }
            (Some("at"), Some("all")) => i += 2,
            (Some("left" | "remaining"), next) if next != Some("of") => i += 1,
            (Some(x), _) if FILLERS.contains(&x) => i += 1,
            (Some(x), _) => {
                w.push(x.to_string());
                i += 1;
            }
            (None, _) => break,
        }
    }
    // Request words at the start.
    let mut start = 0;
    'strip: loop {
        for r in REQUESTS {
            let end = start + r.len();
            if end < w.len()
                && w[start..end]
                    .iter()
                    .map(String::as_str)
                    .eq(r.iter().copied())
            {
                start = end;
                continue 'strip;
            }
        }
        break;
    }
    w.split_off(start)
}

/// Reads normalised words as a claim; `None` when they are outside the grammar.
pub fn parse(words: &[String], voc: &Vocabulary) -> Option<Claim> {
    let mut p = Parser {
        w: words,
        i: 0,
        voc,
        last: None,
    };
    let c = p.disjunction().ok()?;
    (p.i == p.w.len()).then_some(c)
}

struct Parser<'a> {
    w: &'a [String],
    i: usize,
    voc: &'a Vocabulary,
    /// The last subject read, for `it` and for `and is clean`.
    last: Option<Np>,
}

fn number(w: &str) -> Option<u32> {
    const WORDS: [&str; 11] = [
        "zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten",
    ];
    WORDS
        .iter()
        .position(|x| *x == w)
        .map(|n| n as u32)
        .or_else(|| w.parse().ok().filter(|n| *n < 1_000_000))
}

const BE: [&str; 8] = ["is", "are", "was", "were", "am", "be", "been", "being"];
const MODALS: [&str; 10] = [
    "will", "would", "should", "must", "can", "could", "may", "might", "shall", "to",
];
/// Participles of placing that say nothing beyond the relation after them (`is placed on the table`).
const PLACING: [&str; 32] = [
    "placed",
    "located",
    "sitting",
    "standing",
    "resting",
    "lying",
    "put",
    "set",
    "kept",
    "stored",
    "found",
    "positioned",
    "present",
    "visible",
    "seen",
    "sat",
    "situated",
    "poured",
    "dropped",
    "moved",
    "brought",
    "returned",
    "back",
    "left",
    "served",
    "sits",
    "stands",
    "rests",
    "lies",
    "lying",
    "thrown",
    "tossed",
];

impl Parser<'_> {
    fn peek(&self) -> Option<&str> {
        self.w.get(self.i).map(String::as_str)
    }

    fn at(&self, k: usize) -> Option<&str> {
        self.w.get(self.i + k).map(String::as_str)
    }

    fn eat(&mut self, word: &str) -> bool {
        if self.peek() == Some(word) {
            self.i += 1;
            true
        } else {
            false
        }
    }

    fn eat_any(&mut self, words: &[&str]) -> bool {
        match self.peek() {
            Some(w) if words.contains(&w) => {
                self.i += 1;
                true
            }
            _ => false,
        }
    }

    fn eat_seq(&mut self, words: &[&str]) -> bool {
        let end = self.i + words.len();
        if end <= self.w.len()
            && self.w[self.i..end]
                .iter()
                .map(String::as_str)
                .eq(words.iter().copied())
        {
            self.i = end;
            true
        } else {
            false
        }
    }

    fn at_clause_end(&self) -> bool {
        matches!(self.peek(), None | Some("and" | "or" | "but"))
    }

    /// Runs `f`, restoring the position when it fails.
    fn attempt<T>(&mut self, f: impl FnOnce(&mut Self) -> R<T>) -> R<T> {
        let (save, last) = (self.i, self.last.clone());
        let r = f(self);
        if r.is_err() {
            self.i = save;
            self.last = last;
        }
        r
    }

    fn disjunction(&mut self) -> R<Claim> {
        let either = self.eat("either");
        let mut parts = vec![self.conjunction()?];
        while self.eat("or") {
            match self.attempt(|p| p.conjunction()) {
                Ok(c) => parts.push(c),
                // `cup_1 is in the trash can or in the robot's hand`: the same subject.
                Err(()) => parts.push(self.continuation()?),
            }
        }
        match parts.len() {
            1 if either => Err(()),
            1 => Ok(parts.pop().expect("one")),
            _ => Ok(Claim::Or(parts)),
        }
    }

    fn conjunction(&mut self) -> R<Claim> {
        let mut parts = vec![self.clause()?];
        while matches!(self.peek(), Some("and" | "but")) && self.at(1) != Some("or") {
            self.i += 1;
            match self.attempt(|p| p.clause()) {
                Ok(c) => parts.push(c),
                // `the cup is empty and clean`, `... and is on the table`: the same subject.
                Err(()) => parts.push(self.continuation()?),
            }
        }
        Ok(if parts.len() == 1 {
            parts.pop().expect("one")
        } else {
            Claim::And(parts)
        })
    }

    /// A verb phrase about the last subject, after `and` / `or`.
    fn continuation(&mut self) -> R<Claim> {
        let subject = self.last.clone().ok_or(())?;
        self.attempt(|p| {
            let c = p.verb_phrase(&subject, false)?;
            if p.at_clause_end() {
                Ok(c)
            } else {
                Err(())
            }
        })
    }

    fn clause(&mut self) -> R<Claim> {
        let negated_sentence = self.attempt(|p| {
            if p.eat_seq(&["it", "is", "not", "the", "case", "that"]) || p.eat_seq(&["not", "that"])
            {
                Ok(())
            } else {
                Err(())
            }
        });
        if negated_sentence.is_ok() {
            return Ok(Claim::Not(Box::new(self.clause()?)));
        }
        // `there is ...`
        if let Ok(c) = self.attempt(|p| {
            if !p.eat("there") {
                return Err(());
            }
            let neg = p.there_verb()?;
            p.there_body(neg)
        }) {
            return Ok(c);
        }
        // `is there ...?`
        if let Ok(c) = self.attempt(|p| {
            if !(p.eat_any(&["is", "are", "was", "were"]) && p.eat("there")) {
                return Err(());
            }
            let neg = p.eat("not");
            p.there_body(neg)
        }) {
            return Ok(c);
        }
        // `is the cup empty?`, `does the cup contain liquid?`, `has the table been wiped?`
        if let Ok(c) = self.attempt(|p| {
            let aux = p.peek().ok_or(())?.to_string();
            let copula = BE.contains(&aux.as_str());
            let other = [
                "does", "do", "did", "has", "have", "had", "can", "will", "could",
            ]
            .contains(&aux.as_str());
            if !(copula || other) {
                return Err(());
            }
            p.i += 1;
            p.subject_and_verb(copula)
        }) {
            return Ok(c);
        }
        self.subject_and_verb(false)
    }

    /// A noun phrase (first without, then with a trailing prepositional phrase) and the verb phrase that
    /// ends the clause; `copula_before` when a fronted `is`/`are` already stood before the subject.
    fn subject_and_verb(&mut self, copula_before: bool) -> R<Claim> {
        for take_pp in [false, true] {
            if let Ok(c) = self.attempt(|p| {
                let np = p.noun_phrase(take_pp)?;
                p.last = Some(np.clone());
                let c = p.verb_phrase(&np, copula_before)?;
                if p.at_clause_end() {
                    Ok(c)
                } else {
                    Err(())
                }
            }) {
                return Ok(c);
            }
        }
        Err(())
    }

    /// The verb after `there`: `is`, `are`, `remains`, `exist`, `seems to be` ...; returns the negation.
    fn there_verb(&mut self) -> R<bool> {
        let mut neg = false;
        let mut verb = false;
        loop {
            match self.peek() {
                Some(w) if BE.contains(&w) || MODALS.contains(&w) => verb = true,
                Some("has" | "have" | "had") if self.at(1) == Some("been") => {}
                Some(
                    "remains" | "remain" | "exists" | "exist" | "appears" | "appear" | "seems"
                    | "seem" | "lies" | "sits" | "stands",
                ) => verb = true,
                Some("does" | "do" | "did") => {}
                Some("not" | "never") => neg = !neg,
                _ => break,
            }
            self.i += 1;
        }
        if verb {
            Ok(neg)
        } else {
            Err(())
        }
    }

    fn there_body(&mut self, neg: bool) -> R<Claim> {
        let np = self.noun_phrase(false)?;
        self.eat_seq(&["that", "is"]);
        self.eat_seq(&["which", "is"]);
        let c = if self.at_clause_end() {
            match &np {
                Np::Things { objects, .. } => Claim::Atom(Atom {
                    quant: np.there_quant(),
                    subject: Subject::Objects(objects.clone()),
                    pred: Pred::Exists,
                    negated: false,
                }),
                _ => return Err(()),
            }
        } else {
            let said = self.predicate(&np)?;
            self.build(&np, np.there_quant(), said, false)?
        };
        Ok(if neg { Claim::Not(Box::new(c)) } else { c })
    }

    /// Builds the claim `np said`, with `quant` for a set of objects and `neg` from the verb phrase.
    fn build(&self, np: &Np, quant: Quant, said: Said, neg: bool) -> R<Claim> {
        let (pred, inner) = match said {
            Said::Whole(c) => return Ok(if neg { Claim::Not(Box::new(c)) } else { c }),
            // `stained`, `closed`, `free of liquid`: one word for the opposite, not a denial (`the cup
            // is stained` is about a stained cup, not "no cup is clean").
            Said::Pred(p, true) if !matches!(np, Np::Substance { .. } | Np::Dirt { .. }) => {
                (Pred::Not(Box::new(p)), false)
            }
            Said::Pred(p, n) => (p, n),
            Said::Deny(p) => (p, true),
        };
        let atom = |quant, subject, pred, negated| {
            Claim::Atom(Atom {
                quant,
                subject,
                pred,
                negated,
            })
        };
        Ok(match np {
            Np::Things { objects, .. } => {
                atom(quant, Subject::Objects(objects.clone()), pred, inner ^ neg)
            }
            Np::Asset(a) => atom(Quant::The, Subject::Asset(a.clone()), pred, inner ^ neg),
            Np::Location(l) => atom(Quant::The, Subject::Location(l.clone()), pred, inner ^ neg),
            Np::Robot => atom(Quant::The, Subject::Robot, pred, inner ^ neg),
            Np::Hand => atom(Quant::The, Subject::Hand, pred, inner ^ neg),
            // `liquid remains in the cup`: the cup holds liquid.
            Np::Substance { no, kind } => {
                let Pred::Rel(Rel::In | Rel::On | Rel::At, target) = pred else {
                    return Err(());
                };
                let c = self.said_of_target(target, Pred::Liquid(kind.clone()))?;
                if *no ^ inner ^ neg {
                    Claim::Not(Box::new(c))
                } else {
                    c
                }
            }
            // `there is dirt on the table`: the table is not clean.
            Np::Dirt { no } => {
                let Pred::Rel(Rel::In | Rel::On | Rel::At, target) = pred else {
                    return Err(());
                };
                let c = self.said_of_target(target, Pred::Clean)?;
                if *no ^ inner ^ neg {
                    c
                } else {
                    Claim::Not(Box::new(c))
                }
            }
        })
    }

    fn said_of_target(&self, target: Target, pred: Pred) -> R<Claim> {
        let (quant, subject) = match target {
            Target::Asset(a) => (Quant::The, Subject::Asset(a)),
            Target::Location(l) => (Quant::The, Subject::Location(l)),
            Target::Object(q, o) => (q, Subject::Objects(o)),
        };
        Ok(Claim::Atom(Atom {
            quant,
            subject,
            pred,
            negated: false,
        }))
    }

    /// Auxiliaries, negation and the predicate or main verb after a subject. `copula` when a form of `be`
    /// came before the subject (a question).
    fn verb_phrase(&mut self, np: &Np, copula_before: bool) -> R<Claim> {
        let mut neg = false;
        let mut copula = copula_before;
        loop {
            match self.peek() {
                Some(w) if BE.contains(&w) => copula = true,
                Some("'s") => copula = true,
                Some("has" | "have" | "had") if self.at(1) == Some("been") => {}
                Some("does" | "do" | "did") => {}
                Some(w) if MODALS.contains(&w) => {}
                Some("not" | "never") => neg = !neg,
                Some("seems" | "seem" | "appears" | "appear" | "looks" | "look") => {
                    copula = true;
                    if self.at(1) == Some("like") {
                        return Err(());
                    }
                }
                Some("gets" | "get" | "got" | "becomes" | "become" | "became") => copula = true,
                _ => break,
            }
            self.i += 1;
        }
        let _ = copula;
        let said = match self.attempt(|p| p.main_verb(np)) {
            Ok(s) => s,
            Err(()) => self.predicate(np)?,
        };
        self.build(np, np.subject_quant(), said, neg)
    }

    /// `contains X`, `holds X`, `has X on it`, `remains on the table`.
    fn main_verb(&mut self, np: &Np) -> R<Said> {
        let verb = self.peek().ok_or(())?;
        if [
            "remains", "remain", "stays", "stay", "sits", "sit", "stands", "stand", "rests",
            "rest", "lies", "lie", "exists", "exist",
        ]
        .contains(&verb)
        {
            self.i += 1;
            return self.predicate(np);
        }
        let having = [
            "contains",
            "contain",
            "containing",
            "has",
            "have",
            "having",
            "holds",
            "hold",
            "holding",
            "carries",
            "carry",
            "carrying",
            "grips",
            "grip",
            "gripping",
            "grasps",
            "grasp",
            "grasping",
            "includes",
            "include",
            "keeps",
            "keep",
        ];
        if !having.contains(&verb) {
            return Err(());
        }
        self.i += 1;
        self.eat_any(&["got"]);
        self.having(np)
    }

    /// What comes after `has` / `holds` / `contains` / `is holding`.
    fn having(&mut self, np: &Np) -> R<Said> {
        // `has nothing in it`, `holds nothing`, `contains something`.
        let what = self.noun_phrase(false)?;
        let tail = |p: &mut Self| {
            p.eat_seq(&["in", "it"])
                || p.eat_seq(&["inside", "it"])
                || p.eat_seq(&["on", "it"])
                || p.eat_seq(&["on", "top", "of", "it"])
                || p.eat_seq(&["on", "top"])
                || p.eat_seq(&["on", "its", "surface"])
                || p.eat_seq(&["in", "its", "hand"])
                || p.eat_seq(&["in", "its", "gripper"])
                || p.eat_seq(&["in", "hand"])
                || p.eat_any(&["inside", "within"])
        };
        let whole_of = |quant, objects: &Objects, pred| {
            Said::Whole(Claim::Atom(Atom {
                quant,
                subject: Subject::Objects(objects.clone()),
                pred,
                negated: false,
            }))
        };
        let said = match (&what, np) {
            (Np::Substance { no, kind }, Np::Things { .. } | Np::Asset(_) | Np::Location(_)) => {
                if *no {
                    Said::Deny(Pred::Liquid(kind.clone()))
                } else {
                    Said::Pred(Pred::Liquid(kind.clone()), false)
                }
            }
            (Np::Dirt { no }, Np::Things { .. } | Np::Asset(_) | Np::Location(_)) => {
                Said::Pred(Pred::Clean, !*no)
            }
            // `holds nothing` / `contains anything`.
            (
                Np::Things {
                    objects:
                        Objects {
                            kind: Kind::Any,
                            mods,
                            other: false,
                        },
                    quant,
                    ..
                },
                Np::Things { .. } | Np::Asset(_) | Np::Location(_) | Np::Robot | Np::Hand,
            ) if mods.is_empty() && !matches!(np, Np::Asset(_) | Np::Location(_)) => match quant {
                Some(Quant::No) => Said::Pred(Pred::Empty, false),
                Some(Quant::Some) => Said::Pred(Pred::Empty, true),
                _ => return Err(()),
            },
            (Np::Things { objects, .. }, Np::Robot | Np::Hand) => {
                whole_of(what.object_quant(), objects, Pred::Held)
            }
            (Np::Things { objects, .. }, Np::Asset(a)) => whole_of(
                what.object_quant(),
                objects,
                Pred::Rel(Rel::On, Target::Asset(a.clone())),
            ),
            (Np::Things { objects, .. }, Np::Location(l)) => whole_of(
                what.object_quant(),
                objects,
                Pred::Rel(Rel::On, Target::Location(l.clone())),
            ),
            _ => return Err(()),
        };
        tail(self);
        Ok(said)
    }

    /// A predicate after `is` (or in its place): adjectives, participles, relations.
    fn predicate(&mut self, np: &Np) -> R<Said> {
        self.eat("being");
        while matches!(self.peek(), Some(w) if PLACING.contains(&w))
            && self.at(1).is_some_and(|n| {
                is_preposition(n) || PLACING.contains(&n) || matches!(n, "away" | "out" | "off")
            })
        {
            // `thrown away`, `thrown out` carry meaning: leave them to the match below.
            if matches!(self.peek(), Some("thrown" | "tossed"))
                && matches!(self.at(1), Some("away" | "out"))
            {
                break;
            }
            if self.peek() == Some("poured") && self.at(1) == Some("out") {
                break;
            }
            self.i += 1;
        }
        let w = self.peek().ok_or(())?.to_string();
        let pred = |p: Pred| Ok(Said::Pred(p, false));
        let not = |p: Pred| Ok(Said::Pred(p, true));
        match w.as_str() {
            "held" | "grasped" | "gripped" | "carried" | "grabbed" | "picked" => {
                self.i += 1;
                self.eat("up");
                if self.eat("by") || self.eat("in") || self.eat("with") {
                    let t = self.noun_phrase(false)?;
                    if !matches!(t, Np::Robot | Np::Hand) {
                        return Err(());
                    }
                } else if self.eat_any(&["from", "off"]) {
                    self.noun_phrase(false)?;
                }
                pred(Pred::Held)
            }
            "holding" | "carrying" | "gripping" | "grasping" | "having" | "containing" => {
                self.i += 1;
                self.having(np)
            }
            "empty" | "emptied" | "drained" | "clear" | "cleared" | "free" | "devoid" | "void" => {
                self.i += 1;
                if w == "empty" && self.eat("handed") {
                    return pred(Pred::Empty);
                }
                let of = self.eat("of") || self.eat("from");
                if !of {
                    if matches!(w.as_str(), "free" | "devoid" | "void") {
                        return Err(());
                    }
                    // `the table is clear`: nothing on it.
                    return pred(Pred::Empty);
                }
                let what = self.noun_phrase(false)?;
                match what {
                    Np::Substance { kind, .. } => not(Pred::Liquid(kind)),
                    Np::Dirt { .. } => pred(Pred::Clean),
                    Np::Things { objects, .. } => {
                        let target = match np {
                            Np::Asset(a) => Target::Asset(a.clone()),
                            Np::Location(l) => Target::Location(l.clone()),
                            _ => return Err(()),
                        };
                        Ok(Said::Whole(Claim::Atom(Atom {
                            quant: Quant::No,
                            subject: Subject::Objects(objects),
                            pred: Pred::Rel(Rel::On, target),
                            negated: false,
                        })))
                    }
                    _ => Err(()),
                }
            }
            "full" | "filled" | "refilled" | "wet" => {
                self.i += 1;
                if self.eat("of") || self.eat("with") {
                    match self.noun_phrase(false)? {
                        Np::Substance { kind, no: false } => return pred(Pred::Liquid(kind)),
                        _ => return Err(()),
                    }
                }
                pred(Pred::Liquid(None))
            }
            "clean" | "cleaned" | "wiped" | "spotless" | "tidy" | "tidied" | "scrubbed"
            | "unstained" => {
                self.i += 1;
                self.eat_any(&["clean", "down", "off", "up"]);
                if self.eat("of") {
                    match self.noun_phrase(false)? {
                        Np::Dirt { .. } => {}
                        _ => return Err(()),
                    }
                }
                pred(Pred::Clean)
            }
            "dirty" | "stained" | "soiled" | "messy" | "unclean" | "grimy" | "used" | "unwiped"
            | "smudged" | "sticky" => {
                self.i += 1;
                if self.eat("with") || self.eat("by") {
                    match self.noun_phrase(false)? {
                        Np::Dirt { no: false } | Np::Substance { no: false, .. } => {}
                        _ => return Err(()),
                    }
                }
                not(Pred::Clean)
            }
            "open" | "opened" | "ajar" | "unlocked" => {
                self.i += 1;
                pred(Pred::Open)
            }
            "closed" | "shut" | "locked" => {
                self.i += 1;
                not(Pred::Open)
            }
            "thrown" | "tossed" | "disposed" | "discarded" | "trashed" | "binned" | "dumped" => {
                self.i += 1;
                self.eat_any(&["away", "out", "of"]);
                if self.peek().is_some_and(is_preposition) {
                    let (rel, target) = self.prepositional()?;
                    return self.relation(rel, target, false);
                }
                let trash = self.voc.trash.clone().ok_or(())?;
                pred(Pred::Rel(Rel::In, Target::Asset(trash)))
            }
            "poured" => {
                self.i += 1;
                if self.eat_any(&["out", "away", "off"]) {
                    return pred(Pred::Empty);
                }
                Err(())
            }
            "removed" | "taken" | "moved" | "gone" | "missing" | "absent" | "out" | "outside"
            | "off" | "away" => {
                self.i += 1;
                self.eat_any(&["out", "away", "off"]);
                if !(self.eat("of") || self.eat("from") || self.eat("off"))
                    && (!matches!(w.as_str(), "out" | "outside" | "off") || self.at_clause_end())
                {
                    return Err(());
                }
                let t = self.target()?;
                self.relation(Rel::On, t, true)
            }
            _ => {
                let (rel, target) = self.prepositional()?;
                self.relation(rel, target, false)
            }
        }
    }

    /// A relation to a target; the hand as a target means held.
    fn relation(&self, rel: Rel, target: Np, negated: bool) -> R<Said> {
        let q = target_quant(&target);
        let t = match target {
            Np::Hand => return Ok(Said::Pred(Pred::Held, negated)),
            Np::Asset(a) => Target::Asset(a),
            Np::Location(l) => Target::Location(l),
            Np::Things { objects, .. } => Target::Object(q, objects),
            _ => return Err(()),
        };
        Ok(Said::Pred(Pred::Rel(rel, t), negated))
    }

    /// `on the table`, `in the robot's hand`, `next to the other cup`, `in front of the table`.
    fn prepositional(&mut self) -> R<(Rel, Np)> {
        let rel = if self.eat_seq(&["in", "front", "of"]) {
            Rel::Near
        } else if self.eat_seq(&["on", "top", "of"])
            || self.eat_any(&["on", "onto", "upon", "atop"])
        {
            Rel::On
        } else if self.eat_seq(&["inside", "of"])
            || self.eat_any(&["in", "inside", "into", "within"])
        {
            Rel::In
        } else if self.eat_any(&["under", "underneath", "below", "beneath"]) {
            Rel::Under
        } else if self.eat_seq(&["next", "to"])
            || self.eat_seq(&["close", "to"])
            || self.eat_seq(&["adjacent", "to"])
            || self.eat_seq(&["near", "to"])
            || self.eat_seq(&["right", "next", "to"])
            || self.eat_any(&["near", "beside", "by", "alongside", "nearby"])
        {
            Rel::Near
        } else if self.eat("at") {
            Rel::At
        } else {
            return Err(());
        };
        let t = self.target()?;
        Ok((rel, t))
    }

    fn target(&mut self) -> R<Np> {
        if self.eat("hand") {
            return Ok(Np::Hand);
        }
        let t = self.noun_phrase(false)?;
        match t {
            Np::Substance { .. } | Np::Dirt { .. } => Err(()),
            Np::Robot => Err(()),
            _ => Ok(t),
        }
    }

    fn quantifier(&mut self) -> Option<Quant> {
        let n = |p: &Self, k: usize| p.at(k).and_then(number);
        let seqs: [(&[&str], Quant); 22] = [
            (&["not", "all"], Quant::NotEvery),
            (&["not", "every"], Quant::NotEvery),
            (&["not", "a", "single"], Quant::No),
            (&["not", "one"], Quant::No),
            (&["not", "any"], Quant::No),
            (&["a", "single"], Quant::Exactly(1)),
            (&["only", "one"], Quant::Exactly(1)),
            (&["just", "one"], Quant::Exactly(1)),
            (&["one", "or", "more"], Quant::Some),
            (&["one", "of"], Quant::Some),
            (&["all"], Quant::Every),
            (&["every"], Quant::Every),
            (&["each"], Quant::Every),
            (&["both"], Quant::Both),
            (&["none"], Quant::No),
            (&["neither"], Quant::No),
            (&["no"], Quant::No),
            (&["any"], Quant::Some),
            (&["some"], Quant::Some),
            (&["a"], Quant::Some),
            (&["an"], Quant::Some),
            (&["another"], Quant::Some),
        ];
        for (s, q) in seqs {
            if self.eat_seq(s) {
                self.eat("of");
                return Some(q);
            }
        }
        let bound = |p: &mut Self, words: &[&str], f: BoundOf| {
            let k = words.len();
            if p.w.len() > p.i + k
                && p.w[p.i..p.i + k]
                    .iter()
                    .map(String::as_str)
                    .eq(words.iter().copied())
            {
                if let Some(q) = n(p, k).and_then(f) {
                    p.i += k + 1;
                    p.eat("of");
                    return Some(q);
                }
            }
            None
        };
        let forms: [(&[&str], BoundOf); 8] = [
            (&["at", "least"], |v| Some(Quant::AtLeast(v))),
            (&["at", "most"], |v| Some(Quant::AtMost(v))),
            (&["no", "more", "than"], |v| Some(Quant::AtMost(v))),
            (&["more", "than"], |v| Some(Quant::AtLeast(v + 1))),
            (&["fewer", "than"], |v| v.checked_sub(1).map(Quant::AtMost)),
            (&["less", "than"], |v| v.checked_sub(1).map(Quant::AtMost)),
            (&["exactly"], |v| Some(Quant::Exactly(v))),
            (&["only"], |v| Some(Quant::Exactly(v))),
        ];
        for (words, f) in forms {
            if let Some(q) = bound(self, words, f) {
                return Some(q);
            }
        }
        if let Some(v) = n(self, 0) {
            self.i += 1;
            self.eat("of");
            return Some(if v == 0 { Quant::No } else { Quant::Exactly(v) });
        }
        None
    }

    /// A noun phrase; with `take_pp` it also takes a relation after the noun as a restriction
    /// (`the cup on the table`).
    fn noun_phrase(&mut self, take_pp: bool) -> R<Np> {
        let thing = |quant| Np::Things {
            quant: Some(quant),
            definite: false,
            plural: false,
            objects: Objects {
                kind: Kind::Any,
                mods: Vec::new(),
                other: false,
            },
        };
        match self.peek() {
            Some("nothing") => {
                self.i += 1;
                return self.post_modifiers(thing(Quant::No), take_pp);
            }
            Some("anything" | "something") => {
                self.i += 1;
                return self.post_modifiers(thing(Quant::Some), take_pp);
            }
            Some("everything") => {
                self.i += 1;
                return self.post_modifiers(thing(Quant::Every), take_pp);
            }
            Some("it" | "they" | "them" | "this" | "these") if !self.noun_follows(1) => {
                self.i += 1;
                return Ok(self.last.clone().unwrap_or(Np::Things {
                    quant: None,
                    definite: true,
                    plural: false,
                    objects: Objects {
                        kind: Kind::Any,
                        mods: Vec::new(),
                        other: false,
                    },
                }));
            }
            _ => {}
        }
        let no_quant = self.peek() == Some("no");
        let mut quant = self.quantifier();
        if quant == Some(Quant::No) && self.peek() == Some("one") && !self.noun_follows(1) {
            return Err(());
        }
        let mut definite = self.eat_any(&[
            "the", "its", "their", "this", "these", "those", "that", "his", "her", "my", "our",
            "your",
        ]);
        if quant.is_none() && definite {
            // `the two cups`, `the only cup`.
            quant = self.quantifier().or(quant);
        }
        let mut mods = Vec::new();
        let mut other = false;
        loop {
            let w = self.peek().ok_or(())?;
            let m = match w {
                "other" | "second" | "remaining" => {
                    other = true;
                    self.i += 1;
                    continue;
                }
                "held" | "grasped" | "carried" => (Pred::Held, false),
                "empty" => (Pred::Empty, false),
                "full" | "filled" => (Pred::Liquid(None), false),
                "stained" | "dirty" | "used" => (Pred::Clean, true),
                "clean" | "unused" => (Pred::Clean, false),
                "open" | "opened" => (Pred::Open, false),
                "closed" | "shut" => (Pred::Open, true),
                _ => break,
            };
            // An adjective is a modifier only before a noun.
            if !self.noun_follows(1) {
                break;
            }
            self.i += 1;
            mods.push(m);
        }
        if self.peek() == Some("another") {
            other = true;
        }
        let (noun, len, plural) = self.voc.noun_at(self.w, self.i).ok_or(())?;
        self.i += len;
        let np = match noun {
            Noun::Type(t) => Np::Things {
                quant,
                definite,
                plural,
                objects: Objects {
                    kind: Kind::Type(t),
                    mods,
                    other,
                },
            },
            Noun::Instance(n) => {
                definite = true;
                Np::Things {
                    quant,
                    definite,
                    plural: false,
                    objects: Objects {
                        kind: Kind::Instance(n),
                        mods,
                        other,
                    },
                }
            }
            Noun::Thing => Np::Things {
                quant,
                definite,
                plural,
                objects: Objects {
                    kind: Kind::Any,
                    mods,
                    other,
                },
            },
            Noun::Asset(a) => {
                self.part_of_asset();
                Np::Asset(a)
            }
            Noun::Location(l) => Np::Location(l),
            Noun::Robot => {
                if self.eat(POSSESSIVE) || self.eat("s") {
                    match self.voc.noun_at(self.w, self.i) {
                        Some((Noun::Hand, len, _)) => {
                            self.i += len;
                            Np::Hand
                        }
                        _ => return Err(()),
                    }
                } else {
                    Np::Robot
                }
            }
            Noun::Hand => Np::Hand,
            Noun::Substance(kind) => {
                // `the cup's contents`, `coffee in the cup`.
                Np::Substance {
                    no: no_quant || quant == Some(Quant::No),
                    kind,
                }
            }
            Noun::Dirt => Np::Dirt {
                no: no_quant || quant == Some(Quant::No),
            },
        };
        if let Np::Things { .. } = np {
            // `the cup's contents`: what the cup holds.
            if self.eat(POSSESSIVE) {
                return Err(());
            }
            return self.post_modifiers(np, take_pp);
        }
        Ok(np)
    }

    /// `the table's top`, `the oven door`, `the table surface`: the asset itself.
    fn part_of_asset(&mut self) {
        let save = self.i;
        self.eat(POSSESSIVE);
        if !self.eat_any(&[
            "top", "surface", "door", "lid", "inside", "interior", "tabletop",
        ]) {
            self.i = save;
        }
        self.eat_any(&["top", "surface"]);
    }

    fn noun_follows(&self, k: usize) -> bool {
        let mut j = self.i + k;
        // Adjectives may stack: `the other empty cup`.
        while self.w.get(j).is_some_and(|w| {
            matches!(
                w.as_str(),
                "other"
                    | "held"
                    | "empty"
                    | "full"
                    | "filled"
                    | "stained"
                    | "dirty"
                    | "used"
                    | "clean"
                    | "open"
                    | "closed"
                    | "second"
                    | "remaining"
            )
        }) {
            j += 1;
        }
        self.voc.noun_at(self.w, j).is_some()
    }

    fn post_modifiers(&mut self, mut np: Np, take_pp: bool) -> R<Np> {
        let Np::Things {
            objects: ref mut o, ..
        } = np
        else {
            return Ok(np);
        };
        loop {
            let save = self.i;
            if self.eat("with")
                || self.eat("of")
                || self.eat_seq(&["full", "of"])
                || self.eat_seq(&["filled", "with"])
            {
                match self.noun_phrase(false) {
                    Ok(Np::Substance { no, kind }) => {
                        self.eat_seq(&["in", "it"]);
                        o.mods.push((Pred::Liquid(kind), no));
                        continue;
                    }
                    Ok(Np::Things {
                        quant: Some(Quant::No),
                        objects:
                            Objects {
                                kind: Kind::Any, ..
                            },
                        ..
                    }) => {
                        self.eat_seq(&["in", "it"]);
                        o.mods.push((Pred::Empty, false));
                        continue;
                    }
                    Ok(Np::Dirt { no }) => {
                        o.mods.push((Pred::Clean, !no));
                        continue;
                    }
                    _ => {
                        self.i = save;
                        break;
                    }
                }
            }
            if self.eat("without") {
                match self.noun_phrase(false) {
                    Ok(Np::Substance { kind, .. }) => {
                        o.mods.push((Pred::Liquid(kind), true));
                        continue;
                    }
                    _ => {
                        self.i = save;
                        break;
                    }
                }
            }
            // `the cup the robot is holding`, `the cup that the robot holds`.
            if self.eat_seq(&["that", "the", "robot"]) || self.eat_seq(&["the", "robot"]) {
                self.eat_any(&["is", "has"]);
                if self.eat_any(&[
                    "holding", "holds", "carries", "carrying", "grasped", "grasps", "has", "held",
                ]) {
                    o.mods.push((Pred::Held, false));
                    continue;
                }
                self.i = save;
                break;
            }
            if self.eat_any(&["held", "grasped", "carried"]) || self.eat_seq(&["being", "held"]) {
                if (self.eat("by") || self.eat("in"))
                    && !matches!(self.target(), Ok(Np::Hand | Np::Robot))
                {
                    self.i = save;
                    break;
                }
                o.mods.push((Pred::Held, false));
                continue;
            }
            // `that is on the table`, `which are still in the oven`; without `take_pp` only relative
            // clauses (a bare relation after the noun is then the predicate).
            let relative = self.eat_any(&["that", "which", "who"]);
            if relative || take_pp {
                if relative {
                    self.eat_any(&["is", "are", "was", "were"]);
                }
                let np_now = Np::Things {
                    quant: None,
                    definite: true,
                    plural: false,
                    objects: o.clone(),
                };
                let r = if relative {
                    self.attempt(|p| match p.attempt(|p| p.main_verb(&np_now)) {
                        Ok(Said::Pred(pred, n)) => Ok(Said::Pred(pred, n)),
                        Ok(Said::Deny(pred)) => Ok(Said::Pred(pred, true)),
                        _ => p.predicate(&np_now),
                    })
                } else {
                    self.attempt(|p| {
                        let (rel, t) = p.prepositional()?;
                        p.relation(rel, t, false)
                    })
                };
                match r {
                    Ok(Said::Pred(p, n)) => {
                        o.mods.push((p, n));
                        continue;
                    }
                    _ => {
                        self.i = save;
                        break;
                    }
                }
            }
            break;
        }
        Ok(np)
    }
}

fn target_quant(np: &Np) -> Quant {
    match np {
        Np::Things { quant: Some(q), .. } => *q,
        Np::Things { plural: true, .. } => Quant::Some,
        _ => Quant::The,
    }
}

fn is_preposition(w: &str) -> bool {
    matches!(
        w,
        "on" | "onto"
            | "upon"
            | "atop"
            | "in"
            | "inside"
            | "into"
            | "within"
            | "under"
            | "underneath"
            | "below"
            | "beneath"
            | "next"
            | "close"
            | "adjacent"
            | "near"
            | "beside"
            | "by"
            | "alongside"
            | "at"
            | "right"
    )
}

impl fmt::Display for Quant {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Quant::The | Quant::ThePlural => f.write_str("the"),
            Quant::Some => f.write_str("some"),
            Quant::Every => f.write_str("every"),
            Quant::Both => f.write_str("both"),
            Quant::No => f.write_str("no"),
            Quant::NotEvery => f.write_str("not every"),
            Quant::Exactly(n) => write!(f, "exactly {n}"),
            Quant::AtLeast(n) => write!(f, "at least {n}"),
            Quant::AtMost(n) => write!(f, "at most {n}"),
        }
    }
}

impl fmt::Display for Objects {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.other {
            f.write_str("other ")?;
        }
        match &self.kind {
            Kind::Type(t) => f.write_str(t)?,
            Kind::Instance(n) => f.write_str(n)?,
            Kind::Any => f.write_str("object")?,
        }
        for (p, neg) in &self.mods {
            write!(f, " that {}{p}", if *neg { "is not " } else { "is " })?;
        }
        Ok(())
    }
}

impl fmt::Display for Target {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Target::Asset(a) => write!(f, "the {a}"),
            Target::Location(l) => f.write_str(l),
            Target::Object(q, o) => write!(f, "{q} {o}"),
        }
    }
}

impl fmt::Display for Pred {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Pred::Liquid(None) => f.write_str("holding liquid"),
            Pred::Liquid(Some(k)) => write!(f, "holding {k}"),
            Pred::Empty => f.write_str("empty"),
            Pred::Clean => f.write_str("clean"),
            Pred::Open => f.write_str("open"),
            Pred::Held => f.write_str("in the robot's hand"),
            Pred::Exists => f.write_str("there"),
            Pred::Not(p) => write!(f, "not {p}"),
            Pred::Rel(r, t) => {
                let r = match r {
                    Rel::On => "on",
                    Rel::In => "in",
                    Rel::Under => "under",
                    Rel::Near => "next to",
                    Rel::At => "at",
                };
                write!(f, "{r} {t}")
            }
        }
    }
}

impl fmt::Display for Atom {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.subject {
            Subject::Objects(o) => write!(f, "{} {o}", self.quant)?,
            Subject::Asset(a) => write!(f, "the {a}")?,
            Subject::Location(l) => f.write_str(l)?,
            Subject::Robot => f.write_str("the robot")?,
            Subject::Hand => f.write_str("the robot's hand")?,
        }
        write!(
            f,
            " is {}{}",
            if self.negated { "not " } else { "" },
            self.pred
        )
    }
}

impl fmt::Display for Claim {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let join = |f: &mut fmt::Formatter<'_>, parts: &[Claim], word: &str| {
            for (i, p) in parts.iter().enumerate() {
                if i > 0 {
                    write!(f, " {word} ")?;
                }
                write!(f, "{p}")?;
            }
            Ok(())
        };
        match self {
            Claim::Atom(a) => write!(f, "{a}"),
            Claim::Not(c) => write!(f, "not ({c})"),
            Claim::And(parts) => join(f, parts, "and"),
            Claim::Or(parts) => join(f, parts, "or"),
        }
    }
}
