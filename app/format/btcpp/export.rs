//! BehaviorTree.CPP v4 XML export: writes the MDSL nodes that have an exact BT.CPP counterpart and refuses,
//! naming the node, those that have none.

use super::names::{is_blackboard_pointer, is_mdsl_identifier, MAIN_TREE_ID};
use crate::tree::{format_number, Arg, Call, Count, Family, Node, NodeId, NodeKind, Span, Tree};
use std::collections::{HashMap, HashSet};
use std::fmt;

/// Port names of a leaf, by leaf (action or condition) name: where export finds what to call each argument.
///
/// The project's action definitions implement this (the paper's `"@object"` keys give the port `object`);
/// any closure `Fn(&str) -> Option<Vec<String>>` does too. `None` means "not defined": the ports are then named
/// `arg0`, `arg1`, ... A leading `@` on a name is dropped.
pub trait PortNames {
    /// The ordered port names for the leaf `leaf`, or `None` when it has no definition.
    fn port_names(&self, leaf: &str) -> Option<Vec<String>>;
}

impl<F: Fn(&str) -> Option<Vec<String>>> PortNames for F {
    fn port_names(&self, leaf: &str) -> Option<Vec<String>> {
        self(leaf)
    }
}

/// How [`export_with`] writes the XML. The default writes ports named `arg0, arg1, ...` and no instance names.
#[derive(Clone, Copy, Default)]
pub struct ExportOptions<'a> {
    /// Where port names come from; `None` names them `arg0, arg1, ...`.
    pub port_names: Option<&'a dyn PortNames>,
    /// Give every action and condition a unique `name` attribute ([`instance_name`]), so a runtime that
    /// reports instance names can be matched back to tree nodes.
    pub instance_names: bool,
    /// Leave the leaves' port attributes (and the port declarations) out, for runtimes whose leaves are
    /// registered without ports (BT.CPP refuses attributes that are not declared ports).
    pub omit_ports: bool,
}

impl fmt::Debug for ExportOptions<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ExportOptions")
            .field("port_names", &self.port_names.map(|_| "..."))
            .field("instance_names", &self.instance_names)
            .field("omit_ports", &self.omit_ports)
            .finish()
    }
}

/// Why a tree cannot be exported to BehaviorTree.CPP, naming the node when one is to blame.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ExportError {
    /// The node that has no equivalent, if the problem is one node.
    pub node: Option<NodeId>,
    /// That node's source position, if it was parsed from text.
    pub span: Option<Span>,
    /// What is wrong, naming the node with its label and position.
    pub message: String,
}

impl fmt::Display for ExportError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "cannot export to BehaviorTree.CPP: {}", self.message)
    }
}

impl std::error::Error for ExportError {}

/// The `name` attribute [`ExportOptions::instance_names`] gives the leaf `id`: `n` and the node id.
pub fn instance_name(id: NodeId) -> String {
    format!("n{}", id.0)
}

/// Exports the tree with the default options: ports `arg0, arg1, ...`, no instance names.
pub fn export(tree: &Tree) -> Result<String, ExportError> {
    export_with(tree, &ExportOptions::default())
}

/// Exports the tree as BehaviorTree.CPP v4 XML, or says which node has no equivalent.
pub fn export_with(tree: &Tree, opts: &ExportOptions<'_>) -> Result<String, ExportError> {
    Exporter::new(tree, opts)?.run()
}

/// BT.CPP 4.8's built-in node IDs and the XML element names with a meaning of their own; a leaf cannot use one.
const RESERVED_IDS: &[&str] = &[
    "Fallback",
    "AsyncFallback",
    "Sequence",
    "AsyncSequence",
    "SequenceWithMemory",
    "SequenceStar",
    "Parallel",
    "ParallelAll",
    "ReactiveSequence",
    "ReactiveFallback",
    "IfThenElse",
    "WhileDoElse",
    "Inverter",
    "RetryUntilSuccessful",
    "KeepRunningUntilFailure",
    "Repeat",
    "Timeout",
    "Delay",
    "RunOnce",
    "ForceSuccess",
    "ForceFailure",
    "AlwaysSuccess",
    "AlwaysFailure",
    "Script",
    "ScriptCondition",
    "SetBlackboard",
    "Sleep",
    "UnsetBlackboard",
    "SubTree",
    "Precondition",
    "Switch2",
    "Switch3",
    "Switch4",
    "Switch5",
    "Switch6",
    "LoopInt",
    "LoopBool",
    "LoopDouble",
    "LoopString",
    "WasEntryUpdated",
    "SkipUnlessUpdated",
    "WaitValueUpdate",
    "Action",
    "Condition",
    "Control",
    "Decorator",
    "BehaviorTree",
    "TreeNodesModel",
    "root",
    "include",
];

