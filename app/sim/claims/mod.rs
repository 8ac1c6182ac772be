//! Claims about the simulated world, as visual checks phrase them: read with a small grammar
//! ([`grammar`]), checked against the world with evidence ([`evaluate`]). Ground-truth perception
//! answers with this; "cannot judge" is left for text outside the grammar, and then says which words it
//! understood and which not.
//!
//! - [`lexer`]: words, contractions and punctuation (`isn't` reads as `is not`).
//! - [`vocab`]: the nouns of one world (types, instances, assets, locations, the robot, liquids).
//! - [`grammar`]: the claim grammar and its reading ([`Claim`]).
//! - [`evaluate`]: the truth of a claim in a world, with the facts it rests on.

pub mod evaluate;
pub mod grammar;
pub mod lexer;
pub mod vocab;

pub use evaluate::{Facts, Verdict};
pub use grammar::{Atom, Claim, Kind, Objects, Pred, Quant, Rel, Subject, Target};
pub use vocab::{Place, Vocabulary};

use super::world::World;
use std::cell::RefCell;

/// Reads `text` as a claim about `world` (with the scene's `places`); the error is the "cannot judge"
/// reason, naming what was understood.
pub fn understand(text: &str, world: &World, places: &[Place]) -> Result<Claim, String> {
    let voc = Vocabulary::new(world, places);
    let words = grammar::normalise(&lexer::words(text));
    grammar::parse(&words, &voc).ok_or_else(|| explain(text, &words, &voc))
}

/// A claim checked against a world.
#[derive(Debug, Clone, PartialEq)]
pub struct Judged {
    /// The verdict and its evidence.
    pub verdict: Verdict,
    /// Objects whose liquid or emptiness the judgement looked at.
    pub examined: Vec<usize>,
}

/// Checks `claim` in `world`; `focus` is the object "the cup" means first, `believed_full` objects
/// the perception sees as holding liquid whatever they hold. The error says why an understood claim does
/// not apply.
pub fn judge(
    claim: &Claim,
    world: &World,
    focus: Option<usize>,
    places: &[Place],
    believed_full: &[usize],
) -> Result<Judged, String> {
    let facts = Facts {
        world,
        focus,
        places,
        believed_full,
        examined: RefCell::new(Vec::new()),
    };
    let verdict = evaluate::evaluate(claim, &facts)?;
    let mut examined = facts.examined.into_inner();
    examined.sort_unstable();
    examined.dedup();
    Ok(Judged { verdict, examined })
}

/// Roles of the words the grammar knows, for saying what part of an unreadable claim was understood.
const ROLES: [(&str, &[&str]); 10] = [
    (
        "negation",
        &[
            "not", "no", "none", "nothing", "without", "never", "neither",
        ],
    ),
    (
        "quantifier",
        &[
            "a",
            "an",
            "any",
            "some",
            "all",
            "every",
            "each",
            "both",
            "one",
            "two",
            "three",
            "four",
            "five",
            "least",
            "most",
            "exactly",
            "only",
            "single",
            "anything",
            "something",
            "everything",
        ],
    ),
    (
        "liquid",
        &[
            "empty", "emptied", "full", "filled", "contains", "contain", "drained",
        ],
    ),
    (
        "cleanliness",
        &[
            "clean", "cleaned", "dirty", "stained", "wiped", "spotless", "clear", "cleared",
        ],
    ),
    ("open or closed", &["open", "opened", "closed", "shut"]),
    (
        "holding",
        &[
            "held", "holding", "holds", "hold", "grasped", "gripped", "carrying", "carried", "has",
            "have",
        ],
    ),
    (
        "relation",
        &[
            "on", "in", "inside", "into", "under", "below", "beneath", "next", "near", "beside",
            "at", "out", "off", "outside", "thrown", "away", "removed", "taken", "front",
        ],
    ),
    ("one of two claims", &["either", "or"]),
    ("both claims", &["and"]),
    (
        "verb",
        &[
            "is", "are", "was", "were", "be", "been", "being", "does", "do", "did", "there",
            "remains", "remain", "the", "of", "it", "its", "by", "with", "'s",
        ],
    ),
];

fn explain(text: &str, words: &[String], voc: &Vocabulary) -> String {
    let mut understood: Vec<String> = Vec::new();
    let mut unknown: Vec<String> = Vec::new();
    let mut i = 0;
    while i < words.len() {
        if let Some((noun, len, _)) = voc.noun_at(words, i) {
            let what = match noun {
                vocab::Noun::Type(t) => format!("an object of type {t}"),
                vocab::Noun::Instance(n) => format!("the object {n}"),
                vocab::Noun::Thing => "any object".into(),
                vocab::Noun::Asset(a) => format!("the asset {a}"),
                vocab::Noun::Location(l) => format!("the location {l}"),
                vocab::Noun::Robot => "the robot".into(),
                vocab::Noun::Hand => "the robot's hand".into(),
                vocab::Noun::Substance(_) => "liquid".into(),
                vocab::Noun::Dirt => "dirt".into(),
            };
            understood.push(format!("\"{}\" ({what})", words[i..i + len].join(" ")));
            i += len;
            continue;
        }
        let w = words[i].as_str();
        match ROLES.iter().find(|(_, ws)| ws.contains(&w)) {
            Some(("verb", _)) => {}
            Some((role, _)) => understood.push(format!("\"{w}\" ({role})")),
            None => unknown.push(format!("\"{w}\"")),
        }
        i += 1;
    }
    let known = if understood.is_empty() {
        "nothing".to_string()
    } else {
        understood.join(", ")
    };
    let rest = if unknown.is_empty() {
        "every word is known, but not in an order the grammar reads".to_string()
    } else {
        format!(
            "not understood: {} (this scene has: {})",
            unknown.join(", "),
            voc.names.join(", ")
        )
    };
    format!(
        "cannot judge \"{}\": it is outside the claims the ground-truth perception reads. Understood: {known}; {rest}",
        text.trim()
    )
}
