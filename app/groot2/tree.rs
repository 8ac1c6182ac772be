//! The tree a publisher serves: reading its XML (`_uid` on every node, `_fullpath` on every `<BehaviorTree>`
//! instance and `<SubTree>`) into a uid -> node table, turning it back into XML the project's BT.CPP import
//! reads, and (for the server) annotating the project's own export the way BT.CPP's `WriteTreeToXML` does.

use roxmltree::{Document, Node as XNode, ParsingOptions};
use std::collections::{BTreeMap, HashMap};
use std::fmt::Write as _;

/// One node of a served tree.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeInfo {
    /// The node's uid.
    pub uid: u16,
    /// The element name: the registration ID (`Sequence`, `PickUp`, `SubTree`, ...).
    pub tag: String,
    /// The instance name (`name` attribute), or the tag when there is none.
    pub name: String,
    /// The names from the main tree's root down to this node, joined by `/` (`main/try0/group0`); through a
    /// subtree, the `<SubTree>`'s own name stands for it. A name that is just the registration ID gets
    /// `::uid`, as in BT.CPP's paths, so every path is unique.
    pub path: String,
    /// BT.CPP's `TreeNode::fullPath()`: the subtree instance's path, `/`, the instance name, and `::uid` when
    /// the name is just the registration ID (for a `<SubTree>`, its `_fullpath`).
    pub full_path: String,
    /// The parent node's uid (a subtree's root has the `<SubTree>` node as parent).
    pub parent: Option<u16>,
    /// The children's uids in order.
    pub children: Vec<u16>,
}

/// A served tree read from FULLTREE.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServedTree {
    /// The XML as served.
    pub xml: String,
    /// Every node by uid.
    pub nodes: BTreeMap<u16, NodeInfo>,
    /// The uid of the main tree's root node.
    pub root: Option<u16>,
    /// The names the publisher knows blackboards by: the main tree's ID, then each subtree instance's path.
    pub blackboards: Vec<String>,
}

impl ServedTree {
    /// The uid -> path map.
    pub fn paths(&self) -> BTreeMap<u16, String> {
        self.nodes
            .iter()
            .map(|(&u, n)| (u, n.path.clone()))
            .collect()
    }

    /// The path of `uid`, or `#uid` when the tree has no such node.
    pub fn path_of(&self, uid: u16) -> String {
        self.nodes
            .get(&uid)
            .map(|n| n.path.clone())
            .unwrap_or_else(|| format!("#{uid}"))
    }
}

fn parse_doc(xml: &str) -> Result<Document<'_>, String> {
    Document::parse_with_options(
        xml,
        ParsingOptions {
            allow_dtd: false,
            ..Default::default()
        },
    )
    .map_err(|e| format!("the tree XML does not parse: {e}"))
}

fn elements<'a, 'i>(n: XNode<'a, 'i>) -> impl DoubleEndedIterator<Item = XNode<'a, 'i>> {
    n.children().filter(|c| c.is_element())
}

fn uid_of(el: XNode<'_, '_>) -> Result<Option<u16>, String> {
    match el.attribute("_uid") {
        None => Ok(None),
        Some(v) => v.trim().parse::<u16>().map(Some).map_err(|_| {
            format!(
                "<{}> has _uid=\"{v}\", not a 16-bit number",
                el.tag_name().name()
            )
        }),
    }
}

