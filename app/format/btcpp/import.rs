//! BehaviorTree.CPP v4 XML import: reads the BT.CPP nodes that have an exact MDSL counterpart and refuses the
//! others with their line and column.

use super::names::{is_blackboard_pointer, is_mdsl_identifier, MAIN_TREE_ID};
use crate::format::{line_col, too_deep, LineIndex, ParseError, MAX_DEPTH};
use crate::tree::{Arg, Call, Count, Family, Node, NodeId, NodeKind, Span, Tree};
use std::collections::{HashMap, HashSet};

/// BT.CPP's pre- and post-condition attributes (scripts).
const CONDITION_ATTRS: &[&str] = &[
    "_failureIf",
    "_successIf",
    "_skipIf",
    "_while",
    "_onHalted",
    "_onFailure",
    "_onSuccess",
    "_post",
];

/// A custom node as a `<TreeNodesModel>` declares it.
struct ModelEntry {
    /// `Action`, `Condition`, `Decorator`, `Control` or `SubTree`.
    tag: String,
    /// Input ports in order: name, declared type, default value.
    ports: Vec<(String, Option<String>, Option<String>)>,
    /// Each port's position in `ports` (the first, when a name repeats).
    index: HashMap<String, usize>,
    /// The last port with a default value: every leaf gets the arguments up to it.
    last_default: Option<usize>,
}

/// Reads BehaviorTree.CPP v4 XML into a tree: the main tree (`main_tree_to_execute`, or the only one) becomes
/// the unnamed root, every other `<BehaviorTree>` a named root, in document order.
///
/// Leaf arguments follow the port order of the `<TreeNodesModel>` when it declares the leaf (typed ports
/// `double`/`int`/... read as numbers, `bool` as booleans), and the attribute order otherwise (as strings).
/// `{x}` values become `$x` property references. Nodes without an MDSL equivalent are refused.
pub fn import(text: &str) -> Result<Tree, ParseError> {
    if let Some(at) = crowded_element(text) {
        let (l, c) = line_col(text, at);
        return Err(ParseError::new(
            l,
            c,
            format!(
                "an element with more than {MAX_ATTRIBUTES} attributes (BehaviorTree.CPP nodes take a few ports)"
            ),
        ));
    }
    let doc = roxmltree::Document::parse(text).map_err(|e| {
        let p = e.pos();
        let msg = e
            .to_string()
            .replace(&format!(" at {}:{}", p.row, p.col), "");
        ParseError::new(p.row, p.col, format!("malformed XML: {msg}"))
    })?;
    let mut im = Importer {
        lines: LineIndex::new(text),
        tree: Tree::new(),
        models: HashMap::new(),
        main: String::new(),
        tree_ids: Vec::new(),
        tree_id_set: HashSet::new(),
        depth: 1,
        args_left: text.len(),
    };
    im.document(&doc)?;
    check_loops_in_all(&im.tree)?;
    if let Some(id) = too_deep(&im.tree) {
        let at = im.tree.node(id).span.unwrap_or_default();
        return Err(ParseError::new(
            at.line.max(1),
            at.col.max(1),
            format!(
                "the tree nests deeper than {MAX_DEPTH} levels through the trees this <SubTree> reaches"
            ),
        ));
    }
    Ok(im.tree)
}

/// Most attributes one element may have. The XML reader checks each attribute of an element against the
/// ones before it, so an element with k attributes costs k²/2 comparisons: one with all of a 1 MB file's
/// attributes would take minutes. BT.CPP nodes have a few ports.
const MAX_ATTRIBUTES: usize = 256;

/// Where the first start tag with more than [`MAX_ATTRIBUTES`] attributes begins (attributes counted as the
/// `=` outside quoted values), skipping comments, CDATA sections, processing instructions, declarations and
/// end tags. One pass over the text.
fn crowded_element(text: &str) -> Option<usize> {
    let b = text.as_bytes();
    let mut i = 0;
    while let Some(k) = text[i..].find('<') {
        let at = i + k;
        let rest = &text[at..];
        let past = |end: &str| rest.find(end).map(|e| at + e + end.len());
        let next = if rest.starts_with("<!--") {
            past("-->")
        } else if rest.starts_with("<![CDATA[") {
            past("]]>")
        } else if rest.starts_with("<?") {
            past("?>")
        } else if rest.starts_with("<!") || rest.starts_with("</") {
            past(">")
        } else {
            let mut quote = None;
            let mut count = 0;
            let mut end = None;
            for (j, &c) in b.iter().enumerate().skip(at + 1) {
                match quote {
                    Some(q) if c == q => quote = None,
                    Some(_) => {}
                    None => match c {
                        b'"' | b'\'' => quote = Some(c),
                        b'=' => {
                            count += 1;
                            if count > MAX_ATTRIBUTES {
                                return Some(at);
                            }
                        }
                        b'>' => {
                            end = Some(j + 1);
                            break;
                        }
                        _ => {}
                    },
                }
            }
            end
        };
        i = next?;
    }
    None
}

