//! Reading tree files for the subcommands, through the one tree reader ([`crate::format::read_tree`]).

use crate::format::Format;
use crate::tree::Tree;
use std::path::Path;

/// A tree read from a file, with the format it was read as.
pub struct Loaded {
    /// The parsed tree.
    pub tree: Tree,
    /// The format it was read as.
    pub format: Format,
}

/// Reads and parses a tree file; the error is a printable `file:line:col: message`.
pub fn tree_file(path: &Path) -> Result<Loaded, String> {
    let f = crate::format::read_tree_file(path)?;
    Ok(Loaded {
        tree: f.tree,
        format: f.format,
    })
}