/// The type of value one port carries across all uses of a leaf.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum PortType {
    Text,
    Number,
    Bool,
}

impl PortType {
    fn cpp(self) -> &'static str {
        match self {
            PortType::Text => "std::string",
            PortType::Number => "double",
            PortType::Bool => "bool",
        }
    }
}

/// A custom leaf as the TreeNodesModel declares it.
struct Model {
    name: String,
    condition: bool,
    /// Whether the ports come from a definition (fixed) or are `arg0, arg1, ...` (growing with use).
    defined: bool,
    ports: Vec<String>,
    /// The value type of each port, once some use gives one (a `$x` reference gives none).
    types: Vec<Option<PortType>>,
}

struct Exporter<'t, 'o> {
    tree: &'t Tree,
    opts: &'o ExportOptions<'o>,
    ids: HashMap<NodeId, String>,
    models: Vec<Model>,
    /// Each model's position in `models`, by leaf name.
    model_index: HashMap<String, usize>,
    /// The named roots by name (the first, when a name repeats, as [`Tree::named_root`] finds it).
    roots: HashMap<&'t str, NodeId>,
    /// Roots whose subtrees, and the subtrees they branch to, were checked to hold no loop: inside any `all`
    /// they need no second look.
    loop_free: std::cell::RefCell<HashSet<NodeId>>,
    out: String,
}

fn where_(n: &Node) -> String {
    match n.span {
        Some(s) if s.line > 0 => format!(" (line {}, col {})", s.line, s.col),
        _ => String::new(),
    }
}

impl<'t, 'o> Exporter<'t, 'o> {
    fn fail<T>(&self, id: NodeId, msg: impl fmt::Display) -> Result<T, ExportError> {
        let n = self.tree.node(id);
        Err(ExportError {
            node: Some(id),
            span: n.span,
            message: format!("{}{} {msg}", n.kind.label(), where_(n)),
        })
    }

    fn no_equivalent<T>(&self, id: NodeId, why: &str) -> Result<T, ExportError> {
        self.fail(
            id,
            format_args!("has no BT.CPP equivalent with the same behaviour: {why}"),
        )
    }

    fn new(tree: &'t Tree, opts: &'o ExportOptions<'o>) -> Result<Self, ExportError> {
        if tree.main_root().is_none() {
            return Err(ExportError {
                node: None,
                span: None,
                message: "the tree has no main root".into(),
            });
        }
        let roots = tree.roots_by_name();
        let mut ex = Exporter {
            tree,
            opts,
            ids: HashMap::new(),
            models: Vec::new(),
            model_index: HashMap::new(),
            roots,
            loop_free: Default::default(),
            out: String::new(),
        };
        // Tree IDs: named roots by name, the main root "Main" unless taken.
        let names: Vec<&str> = tree
            .roots()
            .iter()
            .filter_map(|&r| match &tree.node(r).kind {
                NodeKind::Root { name: Some(n) } => Some(n.as_str()),
                _ => None,
            })
            .collect();
        let names: HashSet<&str> = names.into_iter().collect();
        let mut main_id = MAIN_TREE_ID.to_string();
        let mut k = 1;
        while names.contains(main_id.as_str()) {
            main_id = if k == 1 {
                "MainTree".to_string()
            } else {
                format!("Main_{k}")
            };
            k += 1;
        }
        for &r in tree.roots() {
            let id = match &tree.node(r).kind {
                NodeKind::Root { name: Some(n) } => {
                    if !is_mdsl_identifier(n) || !n.chars().all(is_xml_char) {
                        return ex.fail(
                            r,
                            format_args!(
                                "cannot be exported: the root name '{n}' would not read back as a BT.CPP tree ID that is an MDSL root name"
                            ),
                        );
                    }
                    n.clone()
                }
                _ => main_id.clone(),
            };
            ex.ids.insert(r, id);
        }
        ex.collect_models()?;
        Ok(ex)
    }