/// Refuses a `Repeat` / `RetryUntilSuccessful` below a `ParallelAll` (also through SubTrees): BT.CPP loops
/// within one tick, an MDSL loop makes one iteration per step, so the other children of the `all` would be
/// called in a different order. The export refuses the same trees.
///
/// Linear in the tree: which roots reach a loop (through their SubTrees) is worked out once, then which node
/// has a loop below it, so an `all` never walks the subtrees below it again.
fn check_loops_in_all(tree: &Tree) -> Result<(), ParseError> {
    let order = tree.all_preorder();
    if !order
        .iter()
        .any(|&id| matches!(tree.node(id).kind, NodeKind::All))
    {
        return Ok(());
    }
    let loop_tag = |id: NodeId| match &tree.node(id).kind {
        NodeKind::Repeat { iterations: c } if *c != Count::Exactly(0) => Some("Repeat"),
        NodeKind::Retry { attempts: c } if *c != Count::Exactly(0) => Some("RetryUntilSuccessful"),
        _ => None,
    };
    let roots = tree.roots_by_name();
    let target = |id: NodeId| match &tree.node(id).kind {
        NodeKind::Branch { reference } => roots.get(reference.as_str()).copied(),
        _ => None,
    };
    // The first loop of each root's own subtree (not through SubTrees).
    let mut reach: HashMap<NodeId, NodeId> = HashMap::new();
    // The roots whose subtrees branch to each root.
    let mut callers: HashMap<NodeId, Vec<NodeId>> = HashMap::new();
    for &r in tree.roots() {
        for id in tree.preorder(r) {
            if loop_tag(id).is_some() {
                reach.entry(r).or_insert(id);
            }
            if let Some(t) = target(id) {
                callers.entry(t).or_default().push(r);
            }
        }
    }
    // A root reaches a loop when its own subtree has one or it branches to a root that reaches one.
    let mut queue: Vec<NodeId> = reach.keys().copied().collect();
    while let Some(t) = queue.pop() {
        let found = reach[&t];
        for &c in callers.get(&t).map(Vec::as_slice).unwrap_or(&[]) {
            if let std::collections::hash_map::Entry::Vacant(e) = reach.entry(c) {
                e.insert(found);
                queue.push(c);
            }
        }
    }
    // The first loop below each node (itself included), in pre-order, through SubTrees.
    let mut below: Vec<Option<NodeId>> = vec![None; tree.id_bound()];
    for &id in order.iter().rev() {
        below[id.0 as usize] = if loop_tag(id).is_some() {
            Some(id)
        } else if let Some(t) = target(id) {
            reach.get(&t).copied()
        } else {
            tree.children(id).iter().find_map(|c| below[c.0 as usize])
        };
    }
    for &all in &order {
        if !matches!(tree.node(all).kind, NodeKind::All) {
            continue;
        }
        let Some(l) = tree.children(all).iter().find_map(|c| below[c.0 as usize]) else {
            continue;
        };
        let tag = loop_tag(l).expect("a loop");
        let at = tree.node(l).span.unwrap_or_default();
        let a = tree.node(all).span.unwrap_or_default();
        return Err(ParseError::new(
            at.line.max(1),
            at.col.max(1),
            format!(
                "<{tag}> inside the <ParallelAll> at line {}, col {} has no MDSL equivalent: BT.CPP makes all \
                 its iterations within one tick where MDSL makes one per step, so the other children of the \
                 ParallelAll would be called in a different order",
                a.line, a.col
            ),
        ));
    }
    Ok(())
}

type XNode<'a, 'i> = roxmltree::Node<'a, 'i>;