/// Reads a FULLTREE XML: every node's uid, name, path, parent and children. Errors: XML that does not parse,
/// no `<root>`, a `_uid` that is not a 16-bit number, or two nodes with the same uid.
pub fn parse_served_tree(xml: &str) -> Result<ServedTree, String> {
    let doc = parse_doc(xml)?;
    let root = doc.root_element();
    if root.tag_name().name() != "root" {
        return Err(format!(
            "the tree XML's top element is <{}>, expected <root>",
            root.tag_name().name()
        ));
    }
    let trees: Vec<XNode<'_, '_>> = elements(root)
        .filter(|e| e.tag_name().name() == "BehaviorTree")
        .collect();
    // Which <BehaviorTree> element is the instance at each path.
    let mut by_path: HashMap<String, XNode<'_, '_>> = HashMap::new();
    for t in &trees {
        let p = t.attribute("_fullpath").unwrap_or("").to_string();
        by_path.entry(p).or_insert(*t);
    }
    let mut nodes: BTreeMap<u16, NodeInfo> = BTreeMap::new();
    let mut blackboards = Vec::new();
    let mut main_root = None;
    for (i, t) in trees.iter().enumerate() {
        let fullpath = t.attribute("_fullpath").unwrap_or("");
        let bb = if fullpath.is_empty() {
            t.attribute("ID").unwrap_or("").to_string()
        } else {
            fullpath.to_string()
        };
        if !bb.is_empty() && !blackboards.contains(&bb) {
            blackboards.push(bb);
        }
        let prefix = if fullpath.is_empty() {
            String::new()
        } else {
            format!("{fullpath}/")
        };
        // Depth-first over the elements of this instance, without recursion.
        let mut stack: Vec<(XNode<'_, '_>, Option<u16>)> =
            elements(*t).rev().map(|e| (e, None)).collect();
        while let Some((el, parent)) = stack.pop() {
            let uid = uid_of(el)?;
            let next_parent = match uid {
                Some(uid) => {
                    let tag = el.tag_name().name().to_string();
                    let name = el.attribute("name").unwrap_or(&tag).to_string();
                    let full_path = if tag == "SubTree" {
                        match el.attribute("_fullpath") {
                            Some(p) => p.to_string(),
                            None => format!(
                                "{prefix}{}::{uid}",
                                el.attribute("ID").unwrap_or("SubTree")
                            ),
                        }
                    } else if name == tag {
                        format!("{prefix}{name}::{uid}")
                    } else {
                        format!("{prefix}{name}")
                    };
                    // Its own part of the path: the name, or for a <SubTree> its path inside the enclosing one.
                    let segment = if tag == "SubTree" {
                        full_path
                            .strip_prefix(prefix.as_str())
                            .filter(|s| !s.is_empty())
                            .unwrap_or(&full_path)
                            .to_string()
                    } else if name == tag {
                        format!("{name}::{uid}")
                    } else {
                        name.clone()
                    };
                    if nodes.contains_key(&uid) {
                        return Err(format!("two nodes have _uid=\"{uid}\""));
                    }
                    nodes.insert(
                        uid,
                        NodeInfo {
                            uid,
                            tag,
                            name,
                            path: segment,
                            full_path,
                            parent,
                            children: Vec::new(),
                        },
                    );
                    if let Some(p) = parent {
                        if let Some(pn) = nodes.get_mut(&p) {
                            pn.children.push(uid);
                        }
                    } else if i == 0 || fullpath.is_empty() {
                        main_root.get_or_insert(uid);
                    }
                    Some(uid)
                }
                None => parent,
            };
            stack.extend(elements(el).rev().map(|e| (e, next_parent)));
        }
    }
    // Link each <SubTree> node to the root of the instance it expands to.
    let subtree_links: Vec<(u16, u16)> = nodes
        .values()
        .filter(|n| n.tag == "SubTree")
        .filter_map(|n| {
            let inst = by_path.get(n.path.as_str())?;
            let first = elements(*inst).next()?;
            let child = uid_of(first).ok().flatten()?;
            Some((n.uid, child))
        })
        .collect();
    for (sub, child) in subtree_links {
        if sub == child {
            continue;
        }
        if let Some(c) = nodes.get_mut(&child) {
            if c.parent.is_some() {
                continue;
            }
            c.parent = Some(sub);
        }
        if let Some(s) = nodes.get_mut(&sub) {
            s.children.push(child);
        }
    }
    // Paths from the top down (`path` holds each node's own segment until here). Nodes on a cycle that a
    // malformed document's <SubTree> links make keep their BT.CPP path.
    let tops: Vec<u16> = nodes
        .values()
        .filter(|n| n.parent.is_none())
        .map(|n| n.uid)
        .collect();
    let mut done = std::collections::HashSet::new();
    let mut stack: Vec<(u16, String)> =
        tops.into_iter().rev().map(|u| (u, String::new())).collect();
    while let Some((uid, above)) = stack.pop() {
        if !done.insert(uid) {
            continue;
        }
        let Some(n) = nodes.get_mut(&uid) else {
            continue;
        };
        if !above.is_empty() {
            n.path = format!("{above}/{}", n.path);
        }
        let here = n.path.clone();
        for &c in n.children.iter().rev() {
            stack.push((c, here.clone()));
        }
    }
    for n in nodes.values_mut() {
        if !done.contains(&n.uid) {
            n.path = n.full_path.clone();
        }
    }
    Ok(ServedTree {
        xml: xml.to_string(),
        nodes,
        root: main_root,
        blackboards,
    })
}