    /// Declares every custom leaf once and works out its port names and types.
    fn collect_models(&mut self) -> Result<(), ExportError> {
        for id in self.tree.all_preorder() {
            let n = self.tree.node(id);
            let (call, condition) = match &n.kind {
                NodeKind::Action(c) => (c, false),
                NodeKind::Condition(c) => (c, true),
                _ => continue,
            };
            if RESERVED_IDS.contains(&call.name.as_str()) {
                return self.fail(
                    id,
                    format_args!(
                        "cannot be exported: '{}' is the name of a BT.CPP built-in node",
                        call.name
                    ),
                );
            }
            if !is_xml_name(&call.name) || !is_mdsl_identifier(&call.name) {
                return self.fail(
                    id,
                    format_args!(
                        "cannot be exported: '{}' is not a valid XML element name",
                        call.name
                    ),
                );
            }
            let idx = match self.model_index.get(call.name.as_str()).copied() {
                Some(i) => {
                    if self.models[i].condition != condition {
                        return self.fail(
                            id,
                            format_args!(
                                "cannot be exported: '{}' is used both as an action and as a condition, and BT.CPP declares one node type per ID",
                                call.name
                            ),
                        );
                    }
                    i
                }
                None => {
                    let ports = match self.opts.port_names.and_then(|p| p.port_names(&call.name)) {
                        Some(names) => {
                            let names: Vec<String> = names
                                .into_iter()
                                .map(|s| s.strip_prefix('@').unwrap_or(&s).to_string())
                                .collect();
                            let mut seen = HashSet::new();
                            for p in &names {
                                if !is_port_name(p) {
                                    return self.fail(
                                        id,
                                        format_args!(
                                            "cannot be exported: its definition's port name '{p}' is not a valid BT.CPP port name"
                                        ),
                                    );
                                }
                                if !seen.insert(p.as_str()) {
                                    return self.fail(
                                        id,
                                        format_args!(
                                            "cannot be exported: its definition names the port '{p}' twice"
                                        ),
                                    );
                                }
                            }
                            Some(names)
                        }
                        None => None,
                    };
                    self.models.push(Model {
                        name: call.name.clone(),
                        condition,
                        defined: ports.is_some(),
                        ports: ports.unwrap_or_default(),
                        types: Vec::new(),
                    });
                    self.model_index
                        .insert(call.name.clone(), self.models.len() - 1);
                    self.models.len() - 1
                }
            };
            let defined = self.models[idx].defined;
            if defined && call.args.len() > self.models[idx].ports.len() {
                return self.fail(
                    id,
                    format_args!(
                        "cannot be exported: it has {} arguments but its definition declares {} ports ({})",
                        call.args.len(),
                        self.models[idx].ports.len(),
                        self.models[idx].ports.join(", ")
                    ),
                );
            }
            if !defined {
                while self.models[idx].ports.len() < call.args.len() {
                    let k = self.models[idx].ports.len();
                    self.models[idx].ports.push(format!("arg{k}"));
                }
            }
            for (i, a) in call.args.iter().enumerate() {
                let ty = match a {
                    Arg::Null => {
                        return self.fail(
                            id,
                            format_args!(
                                "cannot be exported: argument {} is null, and a BT.CPP port has no null value",
                                i + 1
                            ),
                        )
                    }
                    Arg::Str(s) => {
                        if is_blackboard_pointer(s) {
                            return self.fail(
                                id,
                                format_args!(
                                    "cannot be exported: the string argument \"{s}\" would be read by BT.CPP as a blackboard reference"
                                ),
                            );
                        }
                        if let Some(c) = s.chars().find(|&c| !is_xml_char(c)) {
                            return self.fail(
                                id,
                                format_args!(
                                    "cannot be exported: argument {} contains the character U+{:04X}, which XML 1.0 cannot carry",
                                    i + 1,
                                    c as u32
                                ),
                            );
                        }
                        Some(PortType::Text)
                    }
                    Arg::Number(x) => {
                        if !x.is_finite() {
                            return self.fail(
                                id,
                                format_args!(
                                    "cannot be exported: argument {} is {}, which a BT.CPP double port cannot read",
                                    i + 1,
                                    format_number(*x)
                                ),
                            );
                        }
                        Some(PortType::Number)
                    }
                    Arg::Bool(_) => Some(PortType::Bool),
                    Arg::PropRef(p) => {
                        if !is_blackboard_key(p) {
                            return self.fail(
                                id,
                                format_args!(
                                    "cannot be exported: the property reference ${p} is not a plain BT.CPP blackboard key (a letter, then letters, digits or '_')"
                                ),
                            );
                        }
                        None
                    }
                };
                let m = &mut self.models[idx];
                if m.types.len() <= i {
                    m.types.resize(i + 1, None);
                }
                match (m.types[i], ty) {
                    (Some(old), Some(new)) if old != new => {
                        let port = m.ports[i].clone();
                        return self.fail(
                            id,
                            format_args!(
                                "cannot be exported: its port '{port}' gets a {} here and a {} elsewhere, and a BT.CPP port has one type",
                                type_word(new),
                                type_word(old)
                            ),
                        );
                    }
                    (None, Some(new)) => m.types[i] = Some(new),
                    _ => {}
                }
            }
        }
        Ok(())
    }