struct Importer<'t> {
    /// Line and column lookups in the text.
    lines: LineIndex<'t>,
    tree: Tree,
    models: HashMap<String, ModelEntry>,
    main: String,
    tree_ids: Vec<String>,
    /// The same IDs, for lookups.
    tree_id_set: HashSet<String>,
    /// The depth of the node being read (its `<BehaviorTree>` is at 1).
    depth: usize,
    /// How many more leaf arguments the document may give: model defaults fill in arguments the text does not
    /// spell out, and without a bound a few ports with defaults on many leaves would make a tree far larger
    /// than its text. No document that writes its arguments out comes near this (one per byte).
    args_left: usize,
}

fn elements<'a, 'i>(n: XNode<'a, 'i>) -> impl Iterator<Item = XNode<'a, 'i>> {
    n.children().filter(|c| c.is_element())
}

impl<'t> Importer<'t> {
    fn pos(&self, offset: usize) -> (u32, u32) {
        self.lines.line_col(offset)
    }

    fn err(&self, n: XNode<'_, '_>, msg: impl Into<String>) -> ParseError {
        let (l, c) = self.pos(n.range().start);
        ParseError::new(l, c, msg)
    }

    fn err_attr(&self, n: XNode<'_, '_>, attr: &str, msg: impl Into<String>) -> ParseError {
        let start = n
            .attributes()
            .find(|a| a.name() == attr)
            .map(|a| a.range().start)
            .unwrap_or(n.range().start);
        let (l, c) = self.pos(start);
        ParseError::new(l, c, msg)
    }

    fn span(&self, n: XNode<'_, '_>) -> Span {
        let r = n.range();
        let (line, col) = self.pos(r.start);
        Span {
            line,
            col,
            start: r.start,
            end: r.end,
        }
    }

    fn document(&mut self, doc: &roxmltree::Document<'_>) -> Result<(), ParseError> {
        let root = doc.root_element();
        if root.tag_name().name() != "root" {
            return Err(self.err(
                root,
                format!(
                    "expected <root> as the document element, found <{}>",
                    root.tag_name().name()
                ),
            ));
        }
        if let Some(v) = root.attribute("BTCPP_format") {
            if v.trim() != "4" {
                return Err(self.err_attr(
                    root,
                    "BTCPP_format",
                    format!(
                        "BTCPP_format=\"{v}\" is not supported: only BehaviorTree.CPP v4 XML is read (v3 nodes behave differently)"
                    ),
                ));
            }
        }
        let mut trees = Vec::new();
        let mut model_seen = false;
        for el in elements(root) {
            match el.tag_name().name() {
                "BehaviorTree" => trees.push(el),
                "TreeNodesModel" => {
                    if model_seen {
                        return Err(self.err(el, "only one <TreeNodesModel> is allowed"));
                    }
                    model_seen = true;
                    self.model(el)?;
                }
                "include" => {
                    return Err(self.err(
                        el,
                        "<include> is not supported: import the included file's trees into one document",
                    ))
                }
                other => {
                    return Err(self.err(el, format!("unexpected element <{other}> inside <root>")))
                }
            }
        }
        if trees.is_empty() {
            return Err(self.err(root, "no <BehaviorTree> element found"));
        }
        // Tree IDs and the main tree.
        for t in &trees {
            let id = match t.attribute("ID") {
                Some(id) => id.to_string(),
                None if trees.len() == 1 => MAIN_TREE_ID.to_string(),
                None => {
                    return Err(self.err(
                        *t,
                        "<BehaviorTree> needs an ID attribute when there are several trees",
                    ))
                }
            };
            if !self.tree_id_set.insert(id.clone()) {
                return Err(self.err_attr(
                    *t,
                    "ID",
                    format!("two <BehaviorTree> elements have the ID '{id}'"),
                ));
            }
            self.tree_ids.push(id);
        }
        self.main = match root.attribute("main_tree_to_execute") {
            Some(m) => {
                if !self.tree_id_set.contains(m) {
                    return Err(self.err_attr(
                        root,
                        "main_tree_to_execute",
                        format!("main_tree_to_execute names '{m}', but no <BehaviorTree> has that ID"),
                    ));
                }
                m.to_string()
            }
            None if trees.len() == 1 => self.tree_ids[0].clone(),
            None => {
                return Err(self.err(
                    root,
                    "several <BehaviorTree> elements but no main_tree_to_execute attribute to say which is the main tree",
                ))
            }
        };
        for (i, t) in trees.iter().enumerate() {
            let id = self.tree_ids[i].clone();
            let name = if id == self.main {
                None
            } else {
                if !is_mdsl_identifier(&id) {
                    return Err(self.err_attr(
                        *t,
                        "ID",
                        format!("the tree ID '{id}' cannot be an MDSL root name (use letters, digits and '_', no spaces or brackets)"),
                    ));
                }
                Some(id)
            };
            let mut node = Node::new(NodeKind::Root { name });
            node.span = Some(self.span(*t));
            let r = self.tree.alloc(node);
            let kids: Vec<XNode<'_, '_>> = elements(*t).collect();
            match kids.as_slice() {
                [c] => {
                    let c = self.node(*c)?;
                    self.tree.attach(r, c);
                }
                _ => {
                    return Err(self.err(
                        *t,
                        format!(
                            "<BehaviorTree ID=\"{}\"> must contain exactly one node, found {}",
                            self.tree_ids[i],
                            kids.len()
                        ),
                    ))
                }
            }
            self.tree.add_root(r);
        }
        Ok(())
    }