fn escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\n' => o.push_str("&#10;"),
            '\t' => o.push_str("&#9;"),
            '\r' => o.push_str("&#13;"),
            c => o.push(c),
        }
    }
    o
}

/// Writes `el` and its descendants (elements and non-blank text), leaving out attributes `drop` says so.
fn write_element(out: &mut String, el: XNode<'_, '_>, depth: usize, drop: &dyn Fn(&str) -> bool) {
    let indent = "  ".repeat(depth);
    let tag = el.tag_name().name();
    let _ = write!(out, "{indent}<{tag}");
    for a in el.attributes() {
        if !drop(a.name()) {
            let _ = write!(out, " {}=\"{}\"", a.name(), escape(a.value()));
        }
    }
    let kids: Vec<XNode<'_, '_>> = el
        .children()
        .filter(|c| c.is_element() || (c.is_text() && !c.text().unwrap_or("").trim().is_empty()))
        .collect();
    if kids.is_empty() {
        out.push_str("/>\n");
        return;
    }
    if kids.iter().all(|k| k.is_text()) {
        let text: String = kids.iter().filter_map(|k| k.text()).collect();
        let _ = writeln!(out, ">{}</{tag}>", escape(&text));
        return;
    }
    out.push_str(">\n");
    for k in kids {
        if k.is_element() {
            write_element(out, k, depth + 1, drop);
        }
    }
    let _ = writeln!(out, "{indent}</{tag}>");
}

/// BT.CPP's built-in control and decorator IDs, declared in a served `<TreeNodesModel>` but not custom.
fn is_builtin_model(tag: &str) -> bool {
    matches!(tag, "Control" | "Decorator" | "SubTree")
}

/// Turns a served XML into what the project's BT.CPP import reads: no `_uid` / `_fullpath` attributes, one
/// `<BehaviorTree>` per ID (the publisher writes one per instance), `main_tree_to_execute` naming the main
/// tree, and only the custom actions and conditions in `<TreeNodesModel>` (the built-ins it lists are not
/// custom nodes).
pub fn importable_xml(xml: &str) -> Result<String, String> {
    let doc = parse_doc(xml)?;
    let root = doc.root_element();
    let mut out = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let main = elements(root)
        .filter(|e| e.tag_name().name() == "BehaviorTree")
        .find(|e| e.attribute("_fullpath").unwrap_or("").is_empty())
        .or_else(|| elements(root).find(|e| e.tag_name().name() == "BehaviorTree"))
        .and_then(|e| e.attribute("ID"))
        .unwrap_or("");
    let _ = writeln!(
        out,
        "<root BTCPP_format=\"4\" main_tree_to_execute=\"{}\">",
        escape(main)
    );
    let mut seen = std::collections::HashSet::new();
    let drop = |a: &str| a == "_uid" || a == "_fullpath";
    for e in elements(root) {
        match e.tag_name().name() {
            "BehaviorTree" if seen.insert(e.attribute("ID").unwrap_or("").to_string()) => {
                write_element(&mut out, e, 1, &drop);
            }
            "TreeNodesModel" => {
                let custom: Vec<XNode<'_, '_>> = elements(e)
                    .filter(|m| !is_builtin_model(m.tag_name().name()))
                    .filter(|m| {
                        !matches!(
                            m.attribute("ID"),
                            Some("AlwaysFailure" | "AlwaysSuccess" | "Sleep" | "SetBlackboard")
                                | Some("Script" | "ScriptCondition" | "UnsetBlackboard")
                                | Some("WasEntryUpdated" | "WaitValueUpdate")
                        )
                    })
                    .collect();
                if !custom.is_empty() {
                    out.push_str("  <TreeNodesModel>\n");
                    for m in custom {
                        write_element(&mut out, m, 2, &drop);
                    }
                    out.push_str("  </TreeNodesModel>\n");
                }
            }
            _ => {}
        }
    }
    out.push_str("</root>\n");
    Ok(out)
}

