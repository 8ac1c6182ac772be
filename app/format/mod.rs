//! Tree formats: MDSL text, Mistreevous JSON definitions and BehaviorTree.CPP v4 XML.

pub mod btcpp;
pub mod json;
pub mod mdsl;

use crate::tree::{NodeId, NodeKind, Tree};
use std::collections::HashMap;
use std::fmt;

/// The deepest nesting of nodes the readers accept: a root is at depth 1, and a branch counts as deep as the
/// deepest node of the subtree it reaches (so no path through the tree, following branches, is longer).
/// Everything downstream (printers, exporters, the executor and the verifier) walks trees recursively; this
/// bound keeps them within any thread's stack, whatever the input.
pub const MAX_DEPTH: usize = 128;

/// A parse error with the 1-based line and column where it was found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParseError {
    /// 1-based line.
    pub line: u32,
    /// 1-based column, in characters.
    pub col: u32,
    /// What is wrong, in the user's terms.
    pub message: String,
}

impl ParseError {
    /// An error at a position.
    pub fn new(line: u32, col: u32, message: impl Into<String>) -> Self {
        ParseError {
            line,
            col,
            message: message.into(),
        }
    }
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: {}", self.line, self.col, self.message)
    }
}

impl std::error::Error for ParseError {}

/// Converts a byte offset in `text` to a 1-based (line, column) pair, columns counted in characters.
pub fn line_col(text: &str, offset: usize) -> (u32, u32) {
    let offset = offset.min(text.len());
    let mut line = 1u32;
    let mut col = 1u32;
    for (i, c) in text.char_indices() {
        if i >= offset {
            break;
        }
        if c == '\n' {
            line += 1;
            col = 1;
        } else {
            col += 1;
        }
    }
    (line, col)
}

/// Line and column lookups for many offsets of one text, each in time logarithmic in the number of lines
/// (plus a short scan), so that readers can give every node a position without rescanning the text.
pub(crate) struct LineIndex<'a> {
    text: &'a str,
    /// The byte offset of every line's start.
    starts: Vec<usize>,
    /// The number of characters that start before each block of [`LineIndex::BLOCK`] bytes.
    chars_before: Vec<u32>,
}

impl<'a> LineIndex<'a> {
    const BLOCK: usize = 64;

    /// Indexes `text` (one pass).
    pub(crate) fn new(text: &'a str) -> Self {
        let bytes = text.as_bytes();
        let mut starts = vec![0];
        let mut chars_before = Vec::with_capacity(bytes.len() / Self::BLOCK + 1);
        let mut chars = 0u32;
        for (i, &b) in bytes.iter().enumerate() {
            if i % Self::BLOCK == 0 {
                chars_before.push(chars);
            }
            if b & 0xC0 != 0x80 {
                chars += 1;
            }
            if b == b'\n' {
                starts.push(i + 1);
            }
        }
        if bytes.len().is_multiple_of(Self::BLOCK) {
            // The block that starts at the end of the text (where an offset may point).
            chars_before.push(chars);
        }
        LineIndex {
            text,
            starts,
            chars_before,
        }
    }

    /// The indexed text.
    pub(crate) fn text(&self) -> &'a str {
        self.text
    }

    /// The number of characters that start before byte `offset`.
    fn chars_to(&self, offset: usize) -> u32 {
        let block = offset / Self::BLOCK;
        let Some(&before) = self.chars_before.get(block) else {
            return 0;
        };
        before
            + self.text.as_bytes()[block * Self::BLOCK..offset]
                .iter()
                .filter(|&&b| b & 0xC0 != 0x80)
                .count() as u32
    }

    /// [`line_col`] of `offset`.
    pub(crate) fn line_col(&self, offset: usize) -> (u32, u32) {
        let offset = offset.min(self.text.len());
        let line = self.starts.partition_point(|&s| s <= offset) - 1;
        let col = 1 + self.chars_to(offset) - self.chars_to(self.starts[line]);
        (line as u32 + 1, col)
    }
}

