//! Writing this project's runs as current-format FileLogger2 `.btlog` files.
//!
//! The XML is the project's BT.CPP export ([`crate::format::btcpp::export_with`]) laid out the way BT.CPP's
//! own loggers write a tree: one `<BehaviorTree>` per subtree *instance* with its `_fullpath`, every node
//! with a `name` and a `_uid`, uids numbered as BT.CPP numbers them when it builds the tree (depth-first
//! pre-order from 1, a subtree's nodes right after its `SubTree` node). Each uid mirrors one executor
//! instance ([`crate::exec::Instance`]): a `SubTree` node and the first node of its subtree both mirror the
//! instance that stands in for the `branch`; the `AlwaysSuccess` under the `KeepRunningUntilFailure` that an
//! endless `wait` exports to mirrors none (it stays IDLE); the MDSL `root` has no BT.CPP node.

use super::{LogNode, Status, MAGIC, VERSION};
use crate::exec::{Event, Executor, Instance, InstanceId, Options, State};
use crate::format::btcpp::{export_with, ExportOptions};
use crate::tree::{Count, NodeKind, Tree};
use std::collections::HashMap;

/// BT.CPP's status for an executor state: ready IDLE, running RUNNING, succeeded SUCCESS, failed FAILURE.
pub fn status_of_state(s: State) -> Status {
    match s {
        State::Ready => Status::Idle,
        State::Running => Status::Running,
        State::Succeeded => Status::Success,
        State::Failed => Status::Failure,
    }
}

/// A tree laid out for a log: the XML with `_uid`s, its nodes, and which uids mirror each executor instance.
#[derive(Debug, Clone)]
pub struct LogLayout {
    /// The XML to write into the log.
    pub xml: String,
    /// The nodes, as [`super::nodes_from_xml`] reads them back from [`LogLayout::xml`].
    pub nodes: Vec<LogNode>,
    by_instance: Vec<Vec<u16>>,
}

impl LogLayout {
    /// Lays out `tree` (exported with `opts`); an error when the tree has no BT.CPP export or more than
    /// 65,535 BT.CPP nodes.
    pub fn new(tree: &Tree, opts: &ExportOptions<'_>) -> Result<LogLayout, String> {
        let exported = export_with(tree, opts).map_err(|e| e.to_string())?;
        let exec = Executor::new(tree, Options::seeded(0)).map_err(|e| e.to_string())?;
        let instances = exec.instances();
        let doc = roxmltree::Document::parse(&exported)
            .map_err(|e| format!("the BT.CPP export does not parse back: {e}"))?;
        let root = doc.root_element();
        let mut trees = HashMap::new();
        let mut model = "";
        for c in root.children().filter(|c| c.is_element()) {
            match c.tag_name().name() {
                "BehaviorTree" => {
                    trees.insert(c.attribute("ID").unwrap_or(""), c);
                }
                "TreeNodesModel" => model = &exported[c.range()],
                _ => {}
            }
        }
        let main_id = root.attribute("main_tree_to_execute").unwrap_or("Main");
        let mut em = Emitter {
            trees,
            instances,
            next_uid: 1,
            subtrees: Vec::new(),
            by_instance: vec![Vec::new(); instances.len()],
            nodes: Vec::new(),
            current: 0,
        };
        let main_child = instances
            .first()
            .and_then(|r| r.children.first().copied())
            .ok_or("the tree has no node under its root")?;
        em.subtree(main_id, String::new(), main_child, None)?;
        let mut xml = String::from("<root BTCPP_format=\"4\">\n");
        for (id, path, body) in &em.subtrees {
            xml.push_str(&format!(
                "    <BehaviorTree ID=\"{}\" _fullpath=\"{}\">\n{body}    </BehaviorTree>\n",
                escape(id),
                escape(path)
            ));
        }
        if !model.is_empty() {
            xml.push_str("    ");
            xml.push_str(model);
            xml.push('\n');
        }
        xml.push_str("</root>\n");
        // In the XML's order, as the reader lists them: each subtree instance's nodes together.
        em.nodes.sort_by_key(|(slot, _)| *slot);
        Ok(LogLayout {
            xml,
            nodes: em.nodes.into_iter().map(|(_, n)| n).collect(),
            by_instance: em.by_instance,
        })
    }