    fn model(&mut self, el: XNode<'_, '_>) -> Result<(), ParseError> {
        for m in elements(el) {
            let tag = m.tag_name().name().to_string();
            let Some(id) = m.attribute("ID") else {
                return Err(self.err(m, format!("<{tag}> in <TreeNodesModel> needs an ID")));
            };
            let mut ports = Vec::new();
            for p in elements(m) {
                match p.tag_name().name() {
                    "input_port" => {
                        let Some(name) = p.attribute("name") else {
                            return Err(self.err(p, "<input_port> needs a name"));
                        };
                        ports.push((
                            name.to_string(),
                            p.attribute("type").map(str::to_string),
                            p.attribute("default").map(str::to_string),
                        ));
                    }
                    dir @ ("output_port" | "inout_port")
                        if tag == "Action" || tag == "Condition" =>
                    {
                        return Err(self.err(
                            p,
                            format!(
                                "<{dir}> of '{id}' has no MDSL equivalent: Mistreevous arguments are inputs only"
                            ),
                        ));
                    }
                    _ => {}
                }
            }
            let mut index = HashMap::new();
            for (i, (p, _, _)) in ports.iter().enumerate() {
                index.entry(p.clone()).or_insert(i);
            }
            let last_default = ports.iter().rposition(|(_, _, d)| d.is_some());
            self.models.insert(
                id.to_string(),
                ModelEntry {
                    tag,
                    ports,
                    index,
                    last_default,
                },
            );
        }
        Ok(())
    }

    fn check_attributes(&self, el: XNode<'_, '_>) -> Result<(), ParseError> {
        for a in el.attributes() {
            if CONDITION_ATTRS.contains(&a.name()) {
                let (l, c) = self.pos(a.range().start);
                return Err(ParseError::new(
                    l,
                    c,
                    format!(
                        "<{}>: the {} attribute has no MDSL equivalent (BT.CPP pre/post conditions are blackboard scripts)",
                        el.tag_name().name(),
                        a.name()
                    ),
                ));
            }
        }
        Ok(())
    }

    fn children_of(&mut self, el: XNode<'_, '_>, id: NodeId, one: bool) -> Result<(), ParseError> {
        let kids: Vec<XNode<'_, '_>> = elements(el).collect();
        let tag = el.tag_name().name();
        if one && kids.len() != 1 {
            return Err(self.err(
                el,
                format!(
                    "<{tag}> is a decorator and must have exactly one child, found {}",
                    kids.len()
                ),
            ));
        }
        if kids.is_empty() {
            return Err(self.err(el, format!("<{tag}> must have at least one child")));
        }
        for k in kids {
            let c = self.node(k)?;
            self.tree.attach(id, c);
        }
        Ok(())
    }

    fn no_children(&self, el: XNode<'_, '_>) -> Result<(), ParseError> {
        match elements(el).next() {
            Some(c) => Err(self.err(
                c,
                format!(
                    "<{}> is a leaf and cannot have children",
                    el.tag_name().name()
                ),
            )),
            None => Ok(()),
        }
    }