/// The first node, in pre-order from the main root, whose depth counted through branches (see [`MAX_DEPTH`])
/// exceeds [`MAX_DEPTH`]: the node itself, or the branch whose subtree is too deep. Linear in the size of
/// the tree (each root's subtree is measured once); references that form a cycle count as not deeper.
pub(crate) fn too_deep(tree: &Tree) -> Option<NodeId> {
    let main = tree.main_root()?;
    let roots = tree.roots_by_name();
    let target = |id: NodeId| match &tree.node(id).kind {
        NodeKind::Branch { reference } => roots.get(reference.as_str()).copied(),
        _ => None,
    };
    // The nodes of a root's own subtree with their depths below it (the root at 1), in pre-order.
    let nodes = |root: NodeId| {
        let mut out = Vec::new();
        let mut stack = vec![(root, 1usize)];
        while let Some((n, d)) = stack.pop() {
            out.push((n, d));
            for &c in tree.children(n).iter().rev() {
                stack.push((c, d + 1));
            }
        }
        out
    };
    let refs = |root: NodeId| -> Vec<NodeId> {
        nodes(root)
            .into_iter()
            .filter_map(|(n, _)| target(n))
            .collect()
    };
    // Heights of the roots the main root reaches, by an iterative post-order over the reference graph:
    // absent is not yet visited, `None` is being measured (a reference back to it is a cycle: not deeper).
    let mut height: HashMap<NodeId, Option<usize>> = HashMap::new();
    height.insert(main, None);
    let mut stack: Vec<(NodeId, Vec<NodeId>, usize)> = vec![(main, refs(main), 0)];
    while let Some((root, next, i)) = stack.last_mut() {
        if let Some(&t) = next.get(*i) {
            *i += 1;
            if let std::collections::hash_map::Entry::Vacant(e) = height.entry(t) {
                e.insert(None);
                stack.push((t, refs(t), 0));
            }
            continue;
        }
        let root = *root;
        let h = nodes(root)
            .into_iter()
            .map(|(n, d)| d + target(n).and_then(|t| height[&t]).unwrap_or(0))
            .max()
            .unwrap_or(0);
        height.insert(root, Some(h));
        stack.pop();
    }
    if height[&main].unwrap_or(0) <= MAX_DEPTH {
        return None;
    }
    nodes(main).into_iter().find_map(|(n, d)| {
        let below = target(n).and_then(|t| height[&t]).unwrap_or(0);
        (d + below > MAX_DEPTH).then_some(n)
    })
}

/// The tree formats this program reads and writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Mistreevous MDSL text.
    Mdsl,
    /// Mistreevous JSON definition.
    Json,
    /// BehaviorTree.CPP v4 XML.
    BtCpp,
}

impl Format {
    /// The format named on a command line: `mdsl`, `json` or `btcpp` (also `xml`).
    pub fn from_name(name: &str) -> Option<Format> {
        match name.to_ascii_lowercase().as_str() {
            "mdsl" => Some(Format::Mdsl),
            "json" => Some(Format::Json),
            "btcpp" | "xml" => Some(Format::BtCpp),
            _ => None,
        }
    }

    /// Parses `text` as this format.
    pub fn parse(self, text: &str) -> Result<crate::tree::Tree, ParseError> {
        match self {
            Format::Mdsl => mdsl::parse(text),
            Format::Json => json::import(text),
            Format::BtCpp => btcpp::import(text),
        }
    }

    /// The usual file extension, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Mdsl => "mdsl",
            Format::Json => "json",
            Format::BtCpp => "xml",
        }
    }

    /// Guesses the format from a file name's extension, then from the first non-blank character of its text.
    pub fn detect(file_name: Option<&str>, text: &str) -> Format {
        if let Some(ext) = file_name.and_then(|n| n.rsplit_once('.')).map(|(_, e)| e) {
            match ext.to_ascii_lowercase().as_str() {
                "mdsl" | "bt" | "tree" => return Format::Mdsl,
                "json" => return Format::Json,
                "xml" => return Format::BtCpp,
                _ => {}
            }
        }
        let body = strip_leading_comments(text);
        match body.chars().next() {
            Some('<') => Format::BtCpp,
            Some('{') | Some('[') => Format::Json,
            _ => Format::Mdsl,
        }
    }
}

/// Skips white space and `/* */` comments at the start of a text (MDSL files often open with a comment).
fn strip_leading_comments(text: &str) -> &str {
    let mut t = text.trim_start_matches(|c: char| c.is_whitespace() || c == '\u{feff}');
    while let Some(rest) = t.strip_prefix("/*") {
        t = match rest.find("*/") {
            Some(k) => rest[k + 2..].trim_start(),
            None => "",
        };
    }
    t
}

/// A tree read from a file: its text (line ends made `\n`), the tree, and the format it was read as.
pub struct TreeFile {
    /// The file's text with `\n` line ends.
    pub text: String,
    /// The parsed tree.
    pub tree: crate::tree::Tree,
    /// The format it was read as.
    pub format: Format,
}

/// The one way trees are read (the CLI, the app, the browser): the format from the file name's
/// extension, else from the content, then that format's parser.
pub fn read_tree(
    file_name: Option<&str>,
    text: &str,
) -> Result<(crate::tree::Tree, Format), ParseError> {
    let format = Format::detect(file_name.filter(|n| !n.is_empty()), text);
    Ok((format.parse(text)?, format))
}

/// Reads and parses a tree file; the error is a printable `file:line:col: message`. Windows line ends
/// are read as `\n` (Mistreevous would not strip a comment that spans "\r\n"; line and column numbers are
/// unchanged).
#[cfg(not(target_arch = "wasm32"))]
pub fn read_tree_file(path: &std::path::Path) -> Result<TreeFile, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    let text = if text.contains("\r\n") {
        text.replace("\r\n", "\n")
    } else {
        text
    };
    let name = path.file_name().and_then(|n| n.to_str());
    let (tree, format) = read_tree(name, &text).map_err(|e| format!("{}:{e}", path.display()))?;
    Ok(TreeFile { text, tree, format })
}