    fn run(mut self) -> Result<String, ExportError> {
        let main_id = self.ids[&self.tree.main_root().expect("checked")].clone();
        self.out
            .push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
        self.out.push_str(&format!(
            "<root BTCPP_format=\"4\" main_tree_to_execute=\"{}\">\n",
            escape(&main_id)
        ));
        for &r in self.tree.roots() {
            let n = self.tree.node(r);
            if !n.attrs.is_empty() {
                self.attrs_refused(r)?;
            }
            let id = self.ids[&r].clone();
            self.out
                .push_str(&format!("  <BehaviorTree ID=\"{}\">\n", escape(&id)));
            match n.children.as_slice() {
                [c] => self.node(*c, 2, None)?,
                _ => return self.fail(r, "cannot be exported: a root needs exactly one child"),
            }
            self.out.push_str("  </BehaviorTree>\n");
        }
        if !self.models.is_empty() {
            self.out.push_str("  <TreeNodesModel>\n");
            for m in &self.models {
                let tag = if m.condition { "Condition" } else { "Action" };
                let ports: Vec<String> = if self.opts.omit_ports {
                    Vec::new()
                } else {
                    m.ports
                        .iter()
                        .enumerate()
                        .map(|(i, p)| match m.types.get(i).copied().flatten() {
                            Some(t) => format!(
                                "      <input_port name=\"{}\" type=\"{}\"/>\n",
                                escape(p),
                                t.cpp()
                            ),
                            None => format!("      <input_port name=\"{}\"/>\n", escape(p)),
                        })
                        .collect()
                };
                if ports.is_empty() {
                    self.out
                        .push_str(&format!("    <{tag} ID=\"{}\"/>\n", escape(&m.name)));
                } else {
                    self.out
                        .push_str(&format!("    <{tag} ID=\"{}\">\n", escape(&m.name)));
                    for p in ports {
                        self.out.push_str(&p);
                    }
                    self.out.push_str(&format!("    </{tag}>\n"));
                }
            }
            self.out.push_str("  </TreeNodesModel>\n");
        }
        self.out.push_str("</root>\n");
        Ok(self.out)
    }

    fn attrs_refused(&self, id: NodeId) -> Result<(), ExportError> {
        let a = &self.tree.node(id).attrs;
        let (what, why) = if a.while_.is_some() || a.until.is_some() {
            let g = if a.while_.is_some() { "while" } else { "until" };
            (
                format!("its '{g}' guard"),
                "BT.CPP's _while/_successIf/_failureIf preconditions are blackboard scripts, not agent \
                 functions, and a failed _while makes a node SKIPPED instead of aborting it FAILED",
            )
        } else {
            let c = if a.entry.is_some() {
                "entry"
            } else if a.exit.is_some() {
                "exit"
            } else {
                "step"
            };
            (
                format!("its '{c}' callback"),
                "BT.CPP's _onSuccess/_onFailure/_onHalted/_post attributes are blackboard scripts, not \
                 agent function calls",
            )
        };
        self.fail(
            id,
            format_args!("cannot be exported: {what} has no BT.CPP equivalent: {why}"),
        )
    }

    fn indent(&mut self, depth: usize) {
        for _ in 0..depth {
            self.out.push_str("  ");
        }
    }

    fn only_child(&self, id: NodeId) -> Result<NodeId, ExportError> {
        match self.tree.children(id) {
            [c] => Ok(*c),
            _ => self.fail(
                id,
                "cannot be exported: a decorator needs exactly one child",
            ),
        }
    }