    /// A count attribute: `-1` is forever, a non-negative integer is exact.
    fn count(&self, el: XNode<'_, '_>, attr: &str) -> Result<Count, ParseError> {
        let tag = el.tag_name().name();
        let Some(v) = el.attribute(attr) else {
            return Err(self.err(el, format!("<{tag}> needs the {attr} attribute")));
        };
        let v = v.trim();
        if is_blackboard_pointer(v) {
            return Err(self.err_attr(
                el,
                attr,
                format!("<{tag}> {attr}=\"{v}\" reads the count from the blackboard at run time; MDSL counts are fixed"),
            ));
        }
        // MDSL (and Mistreevous JSON) counts stop at 2^53, the largest integer a JavaScript number holds.
        const MAX_COUNT: i64 = 1 << 53;
        match v.parse::<i64>() {
            Ok(-1) => Ok(Count::Unbounded),
            Ok(n) if n > MAX_COUNT => Err(self.err_attr(
                el,
                attr,
                format!("<{tag}> {attr}=\"{v}\" is larger than 2^53, which no MDSL count can be"),
            )),
            Ok(n) if n >= 0 => Ok(Count::Exactly(n as u64)),
            _ => Err(self.err_attr(
                el,
                attr,
                format!("<{tag}> {attr}=\"{v}\" must be -1 (forever) or a non-negative integer"),
            )),
        }
    }

    fn node(&mut self, el: XNode<'_, '_>) -> Result<NodeId, ParseError> {
        self.depth += 1;
        let r = if self.depth > MAX_DEPTH {
            Err(self.err(
                el,
                format!("nodes nested deeper than {MAX_DEPTH} levels are not supported"),
            ))
        } else {
            self.element(el)
        };
        self.depth -= 1;
        r
    }