    /// The uids that mirror this executor instance (none for the MDSL root).
    pub fn uids_of(&self, instance: InstanceId) -> &[u16] {
        self.by_instance
            .get(instance.index())
            .map_or(&[], |v| v.as_slice())
    }
}

struct Emitter<'d, 'i> {
    trees: HashMap<&'d str, roxmltree::Node<'d, 'd>>,
    instances: &'i [Instance],
    next_uid: u32,
    subtrees: Vec<(String, String, String)>,
    by_instance: Vec<Vec<u16>>,
    /// The nodes with the index of the `<BehaviorTree>` (subtree instance) they are written in.
    nodes: Vec<(usize, LogNode)>,
    /// The index of the subtree instance being written.
    current: usize,
}

impl<'d> Emitter<'d, '_> {
    fn uid(&mut self) -> Result<u16, String> {
        let u = u16::try_from(self.next_uid).map_err(|_| {
            "the tree has more than 65,535 BT.CPP nodes, more than a log's uids can number"
        })?;
        self.next_uid += 1;
        Ok(u)
    }

    fn subtree(
        &mut self,
        id: &str,
        path: String,
        inst: InstanceId,
        parent: Option<u16>,
    ) -> Result<(), String> {
        let bt = *self
            .trees
            .get(id)
            .ok_or_else(|| format!("the export has no BehaviorTree '{id}'"))?;
        let child = bt
            .children()
            .find(|c| c.is_element())
            .ok_or_else(|| format!("the export's BehaviorTree '{id}' is empty"))?;
        let slot = self.subtrees.len();
        self.subtrees
            .push((id.to_string(), path.clone(), String::new()));
        let mut body = String::new();
        let outer = std::mem::replace(&mut self.current, slot);
        self.element(child, Some(inst), &path, parent, 2, &mut body)?;
        self.current = outer;
        self.subtrees[slot].2 = body;
        Ok(())
    }

    fn element(
        &mut self,
        e: roxmltree::Node<'d, 'd>,
        inst: Option<InstanceId>,
        subtree: &str,
        parent: Option<u16>,
        depth: usize,
        body: &mut String,
    ) -> Result<(), String> {
        let tag = e.tag_name().name();
        let uid = self.uid()?;
        if let Some(i) = inst {
            self.by_instance[i.index()].push(uid);
        }
        let indent = "    ".repeat(depth);
        let prefix = if subtree.is_empty() {
            String::new()
        } else {
            format!("{subtree}/")
        };
        let other: String = e
            .attributes()
            .filter(|a| !matches!(a.name(), "name" | "ID" | "_uid" | "_fullpath"))
            .map(|a| format!(" {}=\"{}\"", a.name(), escape(a.value())))
            .collect();
        if tag == "SubTree" {
            let id = e.attribute("ID").unwrap_or("");
            let path = format!("{prefix}{id}::{uid}");
            body.push_str(&format!(
                "{indent}<SubTree ID=\"{}\" _fullpath=\"{}\" _uid=\"{uid}\"{other}/>\n",
                escape(id),
                escape(&path)
            ));
            self.nodes.push((
                self.current,
                LogNode {
                    uid,
                    path: path.clone(),
                    kind: tag.into(),
                    name: id.into(),
                    parent,
                    subtree: subtree.into(),
                },
            ));
            let i = inst.ok_or("a SubTree without an executor instance")?;
            if self.instances[i.index()].branches.is_empty() {
                return Err(format!(
                    "the export has a SubTree '{id}' where the executor has no branch"
                ));
            }
            return self.subtree(id, path, i, Some(uid));
        }
        let name = e.attribute("name").unwrap_or(tag);
        let path = if name == tag {
            format!("{prefix}{name}::{uid}")
        } else {
            format!("{prefix}{name}")
        };
        self.nodes.push((
            self.current,
            LogNode {
                uid,
                path,
                kind: tag.into(),
                name: name.into(),
                parent,
                subtree: subtree.into(),
            },
        ));
        let kids: Vec<roxmltree::Node> = e.children().filter(|c| c.is_element()).collect();
        let open = format!(
            "{indent}<{tag} name=\"{}\" _uid=\"{uid}\"{other}",
            escape(name)
        );
        if kids.is_empty() {
            body.push_str(&open);
            body.push_str("/>\n");
            return Ok(());
        }
        body.push_str(&open);
        body.push_str(">\n");
        // Which executor instance each child element mirrors.
        let child_insts: Vec<Option<InstanceId>> = match inst.map(|i| &self.instances[i.index()]) {
            Some(ins)
                if tag == "KeepRunningUntilFailure"
                    && matches!(
                        ins.kind,
                        NodeKind::Wait {
                            duration: Count::Unbounded
                        }
                    ) =>
            {
                vec![None; kids.len()]
            }
            Some(ins) => {
                if ins.children.len() != kids.len() {
                    return Err(format!(
                        "the export's <{tag}> has {} children where the executor's node has {}",
                        kids.len(),
                        ins.children.len()
                    ));
                }
                ins.children.iter().map(|c| Some(*c)).collect()
            }
            None => vec![None; kids.len()],
        };
        for (k, ci) in kids.into_iter().zip(child_insts) {
            self.element(k, ci, subtree, Some(uid), depth + 1, body)?;
        }
        body.push_str(&format!("{indent}</{tag}>\n"));
        Ok(())
    }
}

