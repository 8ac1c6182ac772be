//! Reading tree files for the subcommands, with errors that name the file, line and column.

use crate::format::{btcpp, json, mdsl, Format, ParseError};
use crate::tree::Tree;
use std::path::Path;

/// A tree read from a file, with the format it was read as.
pub struct Loaded {
    /// The parsed tree.
    pub tree: Tree,
    /// The format it was read as.
    pub format: Format,
}

/// Parses `text` in `format`.
pub fn parse_as(format: Format, text: &str) -> Result<Tree, ParseError> {
    match format {
        Format::Mdsl => mdsl::parse(text),
        Format::Json => json::import(text),
        Format::BtCpp => btcpp::import(text),
    }
}

/// Reads and parses a tree file; the error is a printable `file:line:col: message`.
pub fn tree_file(path: &Path) -> Result<Loaded, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    // Windows line endings: Mistreevous would not strip a comment that spans "\r\n", so files are read
    // with plain "\n" line ends (line and column numbers are unchanged).
    let text = if text.contains("\r\n") {
        text.replace("\r\n", "\n")
    } else {
        text
    };
    let name = path.file_name().and_then(|n| n.to_str());
    let format = Format::detect(name, &text);
    let tree = parse_as(format, &text).map_err(|e| format!("{}:{e}", path.display()))?;
    Ok(Loaded { tree, format })
}