    fn element(&mut self, el: XNode<'_, '_>) -> Result<NodeId, ParseError> {
        self.check_attributes(el)?;
        let tag = el.tag_name().name();
        let mut node = Node::new(NodeKind::Sequence);
        node.span = Some(self.span(el));
        let refuse =
            |why: &str| Err(self.err(el, format!("<{tag}> has no MDSL equivalent: {why}")));
        let (kind, family) = match tag {
            "Sequence" => (NodeKind::Sequence, Family::Composite),
            "Fallback" => (NodeKind::Selector, Family::Composite),
            "ParallelAll" => {
                let n = elements(el).count() as i64;
                let Some(v) = el.attribute("max_failures") else {
                    return Err(self.err(el, "<ParallelAll> needs the max_failures attribute"));
                };
                match v.trim().parse::<i64>() {
                    Ok(k) if k == n || k == -1 => (NodeKind::All, Family::Composite),
                    _ => {
                        return refuse(&format!(
                            "max_failures=\"{v}\" of {n} children; an MDSL all fails only when every child failed (max_failures = number of children)"
                        ))
                    }
                }
            }
            "Inverter" => (NodeKind::Flip, Family::Decorator),
            "ForceSuccess" => (NodeKind::Succeed, Family::Decorator),
            "ForceFailure" => (NodeKind::Fail, Family::Decorator),
            "Repeat" => (
                NodeKind::Repeat {
                    iterations: self.count(el, "num_cycles")?,
                },
                Family::Decorator,
            ),
            "RetryUntilSuccessful" => (
                NodeKind::Retry {
                    attempts: self.count(el, "num_attempts")?,
                },
                Family::Decorator,
            ),
            "Sleep" => {
                let v = el.attribute("msec").unwrap_or("").trim();
                match v.parse::<u32>() {
                    Ok(ms) => (
                        NodeKind::Wait {
                            duration: Count::Exactly(ms as u64),
                        },
                        Family::Leaf,
                    ),
                    Err(_) if is_blackboard_pointer(v) => {
                        return refuse("its msec is read from the blackboard at run time; MDSL waits are fixed")
                    }
                    Err(_) => {
                        return Err(self.err(
                            el,
                            format!("<Sleep> needs msec, a non-negative integer (found \"{v}\")"),
                        ))
                    }
                }
            }
            "KeepRunningUntilFailure" => {
                let kids: Vec<XNode<'_, '_>> = elements(el).collect();
                match kids.as_slice() {
                    [k] if k.tag_name().name() == "AlwaysSuccess" && elements(*k).next().is_none() => {
                        (
                            NodeKind::Wait {
                                duration: Count::Unbounded,
                            },
                            Family::Leaf,
                        )
                    }
                    _ => {
                        return refuse(
                            "only <KeepRunningUntilFailure><AlwaysSuccess/></KeepRunningUntilFailure> (running forever, an MDSL wait) has one",
                        )
                    }
                }
            }
            "SubTree" => {
                let Some(r) = el.attribute("ID") else {
                    return Err(self.err(el, "<SubTree> needs an ID"));
                };
                for a in el.attributes() {
                    if !matches!(a.name(), "ID" | "name" | "_autoremap") {
                        let (l, c) = self.pos(a.range().start);
                        return Err(ParseError::new(
                            l,
                            c,
                            format!(
                                "<SubTree ID=\"{r}\">: the port remapping {}=\"{}\" has no MDSL equivalent (a branch takes no arguments)",
                                a.name(),
                                a.value()
                            ),
                        ));
                    }
                }
                if r == self.main {
                    return Err(self.err_attr(
                        el,
                        "ID",
                        format!("<SubTree ID=\"{r}\"> refers to the main tree, which an MDSL branch cannot reach"),
                    ));
                }
                if !self.tree_id_set.contains(r) {
                    return Err(self.err_attr(
                        el,
                        "ID",
                        format!("<SubTree ID=\"{r}\"> refers to a tree this document does not define"),
                    ));
                }
                self.no_children(el)?;
                (
                    NodeKind::Branch {
                        reference: r.to_string(),
                    },
                    Family::Leaf,
                )
            }
            "Action" | "Condition" if el.attribute("ID").is_some() => {
                let id = el.attribute("ID").expect("checked");
                let call = self.leaf_call(el, id)?;
                let kind = if tag == "Condition" {
                    NodeKind::Condition(call)
                } else {
                    NodeKind::Action(call)
                };
                (kind, Family::Leaf)
            }
            "SequenceWithMemory" | "SequenceStar" => {
                return refuse(
                    "after a failure it does not start again from its first child (it re-ticks the failed one), \
                     while an MDSL sequence that is run again starts from the first; use <Sequence>",
                )
            }
            "ReactiveSequence" | "ReactiveFallback" => {
                return refuse(
                    "it re-ticks its earlier children on every tick; MDSL sequences and selectors skip children \
                     that already resolved",
                )
            }
            "AsyncSequence" | "AsyncFallback" => {
                return refuse("it yields RUNNING between children; use <Sequence> or <Fallback>")
            }
            "Parallel" => {
                return refuse(
                    "it resolves as soon as a threshold is reached, without ticking the remaining children, \
                     while MDSL parallel and race update every child in the step first",
                )
            }
            "IfThenElse" | "WhileDoElse" | "Switch2" | "Switch3" | "Switch4" | "Switch5" | "Switch6" => {
                return refuse("MDSL has no conditional branching node")
            }
            "Timeout" | "Delay" => return refuse("MDSL has no timer decorator"),
            "RunOnce" => return refuse("MDSL has no run-once decorator"),
            "Precondition" | "Script" | "ScriptCondition" | "SetBlackboard" | "UnsetBlackboard"
            | "WasEntryUpdated" | "SkipUnlessUpdated" | "WaitValueUpdate" => {
                return refuse("it works on the blackboard through scripts, which MDSL does not have")
            }
            "LoopInt" | "LoopBool" | "LoopDouble" | "LoopString" => {
                return refuse("it loops over a blackboard queue, which MDSL does not have")
            }
            "AlwaysSuccess" | "AlwaysFailure" => {
                return refuse("MDSL has no constant leaf (wrap a leaf in succeed or fail instead)")
            }
            "Action" | "Condition" | "Control" | "Decorator" => {
                return Err(self.err(el, format!("<{tag}> needs an ID attribute")))
            }
            custom => {
                if let Some(m) = self.models.get(custom) {
                    if m.tag == "Control" || m.tag == "Decorator" || m.tag == "SubTree" {
                        return Err(self.err(
                            el,
                            format!(
                                "<{custom}> is a custom {} node, whose behaviour MDSL cannot know",
                                m.tag
                            ),
                        ));
                    }
                }
                if elements(el).next().is_some() {
                    return Err(self.err(
                        el,
                        format!(
                            "<{custom}> has children, but only custom leaves (actions and conditions) can be read"
                        ),
                    ));
                }
                let call = self.leaf_call(el, custom)?;
                let condition = self.models.get(custom).is_some_and(|m| m.tag == "Condition");
                let kind = if condition {
                    NodeKind::Condition(call)
                } else {
                    NodeKind::Action(call)
                };
                (kind, Family::Leaf)
            }
        };
        node.kind = kind;
        let id = self.tree.alloc(node);
        match family {
            Family::Composite => self.children_of(el, id, false)?,
            Family::Decorator => self.children_of(el, id, true)?,
            Family::Leaf => {
                if !matches!(tag, "KeepRunningUntilFailure") {
                    self.no_children(el)?;
                }
            }
        }
        Ok(id)
    }

