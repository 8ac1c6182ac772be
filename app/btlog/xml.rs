//! The tree of a log: BT.CPP's `WriteTreeToXML(tree, true, ...)` output, one `<BehaviorTree>` per subtree
//! *instance* (with its `_fullpath`), every node with its `_uid`, read into [`LogNode`]s with BT.CPP's paths.

use super::LogNode;
use std::collections::HashMap;

/// Why the tree XML of a log cannot be used: the byte offset in the XML text and what is wrong.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct XmlError {
    /// Byte offset in the XML text.
    pub offset: usize,
    /// What is wrong.
    pub message: String,
}

fn err(offset: usize, message: impl Into<String>) -> XmlError {
    XmlError {
        offset,
        message: message.into(),
    }
}

/// Byte offset of a 1-based row and column (columns count characters) in `text`.
fn offset_of(text: &str, row: u32, col: u32) -> usize {
    let mut off = 0;
    for (i, line) in text.split_inclusive('\n').enumerate() {
        if i + 1 == row as usize {
            return off
                + line
                    .char_indices()
                    .nth(col.saturating_sub(1) as usize)
                    .map_or(line.len(), |(b, _)| b);
        }
        off += line.len();
    }
    text.len()
}

/// Reads the nodes of a log's tree XML: every element inside a `<BehaviorTree>` must carry a `_uid` (a
/// 16-bit number, unique in the file). Paths follow BT.CPP's `TreeNode::fullPath()`: the enclosing
/// `<BehaviorTree>`'s `_fullpath` and `/` (nothing for the main tree's empty path), then the `name`, then
/// `::uid` when the name is the element's type; a `SubTree` element's path is its own `_fullpath`.
pub fn nodes_from_xml(xml: &str) -> Result<Vec<LogNode>, XmlError> {
    let opts = roxmltree::ParsingOptions {
        allow_dtd: false,
        ..Default::default()
    };
    let doc = roxmltree::Document::parse_with_options(xml, opts).map_err(|e| {
        let p = e.pos();
        err(
            offset_of(xml, p.row, p.col),
            format!("not well-formed XML: {e}"),
        )
    })?;
    let root = doc.root_element();
    if root.tag_name().name() != "root" {
        return Err(err(
            root.range().start,
            format!(
                "the document element is <{}>, not BT.CPP's <root>",
                root.tag_name().name()
            ),
        ));
    }
    let mut nodes: Vec<LogNode> = Vec::new();
    let mut seen: HashMap<u16, usize> = HashMap::new();
    // The uid of each node element, and of each SubTree node by the path of the instance it opens.
    let mut uid_of: HashMap<roxmltree::NodeId, u16> = HashMap::new();
    let mut subtree_node: HashMap<String, u16> = HashMap::new();
    let mut trees = 0;
    for bt in root
        .children()
        .filter(|c| c.is_element() && c.tag_name().name() == "BehaviorTree")
    {
        trees += 1;
        let subtree = bt.attribute("_fullpath").unwrap_or("").to_string();
        let prefix = if subtree.is_empty() {
            String::new()
        } else {
            format!("{subtree}/")
        };
        let top_parent = subtree_node.get(&subtree).copied();
        for e in bt.descendants().filter(|d| d.is_element()).skip(1) {
            let at = e.range().start;
            let kind = e.tag_name().name().to_string();
            let uid_text = e.attribute("_uid").ok_or_else(|| {
                err(
                    at,
                    format!("the node <{kind}> has no _uid attribute (a log's XML has one on every node)"),
                )
            })?;
            let uid: u16 = uid_text.trim().parse().map_err(|_| {
                err(
                    at,
                    format!(
                        "the node <{kind}> has _uid=\"{uid_text}\", not a number from 0 to 65535"
                    ),
                )
            })?;
            if let Some(&first) = seen.get(&uid) {
                return Err(err(
                    at,
                    format!(
                        "the node <{kind}> has _uid {uid}, which <{}> (path '{}') already has",
                        nodes[first].kind, nodes[first].path
                    ),
                ));
            }
            let parent = match e.parent_element() {
                Some(p) if p == bt => top_parent,
                Some(p) => uid_of.get(&p.id()).copied(),
                None => None,
            };
            let is_subtree = kind == "SubTree";
            let name = match e.attribute("name") {
                Some(n) => n.to_string(),
                None if is_subtree => e.attribute("ID").unwrap_or(&kind).to_string(),
                None => kind.clone(),
            };
            let path = match e.attribute("_fullpath") {
                Some(p) if is_subtree => p.to_string(),
                _ if name == kind => format!("{prefix}{name}::{uid}"),
                _ => format!("{prefix}{name}"),
            };
            if is_subtree {
                subtree_node.insert(path.clone(), uid);
            }
            uid_of.insert(e.id(), uid);
            seen.insert(uid, nodes.len());
            nodes.push(LogNode {
                uid,
                path,
                kind,
                name,
                parent,
                subtree: subtree.clone(),
            });
        }
    }
    if trees == 0 {
        return Err(err(root.range().start, "the XML holds no <BehaviorTree>"));
    }
    Ok(nodes)
}