/// Escapes an attribute value for XML (`&`, `<`, `>`, `"`, and the whitespace controls as references).
fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\n' => out.push_str("&#10;"),
            '\r' => out.push_str("&#13;"),
            '\t' => out.push_str("&#9;"),
            c => out.push(c),
        }
    }
    out
}

/// Writes a current-format FileLogger2 file: the magic, version 1, the XML's length and text, `start_us`
/// (microseconds since the epoch), then one 9-byte record per `(microseconds since start, uid, status)`.
/// An error when the XML is longer than 4 GiB or an offset does not fit in 6 bytes (about 8.9 years).
pub fn write_btlog(
    xml: &str,
    start_us: u64,
    records: impl IntoIterator<Item = (u64, u16, Status)>,
) -> Result<Vec<u8>, String> {
    let len = u32::try_from(xml.len()).map_err(|_| "the tree XML is longer than 4 GiB")?;
    let mut out = Vec::with_capacity(MAGIC.len() + 13 + xml.len());
    out.extend_from_slice(MAGIC);
    out.push(VERSION);
    out.extend_from_slice(&len.to_le_bytes());
    out.extend_from_slice(xml.as_bytes());
    out.extend_from_slice(&start_us.to_le_bytes());
    for (us, uid, status) in records {
        if us >= 1 << 48 {
            return Err(format!(
                "a transition {us} µs after the start does not fit in a record's 6 bytes"
            ));
        }
        out.extend_from_slice(&us.to_le_bytes()[..6]);
        out.extend_from_slice(&uid.to_le_bytes());
        out.push(status.byte());
    }
    Ok(out)
}

/// A simulated run's executor events as a `.btlog` ([`LogLayout::new`], then [`LogLayout::write_events`]).
pub fn sim_btlog(
    tree: &Tree,
    opts: &ExportOptions<'_>,
    events: &[Event],
    tick_dt: f64,
    start_us: u64,
) -> Result<Vec<u8>, String> {
    LogLayout::new(tree, opts)?.write_events(events, tick_dt, start_us)
}

impl LogLayout {
    /// The executor's events as a `.btlog` of this layout: the events of tick k are at `(k - 1) * tick_dt`
    /// seconds (in a simulated run, the simulated time when that tick began), one record per uid mirroring
    /// the event's instance ([`LogLayout::uids_of`]), its status [`status_of_state`] of the new state.
    pub fn write_events(
        &self,
        events: &[Event],
        tick_dt: f64,
        start_us: u64,
    ) -> Result<Vec<u8>, String> {
        let mut records = Vec::with_capacity(events.len());
        for e in events {
            let us = (e.tick.saturating_sub(1) as f64 * tick_dt * 1e6)
                .round()
                .max(0.0) as u64;
            for &uid in self.uids_of(e.instance) {
                records.push((us, uid, status_of_state(e.to)));
            }
        }
        write_btlog(&self.xml, start_us, records)
    }
}