    fn node(
        &mut self,
        id: NodeId,
        depth: usize,
        inside_all: Option<NodeId>,
    ) -> Result<(), ExportError> {
        let tree = self.tree;
        let n = tree.node(id);
        if !n.attrs.is_empty() {
            self.attrs_refused(id)?;
        }
        if let Some(all) = inside_all {
            self.check_loop_in_all(id, all)?;
        }
        let open = |tag: &str, attrs: &str| format!("<{tag}{attrs}>");
        let (tag, attrs): (&str, String) = match &n.kind {
            NodeKind::Root { .. } => {
                return self.fail(id, "cannot be exported: a root inside a tree")
            }
            NodeKind::Sequence => ("Sequence", String::new()),
            NodeKind::Selector => ("Fallback", String::new()),
            NodeKind::All => (
                "ParallelAll",
                format!(" max_failures=\"{}\"", n.children.len()),
            ),
            NodeKind::Parallel => {
                return self.no_equivalent(
                    id,
                    "BT.CPP's Parallel returns FAILURE as soon as one child fails, without ticking the children \
                     after it, while a Mistreevous parallel updates every child in the step before it resolves \
                     (and ParallelAll waits for running children instead of aborting them)",
                )
            }
            NodeKind::Race => {
                return self.no_equivalent(
                    id,
                    "BT.CPP's Parallel (success_count=1) returns SUCCESS as soon as one child succeeds, without \
                     ticking the children after it, while a Mistreevous race updates every child in the step \
                     before it resolves",
                )
            }
            NodeKind::Lotto { .. } => {
                return self.no_equivalent(id, "BT.CPP has no node that picks a child at random")
            }
            NodeKind::Repeat { iterations } => (
                "Repeat",
                format!(" num_cycles=\"{}\"", self.loop_count(id, iterations)?),
            ),
            NodeKind::Retry { attempts } => (
                "RetryUntilSuccessful",
                format!(" num_attempts=\"{}\"", self.loop_count(id, attempts)?),
            ),
            NodeKind::Flip => ("Inverter", String::new()),
            NodeKind::Succeed => ("ForceSuccess", String::new()),
            NodeKind::Fail => ("ForceFailure", String::new()),
            NodeKind::Action(c) | NodeKind::Condition(c) => {
                let line = self.leaf(id, c)?;
                self.indent(depth);
                self.out.push_str(&line);
                self.out.push('\n');
                return Ok(());
            }
            NodeKind::Wait { duration } => {
                let line = match *duration {
                    Count::Exactly(ms) if ms <= u32::MAX as u64 => {
                        format!("<Sleep msec=\"{ms}\"/>")
                    }
                    Count::Exactly(_) => {
                        return self.fail(
                            id,
                            "cannot be exported: BT.CPP's Sleep takes at most 2^32-1 milliseconds",
                        )
                    }
                    Count::Unbounded => "<KeepRunningUntilFailure><AlwaysSuccess/></KeepRunningUntilFailure>"
                        .to_string(),
                    Count::Range(..) => {
                        return self.no_equivalent(
                            id,
                            "the duration is drawn at random, and BT.CPP has no random wait",
                        )
                    }
                };
                self.indent(depth);
                self.out.push_str(&line);
                self.out.push('\n');
                return Ok(());
            }
            NodeKind::Branch { reference } => {
                if !self.roots.contains_key(reference.as_str()) {
                    return self.fail(
                        id,
                        format_args!(
                            "cannot be exported: it refers to the root '{reference}', which this tree does not define"
                        ),
                    );
                }
                if let Some(all) = inside_all {
                    self.check_subtree_in_all(reference, all)?;
                }
                self.indent(depth);
                self.out.push_str(&format!(
                    "<SubTree ID=\"{}\" _autoremap=\"true\"/>\n",
                    escape(reference)
                ));
                return Ok(());
            }
        };
        let kids: Vec<NodeId> = match n.kind.family() {
            Family::Decorator => vec![self.only_child(id)?],
            _ => {
                if n.children.is_empty() {
                    return self.fail(
                        id,
                        "cannot be exported: a composite needs at least one child",
                    );
                }
                n.children.clone()
            }
        };
        self.indent(depth);
        self.out.push_str(&open(tag, &attrs));
        self.out.push('\n');
        let inside = match n.kind {
            NodeKind::All => Some(id),
            _ => inside_all,
        };
        for c in kids {
            self.node(c, depth + 1, inside)?;
        }
        self.indent(depth);
        self.out.push_str(&format!("</{tag}>\n"));
        Ok(())
    }

