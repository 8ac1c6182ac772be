//! MDSL, the Mistreevous tree language: parser and canonical printer (being written).

use super::ParseError;
use crate::tree::Tree;

/// Parses an MDSL definition into a tree.
pub fn parse(_text: &str) -> Result<Tree, ParseError> {
    Err(ParseError::new(1, 1, "MDSL parser not written yet"))
}

/// Prints a tree in the canonical MDSL layout.
pub fn print(_tree: &Tree) -> String {
    String::new()
}