    /// The call of a custom leaf `<ID port=".."/>`: arguments by the model's port order when declared.
    fn leaf_call(&mut self, el: XNode<'_, '_>, id: &str) -> Result<Call, ParseError> {
        if !is_mdsl_identifier(id) {
            return Err(self.err(
                el,
                format!("the node ID '{id}' cannot be an MDSL action or condition name"),
            ));
        }
        let skip = |name: &str| name == "name" || name == "ID" || name.starts_with('_');
        let model = self.models.get(id).filter(|m| !m.ports.is_empty());
        let mut args = Vec::new();
        match model {
            Some(m) => {
                let mut end = m.last_default.map_or(0, |i| i + 1);
                for a in el.attributes() {
                    if skip(a.name()) {
                        continue;
                    }
                    match m.index.get(a.name()) {
                        Some(&i) => end = end.max(i + 1),
                        None => {
                            let (l, c) = self.pos(a.range().start);
                            return Err(ParseError::new(
                                l,
                                c,
                                format!(
                                    "<{}>: the port '{}' is not declared for '{id}' in the <TreeNodesModel>",
                                    el.tag_name().name(),
                                    a.name()
                                ),
                            ));
                        }
                    }
                }
                if end > self.args_left {
                    return Err(self.err(
                        el,
                        format!(
                            "<{}>: the <TreeNodesModel> defaults would give the tree's leaves more arguments than the document has characters",
                            el.tag_name().name()
                        ),
                    ));
                }
                self.args_left -= end;
                // The element's own (unqualified) attributes, as `el.attribute(name)` finds them.
                let given: HashMap<&str, &str> = el
                    .attributes()
                    .filter(|a| a.namespace().is_none())
                    .map(|a| (a.name(), a.value()))
                    .collect();
                // Ports after `end` have no value: leaving them out changes nothing.
                let mut missing: Option<&str> = None;
                for (p, ty, default) in &m.ports[..end] {
                    let value = given.get(p.as_str()).copied().or(default.as_deref());
                    match value {
                        Some(v) => {
                            if let Some(gap) = missing {
                                return Err(self.err(
                                    el,
                                    format!(
                                        "<{}>: the port '{gap}' is not given but the later port '{p}' is; MDSL arguments are positional",
                                        el.tag_name().name()
                                    ),
                                ));
                            }
                            args.push(self.value(el, p, v, ty.as_deref())?);
                        }
                        None => missing = missing.or(Some(p)),
                    }
                }
            }
            None => {
                for a in el.attributes() {
                    if !skip(a.name()) {
                        args.push(self.value(el, a.name(), a.value(), None)?);
                    }
                }
            }
        }
        Ok(Call::new(id, args))
    }

    fn value(
        &self,
        el: XNode<'_, '_>,
        port: &str,
        v: &str,
        ty: Option<&str>,
    ) -> Result<Arg, ParseError> {
        if is_blackboard_pointer(v) {
            let key = &v[1..v.len() - 1];
            let key = key.strip_prefix('@').unwrap_or(key);
            if key == "=" {
                return Ok(Arg::PropRef(port.to_string()));
            }
            return Ok(Arg::PropRef(key.to_string()));
        }
        let ty = ty.unwrap_or("").to_ascii_lowercase();
        let numeric = [
            "double", "float", "int", "long", "short", "unsigned", "size_t",
        ]
        .iter()
        .any(|t| ty.contains(t));
        if numeric {
            return match v.trim().parse::<f64>() {
                Ok(x) if x.is_finite() => Ok(Arg::Number(x)),
                _ => Err(self.err_attr(
                    el,
                    port,
                    format!(
                        "the port '{port}' is declared {ty} but its value \"{v}\" is not a number"
                    ),
                )),
            };
        }
        if ty == "bool" {
            return match v.trim() {
                "true" | "1" => Ok(Arg::Bool(true)),
                "false" | "0" => Ok(Arg::Bool(false)),
                _ => Err(self.err_attr(
                    el,
                    port,
                    format!("the port '{port}' is declared bool but its value \"{v}\" is not true or false"),
                )),
            };
        }
        Ok(Arg::Str(v.to_string()))
    }
}