    /// Refuses a `repeat` / `retry` that runs concurrently with the other children of an `all`.
    ///
    /// Mistreevous makes one iteration or attempt per step and BT.CPP all of them within one tick (and
    /// Mistreevous resolves the loop one step after its last iteration). Alone in a sequence or selector only
    /// the number of ticks changes; beside siblings that run in the same steps, the leaves' calls interleave
    /// differently. A count of 0 resolves at once in both.
    fn check_loop_in_all(&self, id: NodeId, all: NodeId) -> Result<(), ExportError> {
        let n = self.tree.node(id);
        let (c, bt) = match &n.kind {
            NodeKind::Repeat { iterations } => (iterations, "Repeat"),
            NodeKind::Retry { attempts } => (attempts, "RetryUntilSuccessful"),
            _ => return Ok(()),
        };
        if *c == Count::Exactly(0) {
            return Ok(());
        }
        let a = self.tree.node(all);
        let why = format!(
            "it runs beside the other children of {}{}, and BT.CPP's {bt} makes all its iterations within one \
             tick where Mistreevous makes one per step, so the leaves of those children would be called in a \
             different order",
            a.kind.label(),
            where_(a)
        );
        self.no_equivalent(id, &why)
    }

    /// [`Exporter::check_loop_in_all`] for every node of the root `name` and the roots it branches to.
    ///
    /// Each root is walked once per export: when the walk finds no loop, no `all` has to walk it again (and
    /// when it finds one, the export stops).
    fn check_subtree_in_all(&self, name: &str, all: NodeId) -> Result<(), ExportError> {
        let Some(&root) = self.roots.get(name) else {
            return Ok(());
        };
        if !self.loop_free.borrow_mut().insert(root) {
            return Ok(());
        }
        for id in self.tree.preorder(root) {
            self.check_loop_in_all(id, all)?;
            if let NodeKind::Branch { reference } = &self.tree.node(id).kind {
                self.check_subtree_in_all(reference, all)?;
            }
        }
        Ok(())
    }

    /// `num_cycles` / `num_attempts`: -1 for forever, the count otherwise (BT.CPP reads an `int`).
    fn loop_count(&self, id: NodeId, c: &Count) -> Result<i64, ExportError> {
        match *c {
            Count::Unbounded => Ok(-1),
            Count::Exactly(n) if n <= i32::MAX as u64 => Ok(n as i64),
            Count::Exactly(_) => self.fail(
                id,
                "cannot be exported: BT.CPP reads the count as a 32-bit int",
            ),
            Count::Range(..) => self.no_equivalent(
                id,
                "the count is drawn at random when the node starts, and BT.CPP's counts are fixed",
            ),
        }
    }

    fn leaf(&self, id: NodeId, call: &Call) -> Result<String, ExportError> {
        let m = &self.models[self.model_index[call.name.as_str()]];
        let mut s = format!("<{}", call.name);
        if self.opts.instance_names {
            s.push_str(&format!(" name=\"{}\"", instance_name(id)));
        }
        if !self.opts.omit_ports {
            for (i, a) in call.args.iter().enumerate() {
                let v = match a {
                    Arg::Str(t) => t.clone(),
                    Arg::Number(x) => format_number(*x),
                    Arg::Bool(b) => b.to_string(),
                    Arg::PropRef(p) => format!("{{{p}}}"),
                    Arg::Null => unreachable!("refused while collecting models"),
                };
                s.push_str(&format!(" {}=\"{}\"", m.ports[i], escape(&v)));
            }
        }
        s.push_str("/>");
        Ok(s)
    }
}

fn type_word(t: PortType) -> &'static str {
    match t {
        PortType::Text => "string",
        PortType::Number => "number",
        PortType::Bool => "boolean",
    }
}

fn is_blackboard_key(s: &str) -> bool {
    let mut cs = s.chars();
    matches!(cs.next(), Some(c) if c.is_ascii_alphabetic())
        && cs.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// An ASCII XML element name (what a BT.CPP node ID must be to be written as a tag).
fn is_xml_name(s: &str) -> bool {
    let mut cs = s.chars();
    matches!(cs.next(), Some(c) if c.is_ascii_alphabetic() || c == '_')
        && cs.all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
}

/// A port name BT.CPP accepts (starts with a letter, not `name` / `ID`) that is also an XML attribute name.
fn is_port_name(s: &str) -> bool {
    s.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
        && is_xml_name(s)
        && s != "name"
        && s != "ID"
}

fn is_xml_char(c: char) -> bool {
    matches!(c, '\t' | '\n' | '\r') || (c >= ' ' && c != '\u{FFFE}' && c != '\u{FFFF}')
}

/// Escapes text for a double-quoted XML attribute value (white space kept through character references).
fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\n' => out.push_str("&#10;"),
            '\r' => out.push_str("&#13;"),
            '\t' => out.push_str("&#9;"),
            c => out.push(c),
        }
    }
    out
}
