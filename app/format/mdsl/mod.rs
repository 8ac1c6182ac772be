//! MDSL, the Mistreevous tree language: a parser that accepts what Mistreevous 4.3 accepts, and a printer
//! with one canonical layout.

mod lexer;
mod parser;
mod printer;

pub use lexer::{encode_string, js_number, JsNumber};
pub use parser::parse;
pub use printer::{node_head, print, print_subtree, unprintable};
