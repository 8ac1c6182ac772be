//! MDSL, the Mistreevous tree language: a parser that accepts what Mistreevous 4.3 accepts, and a printer
//! with one canonical layout.

mod lexer;
mod parser;
mod printer;

pub use lexer::{encode_string, js_number, JsNumber};
pub use parser::parse;
pub use printer::{node_head, print, print_subtree, unprintable};

/// The node keywords of MDSL (case-insensitive in definitions), for the parser, highlighters and name
/// checks; the most frequent first, as the parser searches them in order.
pub const NODE_KEYWORDS: [&str; 16] = [
    "action",
    "condition",
    "root",
    "sequence",
    "selector",
    "parallel",
    "race",
    "all",
    "lotto",
    "repeat",
    "retry",
    "flip",
    "succeed",
    "fail",
    "wait",
    "branch",
];

/// The attribute keywords of MDSL (`while`, `until`, `entry`, `exit`, `step`) and the `then` of guards.
pub const ATTRIBUTE_KEYWORDS: [&str; 6] = ["while", "until", "entry", "exit", "step", "then"];
