//! The small vocabulary of preconditions and effects over the robot's symbolic state.
//!
//! Predicates (arguments are `@name` parameters of the node, or quoted / bare constants):
//!
//! | predicate | meaning | tracked by the verifier |
//! |---|---|---|
//! | `robot_at(L)` | the robot base is at location L | yes |
//! | `hand_empty` | the robot's hand holds nothing | yes |
//! | `holding(O)` | the robot's hand holds O (a type such as `cup` or an instance such as `cup_1`) | yes |
//! | `asset_open(A)` / `asset_closed(A)` | asset A is open / closed | yes |
//! | `on(O, A)`, `inside(O, A)`, `object_at(O, A)` | where an object is | no (assumed) |
//! | `contains_liquid(O)`, `clean(A)` | contents of a container, cleanliness of a surface | no (assumed) |
//!
//! A precondition is a formula: atoms combined with `not`, `and`, `or` (also `!`, `&`, `|`) and parentheses,
//! e.g. `hand_empty or holding(@object)`. An effect is a literal: an atom or `not` an atom.

use std::fmt;

/// A predicate of the vocabulary.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Predicate {
    /// `robot_at(location)`.
    RobotAt,
    /// `hand_empty`.
    HandEmpty,
    /// `holding(object)`.
    Holding,
    /// `on(object, asset)`.
    On,
    /// `inside(object, asset)`.
    Inside,
    /// `object_at(object, asset)`.
    ObjectAt,
    /// `asset_open(asset)`.
    AssetOpen,
    /// `asset_closed(asset)`.
    AssetClosed,
    /// `contains_liquid(object)`.
    ContainsLiquid,
    /// `clean(asset)`.
    Clean,
}

const ALL: [Predicate; 10] = [
    Predicate::RobotAt,
    Predicate::HandEmpty,
    Predicate::Holding,
    Predicate::On,
    Predicate::Inside,
    Predicate::ObjectAt,
    Predicate::AssetOpen,
    Predicate::AssetClosed,
    Predicate::ContainsLiquid,
    Predicate::Clean,
];

impl Predicate {
    /// The predicate's name as written.
    pub fn name(self) -> &'static str {
        match self {
            Predicate::RobotAt => "robot_at",
            Predicate::HandEmpty => "hand_empty",
            Predicate::Holding => "holding",
            Predicate::On => "on",
            Predicate::Inside => "inside",
            Predicate::ObjectAt => "object_at",
            Predicate::AssetOpen => "asset_open",
            Predicate::AssetClosed => "asset_closed",
            Predicate::ContainsLiquid => "contains_liquid",
            Predicate::Clean => "clean",
        }
    }

    /// How many arguments it takes.
    pub fn arity(self) -> usize {
        match self {
            Predicate::HandEmpty => 0,
            Predicate::On | Predicate::Inside | Predicate::ObjectAt => 2,
            _ => 1,
        }
    }

    /// The predicate with this name.
    pub fn from_name(name: &str) -> Option<Predicate> {
        ALL.into_iter().find(|p| p.name() == name)
    }

    /// Whether the verifier tracks it (others are assumed to hold and effects on them are ignored).
    pub fn is_tracked(self) -> bool {
        matches!(
            self,
            Predicate::RobotAt
                | Predicate::HandEmpty
                | Predicate::Holding
                | Predicate::AssetOpen
                | Predicate::AssetClosed
        )
    }
}

/// An argument of an atom.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Term {
    /// `@name`: the node's argument of that name (stored without `@`).
    Param(String),
    /// A fixed name, e.g. `current_loc`.
    Const(String),
}

impl fmt::Display for Term {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Term::Param(p) => write!(f, "@{p}"),
            Term::Const(c) => f.write_str(c),
        }
    }
}

/// A predicate applied to its arguments.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Atom {
    /// The predicate.
    pub predicate: Predicate,
    /// Its arguments, as many as its arity.
    pub args: Vec<Term>,
}

impl Atom {
    /// The atom written out, with each term shown by `term`.
    pub fn render(&self, term: &dyn Fn(&Term) -> String) -> String {
        if self.args.is_empty() {
            self.predicate.name().to_string()
        } else {
            let args: Vec<String> = self.args.iter().map(term).collect();
            format!("{}({})", self.predicate.name(), args.join(", "))
        }
    }
}

impl fmt::Display for Atom {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.render(&|t| t.to_string()))
    }
}

/// A precondition.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Formula {
    /// An atom.
    Atom(Atom),
    /// Negation.
    Not(Box<Formula>),
    /// Conjunction.
    And(Vec<Formula>),
    /// Disjunction.
    Or(Vec<Formula>),
}

