//! BehaviorTree.CPP v4 XML: export of the MDSL nodes that have an exact BT.CPP counterpart, and import of the
//! BT.CPP nodes that have an exact MDSL counterpart.
//!
//! "Exact" means: the same final outcome and the same order of leaf calls for the same leaf results, checked
//! against Mistreevous' node code and BehaviorTree.CPP 4.8's (and by `tests/btcpp.rs` against a real BT.CPP).
//! What is *not* preserved is the number of ticks: Mistreevous `repeat` and `retry` run their child at most
//! once per step, BT.CPP's `Repeat` and `RetryUntilSuccessful` loop within one tick, so `retry [3]` over an
//! always-failing child is RUNNING for three Mistreevous steps and FAILED on the fourth, while BT.CPP calls the
//! child three times in one tick and fails. Anything without such a counterpart is refused with an error
//! naming the node, rather than exported as something that behaves differently.
//!
//! | MDSL | BT.CPP v4 | notes |
//! |---|---|---|
//! | `root` | `<BehaviorTree ID="Main">` | named roots keep their name as ID |
//! | `sequence` | `<Sequence>` | restarts from the first child after a failure, as MDSL does inside `retry`; `SequenceWithMemory` does not |
//! | `selector` | `<Fallback>` | |
//! | `all` | `<ParallelAll max_failures="N">` | N = number of children: fails only if every child failed |
//! | `repeat` / `repeat [n]` | `<Repeat num_cycles="-1" / "n">` | not inside an `all` (see below) |
//! | `retry` / `retry [n]` | `<RetryUntilSuccessful num_attempts="-1" / "n">` | not inside an `all` (see below) |
//! | `flip` / `succeed` / `fail` | `<Inverter>` / `<ForceSuccess>` / `<ForceFailure>` | |
//! | `wait [ms]` | `<Sleep msec="ms"/>` | BT.CPP counts wall-clock time, Mistreevous the host's clock |
//! | `wait` | `<KeepRunningUntilFailure><AlwaysSuccess/></KeepRunningUntilFailure>` | RUNNING forever |
//! | `branch [X]` | `<SubTree ID="X" _autoremap="true"/>` | remapped so `{x}` reaches the same entries |
//! | `action [A, ...]` / `condition [C, ...]` | `<A port="..."/>`, declared in `<TreeNodesModel>` | arguments become input ports |
//! | `$x` argument | `{x}` blackboard entry | the host mirrors agent properties into the blackboard |
//!
//! Refused: `parallel` and `race` (BT.CPP's `Parallel` stops ticking the remaining children as soon as a
//! threshold is reached; Mistreevous updates every child in the step first, so leaf calls differ),
//! `repeat` / `retry` (count other than 0) anywhere below an `all`, also through branches (their extra
//! Mistreevous steps let the `all`'s other children run in between, so calls interleave differently), `lotto`
//! (no random choice in BT.CPP), ranges `[min, max]` (drawn at random), guards `while` / `until` and callbacks
//! `entry` / `exit` / `step` (BT.CPP's `_while`, `_successIf`, `_onHalted`, `_post`, ... are blackboard scripts,
//! and `_while` makes a node SKIPPED, not FAILED), `null` arguments (a port has no null), strings that BT.CPP
//! would read as a blackboard reference (`"{x}"`), and leaf names BT.CPP reserves (`Sequence`, `Sleep`, ...).
//!
//! On import the same table is read backwards; `SequenceWithMemory`, `ReactiveSequence`, `ReactiveFallback`,
//! `Parallel`, scripts, pre/post conditions and the other built-ins without an MDSL counterpart are refused
//! with their line and column.

use super::{too_deep, LineIndex, ParseError, MAX_DEPTH};
use crate::tree::{format_number, Arg, Call, Count, Family, Node, NodeId, NodeKind, Span, Tree};
use std::collections::{HashMap, HashSet};
use std::fmt;

/// The ID the main (unnamed) root gets in the exported XML, unless a named root already uses it.
pub const MAIN_TREE_ID: &str = "Main";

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

// ---------------------------------------------------------------------------------------------------------
// Export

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

/// BT.CPP's test for a port value that names a blackboard entry.
fn is_blackboard_pointer(s: &str) -> bool {
    s.len() >= 3 && s.starts_with('{') && s.ends_with('}')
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

// ---------------------------------------------------------------------------------------------------------
// Import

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
        let (l, c) = super::line_col(text, at);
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

/// Whether `s` is a word MDSL reads as an identifier (a call or root name): no white space or punctuation
/// MDSL splits on, not a number, `null`, `true`, `false`, a string or a `$` reference.
fn is_mdsl_identifier(s: &str) -> bool {
    let mut cs = s.chars();
    matches!(cs.next(), Some(c) if c.is_alphabetic() || c == '_')
        && s.chars()
            .all(|c| !c.is_whitespace() && !"[](){},\"$/*".contains(c))
        && !matches!(s, "null" | "true" | "false" | "Infinity")
}