/// One node of an annotated tree, in uid order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AnnotatedNode {
    /// Its uid (1, 2, ... in BT.CPP's creation order).
    pub uid: u16,
    /// The element name.
    pub tag: String,
    /// The position of its parent in the list (`None` for the main tree's root node).
    pub parent: Option<usize>,
}

/// A tree annotated as BT.CPP serves it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Annotated {
    /// The XML with `_uid` and `_fullpath`, one `<BehaviorTree>` per subtree instance.
    pub xml: String,
    /// Every node, in uid order (index = uid - 1).
    pub nodes: Vec<AnnotatedNode>,
}

/// Annotates a BT.CPP v4 document (the project's export) as BT.CPP's publisher serves one: each
/// `<SubTree>` is expanded into its own `<BehaviorTree ID=".." _fullpath="..">` instance, every node but a
/// `<SubTree>` has a `name` (its tag when it had none, as BT.CPP writes it), and every node gets a `_uid`
/// in BT.CPP's creation order (depth-first, a subtree's nodes right after its `<SubTree>`
/// node). Errors: XML that does not parse, no main tree, a `<SubTree>` naming no tree, a subtree that
/// contains itself, or more than 65,535 nodes.
pub fn annotate(xml: &str) -> Result<Annotated, String> {
    let doc = parse_doc(xml)?;
    let root = doc.root_element();
    let trees: Vec<XNode<'_, '_>> = elements(root)
        .filter(|e| e.tag_name().name() == "BehaviorTree")
        .collect();
    let by_id: HashMap<&str, XNode<'_, '_>> = trees
        .iter()
        .filter_map(|t| Some((t.attribute("ID")?, *t)))
        .collect();
    let main = match root.attribute("main_tree_to_execute") {
        Some(m) => by_id
            .get(m)
            .copied()
            .ok_or_else(|| format!("main_tree_to_execute names '{m}', which is not there"))?,
        None => *trees.first().ok_or("the document has no <BehaviorTree>")?,
    };
    // A depth-first walk across subtree instances: open an element (parent index, instance, depth) or
    // close one (instance, tag, depth). Instance 0 is the main tree; each <SubTree> starts the next one.
    enum Step<'a, 'i> {
        Open(XNode<'a, 'i>, Option<usize>, usize, usize),
        Close(usize, String, usize),
    }
    let mut nodes: Vec<AnnotatedNode> = Vec::new();
    // Per instance: the XML of its body, its tree ID and path, and the IDs of the trees enclosing it.
    let mut texts: Vec<String> = vec![String::new()];
    let mut inst_meta: Vec<(String, String)> = vec![(
        main.attribute("ID").unwrap_or("").to_string(),
        String::new(),
    )];
    let mut chains: Vec<Vec<String>> = vec![vec![inst_meta[0].0.clone()]];
    let mut stack: Vec<Step<'_, '_>> = elements(main)
        .collect::<Vec<_>>()
        .into_iter()
        .rev()
        .map(|e| Step::Open(e, None, 0, 2))
        .collect();
    while let Some(step) = stack.pop() {
        match step {
            Step::Close(inst, tag, depth) => {
                let _ = writeln!(texts[inst], "{}</{tag}>", "  ".repeat(depth));
            }
            Step::Open(el, parent, inst, depth) => {
                let tag = el.tag_name().name().to_string();
                if nodes.len() >= u16::MAX as usize {
                    return Err("the tree has more than 65,535 nodes".into());
                }
                let uid = (nodes.len() + 1) as u16;
                let me = nodes.len();
                nodes.push(AnnotatedNode {
                    uid,
                    tag: tag.clone(),
                    parent,
                });
                let indent = "  ".repeat(depth);
                let mut line = format!("{indent}<{tag}");
                // BT.CPP writes every node's instance name, the registration ID when it has none.
                if tag != "SubTree" && el.attribute("name").is_none() {
                    let _ = write!(line, " name=\"{}\"", escape(&tag));
                }
                for a in el.attributes() {
                    if a.name() != "_uid" && a.name() != "_fullpath" {
                        let _ = write!(line, " {}=\"{}\"", a.name(), escape(a.value()));
                    }
                }
                if tag == "SubTree" {
                    let id = el
                        .attribute("ID")
                        .ok_or_else(|| "a <SubTree> without ID".to_string())?;
                    let sub = by_id
                        .get(id)
                        .copied()
                        .ok_or_else(|| format!("<SubTree ID=\"{id}\"> names no <BehaviorTree>"))?;
                    if chains[inst].iter().any(|c| c == id) {
                        return Err(format!("the subtree '{id}' contains itself"));
                    }
                    let base = &inst_meta[inst].1;
                    let own = match el.attribute("name") {
                        Some(n) => n.to_string(),
                        None => format!("{id}::{uid}"),
                    };
                    let path = if base.is_empty() {
                        own
                    } else {
                        format!("{base}/{own}")
                    };
                    let _ = writeln!(line, " _fullpath=\"{}\" _uid=\"{uid}\"/>", escape(&path));
                    texts[inst].push_str(&line);
                    let new_inst = inst_meta.len();
                    inst_meta.push((id.to_string(), path));
                    texts.push(String::new());
                    let mut chain = chains[inst].clone();
                    chain.push(id.to_string());
                    chains.push(chain);
                    for e in elements(sub).collect::<Vec<_>>().into_iter().rev() {
                        stack.push(Step::Open(e, Some(me), new_inst, 2));
                    }
                    continue;
                }
                let kids: Vec<XNode<'_, '_>> = elements(el).collect();
                if kids.is_empty() {
                    let _ = writeln!(line, " _uid=\"{uid}\"/>");
                    texts[inst].push_str(&line);
                } else {
                    let _ = writeln!(line, " _uid=\"{uid}\">");
                    texts[inst].push_str(&line);
                    stack.push(Step::Close(inst, tag, depth));
                    for k in kids.into_iter().rev() {
                        stack.push(Step::Open(k, Some(me), inst, depth + 1));
                    }
                }
            }
        }
    }
    let mut out = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = writeln!(
        out,
        "<root BTCPP_format=\"4\" main_tree_to_execute=\"{}\">",
        escape(&inst_meta[0].0)
    );
    for (i, (id, path)) in inst_meta.iter().enumerate() {
        let _ = writeln!(
            out,
            "  <BehaviorTree ID=\"{}\" _fullpath=\"{}\">",
            escape(id),
            escape(path)
        );
        out.push_str(&texts[i]);
        out.push_str("  </BehaviorTree>\n");
    }
    let drop = |_: &str| false;
    for e in elements(root).filter(|e| e.tag_name().name() == "TreeNodesModel") {
        write_element(&mut out, e, 1, &drop);
    }
    out.push_str("</root>\n");
    Ok(Annotated { xml: out, nodes })
}