impl Formula {
    /// The formula written out, with each term shown by `term`.
    pub fn render(&self, term: &dyn Fn(&Term) -> String) -> String {
        fn go(f: &Formula, term: &dyn Fn(&Term) -> String, top: bool) -> String {
            match f {
                Formula::Atom(a) => a.render(term),
                Formula::Not(x) => format!("not {}", go(x, term, false)),
                Formula::And(xs) | Formula::Or(xs) => {
                    let sep = if matches!(f, Formula::And(_)) {
                        " and "
                    } else {
                        " or "
                    };
                    let s = xs
                        .iter()
                        .map(|x| go(x, term, false))
                        .collect::<Vec<_>>()
                        .join(sep);
                    if top {
                        s
                    } else {
                        format!("({s})")
                    }
                }
            }
        }
        go(self, term, true)
    }

    /// Every parameter the formula mentions.
    pub fn params(&self) -> Vec<&str> {
        let mut out = Vec::new();
        fn go<'a>(f: &'a Formula, out: &mut Vec<&'a str>) {
            match f {
                Formula::Atom(a) => out.extend(a.args.iter().filter_map(|t| match t {
                    Term::Param(p) => Some(p.as_str()),
                    Term::Const(_) => None,
                })),
                Formula::Not(x) => go(x, out),
                Formula::And(xs) | Formula::Or(xs) => xs.iter().for_each(|x| go(x, out)),
            }
        }
        go(self, &mut out);
        out
    }
}

impl fmt::Display for Formula {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.render(&|t| t.to_string()))
    }
}

/// An effect: an atom made true, or (negated) made false.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Literal {
    /// False for `not atom`.
    pub positive: bool,
    /// The atom.
    pub atom: Atom,
}

impl Literal {
    /// The literal written out, with each term shown by `term`.
    pub fn render(&self, term: &dyn Fn(&Term) -> String) -> String {
        if self.positive {
            self.atom.render(term)
        } else {
            format!("not {}", self.atom.render(term))
        }
    }
}

impl fmt::Display for Literal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.render(&|t| t.to_string()))
    }
}

/// A syntax error in a formula: the character offset in its text and a message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FormulaError {
    /// 0-based character offset in the formula's text.
    pub offset: usize,
    /// What is wrong.
    pub message: String,
}

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Word(String),
    Param(String),
    Quoted(String),
    Open,
    Close,
    Comma,
    Not,
    And,
    Or,
}

fn tokenize(text: &str) -> Result<Vec<(usize, Tok)>, FormulaError> {
    let chars: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    let word_char = |c: char| c.is_alphanumeric() || c == '_';
    while i < chars.len() {
        let c = chars[i];
        let start = i;
        match c {
            c if c.is_whitespace() => {
                i += 1;
                continue;
            }
            '(' => out.push((i, Tok::Open)),
            ')' => out.push((i, Tok::Close)),
            ',' => out.push((i, Tok::Comma)),
            '!' => out.push((i, Tok::Not)),
            '&' | '|' => {
                if chars.get(i + 1) == Some(&c) {
                    i += 1;
                }
                out.push((start, if c == '&' { Tok::And } else { Tok::Or }));
            }
            '"' | '\'' => {
                let mut s = String::new();
                i += 1;
                while i < chars.len() && chars[i] != c {
                    s.push(chars[i]);
                    i += 1;
                }
                if i >= chars.len() {
                    return Err(FormulaError {
                        offset: start,
                        message: "unterminated quoted name".into(),
                    });
                }
                out.push((start, Tok::Quoted(s)));
            }
            '@' => {
                let mut s = String::new();
                i += 1;
                while i < chars.len() && word_char(chars[i]) {
                    s.push(chars[i]);
                    i += 1;
                }
                if s.is_empty() {
                    return Err(FormulaError {
                        offset: start,
                        message: "expected a parameter name after '@'".into(),
                    });
                }
                out.push((start, Tok::Param(s)));
                continue;
            }
            c if word_char(c) => {
                let mut s = String::new();
                while i < chars.len() && word_char(chars[i]) {
                    s.push(chars[i]);
                    i += 1;
                }
                let t = match s.as_str() {
                    "not" => Tok::Not,
                    "and" => Tok::And,
                    "or" => Tok::Or,
                    _ => Tok::Word(s),
                };
                out.push((start, t));
                continue;
            }
            other => {
                return Err(FormulaError {
                    offset: i,
                    message: format!("unexpected '{other}'"),
                })
            }
        }
        i += 1;
    }
    Ok(out)
}

struct P {
    toks: Vec<(usize, Tok)>,
    i: usize,
    end: usize,
}

impl P {
    fn peek(&self) -> Option<&Tok> {
        self.toks.get(self.i).map(|(_, t)| t)
    }

    fn offset(&self) -> usize {
        self.toks.get(self.i).map(|(o, _)| *o).unwrap_or(self.end)
    }

    fn err<T>(&self, message: impl Into<String>) -> Result<T, FormulaError> {
        Err(FormulaError {
            offset: self.offset(),
            message: message.into(),
        })
    }

    fn or(&mut self) -> Result<Formula, FormulaError> {
        let mut xs = vec![self.and()?];
        while self.peek() == Some(&Tok::Or) {
            self.i += 1;
            xs.push(self.and()?);
        }
        Ok(if xs.len() == 1 {
            xs.remove(0)
        } else {
            Formula::Or(xs)
        })
    }

    fn and(&mut self) -> Result<Formula, FormulaError> {
        let mut xs = vec![self.unary()?];
        while self.peek() == Some(&Tok::And) {
            self.i += 1;
            xs.push(self.unary()?);
        }
        Ok(if xs.len() == 1 {
            xs.remove(0)
        } else {
            Formula::And(xs)
        })
    }

    fn unary(&mut self) -> Result<Formula, FormulaError> {
        match self.peek() {
            Some(Tok::Not) => {
                self.i += 1;
                Ok(Formula::Not(Box::new(self.unary()?)))
            }
            Some(Tok::Open) => {
                self.i += 1;
                let f = self.or()?;
                if self.peek() != Some(&Tok::Close) {
                    return self.err("expected ')'");
                }
                self.i += 1;
                Ok(f)
            }
            _ => Ok(Formula::Atom(self.atom()?)),
        }
    }

    fn atom(&mut self) -> Result<Atom, FormulaError> {
        let start = self.offset();
        let name = match self.peek() {
            Some(Tok::Word(w)) => w.clone(),
            Some(_) => return self.err("expected a predicate such as holding(@object)"),
            None => return self.err("unexpected end: expected a predicate"),
        };
        let Some(predicate) = Predicate::from_name(&name) else {
            let known: Vec<&str> = ALL.iter().map(|p| p.name()).collect();
            return self.err(format!(
                "unknown predicate '{name}' (known: {})",
                known.join(", ")
            ));
        };
        self.i += 1;
        let mut args = Vec::new();
        if self.peek() == Some(&Tok::Open) {
            self.i += 1;
            if self.peek() != Some(&Tok::Close) {
                loop {
                    let t = match self.peek() {
                        Some(Tok::Param(p)) => Term::Param(p.clone()),
                        Some(Tok::Word(w)) => Term::Const(w.clone()),
                        Some(Tok::Quoted(q)) => Term::Const(q.clone()),
                        _ => return self.err("expected an argument: @name or a name"),
                    };
                    self.i += 1;
                    args.push(t);
                    match self.peek() {
                        Some(Tok::Comma) => self.i += 1,
                        Some(Tok::Close) => break,
                        _ => return self.err("expected ',' or ')'"),
                    }
                }
            }
            self.i += 1;
        }
        if args.len() != predicate.arity() {
            return Err(FormulaError {
                offset: start,
                message: format!(
                    "{name} takes {} argument{}, not {}",
                    predicate.arity(),
                    if predicate.arity() == 1 { "" } else { "s" },
                    args.len()
                ),
            });
        }
        Ok(Atom { predicate, args })
    }
}

fn parser(text: &str) -> Result<P, FormulaError> {
    Ok(P {
        toks: tokenize(text)?,
        i: 0,
        end: text.chars().count(),
    })
}

/// Parses a precondition such as `hand_empty or holding(@object)`.
pub fn parse_formula(text: &str) -> Result<Formula, FormulaError> {
    let mut p = parser(text)?;
    if p.toks.is_empty() {
        return p.err("empty precondition");
    }
    let f = p.or()?;
    if p.peek().is_some() {
        return p.err("unexpected text after the precondition");
    }
    Ok(f)
}

/// Parses an effect such as `holding(@object)` or `not asset_open(@asset)`.
pub fn parse_literal(text: &str) -> Result<Literal, FormulaError> {
    let mut p = parser(text)?;
    if p.toks.is_empty() {
        return p.err("empty effect");
    }
    let mut positive = true;
    while p.peek() == Some(&Tok::Not) {
        positive = !positive;
        p.i += 1;
    }
    let atom = p.atom()?;
    if p.peek().is_some() {
        return p.err("an effect is a single atom, optionally with 'not'");
    }
    Ok(Literal { positive, atom })
}
