//! Abstract interpretation of a tree: which symbolic states can reach each leaf, over every path.
//!
//! Each node maps a set of input states to the states it can succeed with and fail with (`seen` collects
//! every state observable while it runs, for guards and concurrency). Both outcomes of every condition and
//! action are followed (a failed action leaves the parts of the state its effects touch in doubt, see
//! [`super::state::after_failure`]); loops iterate to a fixed point. The leaves' input states are recorded
//! and checked against preconditions afterwards (see [`super::checks::preconditions`]).

use super::state::{after_failure, apply_all, Bind, States};
use super::{call_label, finding_at, Finding, Severity};
use crate::actions::{ActionSet, Term};
use crate::scene::{Entry, Environment};
use crate::tree::{Arg, Count, NodeId, NodeKind, Tree};
use std::collections::{BTreeSet, HashMap};

/// Most loop iterations before giving up on a fixed point (the state space is finite, so it is reached
/// long before this for any real tree).
const MAX_ITERATIONS: u64 = 1000;

#[derive(Debug, Default)]
pub(crate) struct Outcome {
    pub success: States,
    pub failure: States,
    pub seen: States,
}

pub(crate) struct Flow<'a> {
    pub tree: &'a Tree,
    pub actions: &'a ActionSet,
    pub env: &'a Environment,
    /// The states reaching each action and condition leaf.
    pub incoming: HashMap<NodeId, States>,
    pub findings: Vec<Finding>,
    stack: Vec<String>,
}

/// Binds a call's arguments to the definition's parameters by position.
pub(crate) fn binder<'a>(
    def: &'a crate::actions::Definition,
    args: &'a [Arg],
) -> impl Fn(&Term) -> Option<String> + 'a {
    move |t: &Term| match t {
        Term::Const(c) => Some(c.clone()),
        Term::Param(p) => {
            let i = def.arg_index(p)?;
            args.get(i)?.as_text().map(str::to_string)
        }
    }
}

impl<'a> Flow<'a> {
    pub fn new(tree: &'a Tree, actions: &'a ActionSet, env: &'a Environment) -> Self {
        Flow {
            tree,
            actions,
            env,
            incoming: HashMap::new(),
            findings: Vec::new(),
            stack: Vec::new(),
        }
    }

    pub fn run(&mut self, id: NodeId, input: &States) -> Outcome {
        if input.is_empty() {
            return Outcome::default();
        }
        let Some(node) = self.tree.get(id) else {
            return Outcome::default();
        };
        let kind = node.kind.clone();
        let children = node.children.clone();
        let mut out = match &kind {
            NodeKind::Root { .. } => match children.first() {
                Some(&c) => self.run(c, input),
                None => Outcome {
                    success: input.clone(),
                    failure: States::new(),
                    seen: input.clone(),
                },
            },
            NodeKind::Action(call) | NodeKind::Condition(call) => {
                self.incoming.entry(id).or_default().join(input.clone());
                let label = call_label(&call.name, &call.args);
                let (success, failure) = match self.actions.get(&call.name) {
                    Some(def) => {
                        let bind = binder(def, &call.args);
                        let bind: &Bind = &bind;
                        let env = self.env;
                        let on_failure = def.on_failure.as_deref();
                        (
                            input.flat_map(|s| vec![apply_all(env, &def.effects, s, bind)]),
                            input.flat_map(|s| {
                                vec![after_failure(
                                    env,
                                    &def.effects,
                                    on_failure,
                                    &label,
                                    s,
                                    bind,
                                )]
                            }),
                        )
                    }
                    None => (input.clone(), input.clone()),
                };
                leaf(
                    input,
                    success.with_step(&format!("{label} succeeded")),
                    failure.with_step(&format!("{label} failed")),
                )
            }
            NodeKind::Wait { duration } => match duration {
                Count::Unbounded => leaf(input, States::new(), States::new()),
                _ => leaf(input, input.clone(), States::new()),
            },
            NodeKind::Branch { reference } => self.branch(id, reference, input),
            NodeKind::Sequence | NodeKind::Selector => {
                let seq = matches!(kind, NodeKind::Sequence);
                let mut cur = input.clone();
                let mut out = Outcome {
                    seen: input.clone(),
                    ..Outcome::default()
                };
                for &c in &children {
                    if cur.is_empty() {
                        break;
                    }
                    let o = self.run(c, &cur);
                    out.seen.join(o.seen);
                    if seq {
                        out.failure.join(o.failure);
                        cur = o.success;
                    } else {
                        out.success.join(o.success);
                        cur = o.failure;
                    }
                }
                if seq {
                    out.success = cur;
                } else {
                    out.failure = cur;
                }
                out
            }
            NodeKind::Parallel | NodeKind::Race | NodeKind::All => {
                self.concurrent(&kind, &children, input)
            }
            NodeKind::Lotto { .. } => {
                let mut out = Outcome {
                    seen: input.clone(),
                    ..Outcome::default()
                };
                for &c in &children {
                    let o = self.run(c, input);
                    out.success.join(o.success);
                    out.failure.join(o.failure);
                    out.seen.join(o.seen);
                }
                out
            }
            NodeKind::Retry { attempts } => match children.first() {
                Some(&c) => self.retry(c, *attempts, input),
                None => leaf(input, States::new(), input.clone()),
            },
            NodeKind::Repeat { iterations } => match children.first() {
                Some(&c) => self.repeat(c, *iterations, input),
                None => leaf(input, input.clone(), States::new()),
            },
            NodeKind::Flip | NodeKind::Succeed | NodeKind::Fail => {
                let o = match children.first() {
                    Some(&c) => self.run(c, input),
                    None => leaf(input, input.clone(), States::new()),
                };
                match kind {
                    NodeKind::Flip => Outcome {
                        success: o.failure,
                        failure: o.success,
                        seen: o.seen,
                    },
                    NodeKind::Succeed => {
                        let mut s = o.success;
                        s.join(o.failure);
                        Outcome {
                            success: s,
                            failure: States::new(),
                            seen: o.seen,
                        }
                    }
                    _ => {
                        let mut f = o.success;
                        f.join(o.failure);
                        Outcome {
                            success: States::new(),
                            failure: f,
                            seen: o.seen,
                        }
                    }
                }
            }
        };
        // A guard can abort the node at any moment: it then resolves failed (or succeeded with
        // `then succeed`) in any state seen while it ran.
        let attrs = &self.tree.node(id).attrs;
        for g in [&attrs.while_, &attrs.until].into_iter().flatten() {
            let aborted = out.seen.clone().with_step(&format!(
                "guard {} aborted {}",
                g.call.name,
                kind.label()
            ));
            if g.succeed_on_abort {
                out.success.join(aborted);
            } else {
                out.failure.join(aborted);
            }
        }
        out
    }

    fn branch(&mut self, id: NodeId, reference: &str, input: &States) -> Outcome {
        let Some(root) = self.tree.named_root(reference) else {
            // Reported by the static checks; treat the missing subtree as doing nothing either way.
            return leaf(input, input.clone(), input.clone());
        };
        if self.stack.iter().any(|r| r == reference) {
            let mut chain = self.stack.clone();
            chain.push(reference.to_string());
            let f = finding_at(
                self.tree,
                id,
                Severity::Error,
                format!(
                    "branch [{reference}]: circular reference {}",
                    chain.join(" => ")
                ),
                Vec::new(),
            );
            if !self.findings.contains(&f) {
                self.findings.push(f);
            }
            return leaf(input, input.clone(), input.clone());
        }
        self.stack.push(reference.to_string());
        let o = self.run(root, input);
        self.stack.pop();
        o
    }

    fn retry(&mut self, child: NodeId, attempts: Count, input: &States) -> Outcome {
        let (cap, bounded) = match attempts {
            Count::Unbounded => (MAX_ITERATIONS, false),
            Count::Exactly(n) => (n.clamp(1, MAX_ITERATIONS), true),
            Count::Range(_, b) => (b.clamp(1, MAX_ITERATIONS), true),
        };
        let fewest = match attempts {
            Count::Range(a, _) => a.clamp(1, cap),
            _ => cap,
        };
        let mut out = Outcome {
            seen: input.clone(),
            ..Outcome::default()
        };
        let mut visited: BTreeSet<_> = input.iter().map(|(s, _)| s.clone()).collect();
        let mut delta = input.clone();
        for _ in 0..cap {
            let o = self.run(child, &delta);
            out.success.join(o.success);
            out.seen.join(o.seen);
            let mut next = States::new();
            for (s, p) in o.failure.iter() {
                if visited.insert(s.clone()) {
                    let mut p = p.clone();
                    p.push("retry".into());
                    next.insert(s.clone(), p);
                }
            }
            if next.is_empty() {
                break;
            }
            delta = next;
        }
        if bounded {
            // The retry fails only when its last attempt fails: the states after that many failed
            // attempts, with paths that go through every one of them.
            out.failure = self.all_attempts(child, input, fewest, cap, "retry", false);
        }
        out
    }

    fn repeat(&mut self, child: NodeId, iterations: Count, input: &States) -> Outcome {
        let (cap, bounded, min0) = match iterations {
            Count::Unbounded => (MAX_ITERATIONS, false, false),
            Count::Exactly(n) => (n.clamp(1, MAX_ITERATIONS), true, n == 0),
            Count::Range(a, b) => (b.clamp(1, MAX_ITERATIONS), true, a == 0),
        };
        let fewest = match iterations {
            Count::Range(a, _) => a.clamp(1, cap),
            _ => cap,
        };
        let mut out = Outcome {
            seen: input.clone(),
            ..Outcome::default()
        };
        if min0 {
            out.success.join(input.clone());
        }
        let mut visited: BTreeSet<_> = input.iter().map(|(s, _)| s.clone()).collect();
        let mut delta = input.clone();
        for _ in 0..cap {
            let o = self.run(child, &delta);
            out.failure.join(o.failure);
            out.seen.join(o.seen);
            let mut next = States::new();
            for (s, p) in o.success.iter() {
                if visited.insert(s.clone()) {
                    let mut p = p.clone();
                    p.push("repeat".into());
                    next.insert(s.clone(), p);
                }
            }
            if next.is_empty() {
                break;
            }
            delta = next;
        }
        if bounded && iterations != Count::Exactly(0) {
            // The repeat succeeds only when its last iteration succeeds (`repeat [0]` at once).
            out.success
                .join(self.all_attempts(child, input, fewest, cap, "repeat", true));
        }
        out
    }

    /// The states after `k` runs of `child` that all ended the same way (failed for a retry, `succeeded` for
    /// a repeat), for every `k` from `fewest` to `most`, each with a path through all `k` runs (`marker`
    /// between them), as an executor takes them.
    ///
    /// The sets of states after 1, 2, ... runs are worked out until one repeats the one before (the state
    /// space is small, so that comes soon); from there every further run gives the same states, and a
    /// path through more runs is pieced together from one run of `child` per state.
    fn all_attempts(
        &mut self,
        child: NodeId,
        input: &States,
        fewest: u64,
        most: u64,
        marker: &str,
        succeeded: bool,
    ) -> States {
        let pick = |o: Outcome| if succeeded { o.success } else { o.failure };
        let states = |x: &States| x.iter().map(|(s, _)| s.clone()).collect::<BTreeSet<_>>();
        let mut out = States::new();
        let mut history = vec![states(input)];
        let mut cur = input.clone();
        let mut k = 0;
        while k < most {
            let start = if k == 0 {
                cur.clone()
            } else {
                cur.clone().with_step(marker)
            };
            let next = pick(self.run(child, &start));
            k += 1;
            if next.is_empty() {
                break;
            }
            let set = states(&next);
            if history.last() == Some(&set) {
                // Stable: the states after k runs are those after any number of runs from k on.
                let want = fewest.max(k);
                out.join(self.more_runs(child, next, want - k, marker, succeeded));
                break;
            }
            if k >= fewest {
                out.join(next.clone());
            }
            if history.contains(&set) {
                // The sets cycle (rare): the paths found so far must do.
                break;
            }
            history.push(set);
            cur = next;
        }
        out
    }

    /// `stable` (states after some number of runs, each a state after one more run from another of them)
    /// with every path extended by `more` runs of `child`.
    fn more_runs(
        &mut self,
        child: NodeId,
        stable: States,
        more: u64,
        marker: &str,
        succeeded: bool,
    ) -> States {
        /// Paths longer than this are not made: a witness that long helps no one (and loops nested in loops
        /// would multiply them).
        const LONGEST: usize = 10_000;
        if more == 0 {
            return stable;
        }
        // For each state, one state it follows from in one run, and that run's steps.
        let mut from: HashMap<super::state::Sym, (super::state::Sym, Vec<String>)> = HashMap::new();
        for (s, p) in stable.iter() {
            // From the state with its own path, so that what the run records for the leaves (and any
            // finding) has a real path too; the run's steps are what follows that path.
            let mut start = States::new();
            start.insert(s.clone(), p.clone());
            let o = self.run(child, &start.with_step(marker));
            let reached = if succeeded { o.success } else { o.failure };
            for (t, q) in reached.iter() {
                let steps = &q[p.len().min(q.len())..];
                let shorter = from.get(t).is_none_or(|(_, r)| steps.len() < r.len());
                if shorter {
                    from.insert(t.clone(), (s.clone(), steps.to_vec()));
                }
            }
        }
        let mut out = States::new();
        for (t, path) in stable.iter() {
            let mut runs: Vec<&Vec<String>> = Vec::new();
            let mut at = t;
            let mut len = path.len();
            for _ in 0..more {
                let Some((s, steps)) = from.get(at) else {
                    break;
                };
                len += steps.len();
                if len > LONGEST {
                    break;
                }
                runs.push(steps);
                at = s;
            }
            let first = stable
                .iter()
                .find(|(s, _)| *s == at)
                .map(|(_, p)| p.clone())
                .unwrap_or_else(|| path.clone());
            let mut full = first;
            for steps in runs.iter().rev() {
                full.extend(steps.iter().cloned());
            }
            out.insert(t.clone(), full);
        }
        out
    }

    /// parallel, race and all: children run at the same time, so each may start in any state the others
    /// can produce while running. The input is grown to a fixed point under every child's observable
    /// states, then each child is run from it.
    fn concurrent(&mut self, kind: &NodeKind, children: &[NodeId], input: &States) -> Outcome {
        let mut x = input.clone();
        for _ in 0..MAX_ITERATIONS {
            let mut grown = x.clone();
            for &c in children {
                grown.join(self.run(c, &x).seen);
            }
            if grown.len() == x.len() {
                break;
            }
            x = grown;
        }
        let outs: Vec<Outcome> = children.iter().map(|&c| self.run(c, &x)).collect();
        let mut out = Outcome {
            seen: x,
            ..Outcome::default()
        };
        let all_can_succeed = outs.iter().all(|o| !o.success.is_empty());
        let all_can_fail = outs.iter().all(|o| !o.failure.is_empty());
        let (succeed, fail) = match kind {
            NodeKind::Parallel => (all_can_succeed, true),
            NodeKind::Race => (true, all_can_fail),
            _ => (true, all_can_fail),
        };
        for o in outs {
            if succeed {
                out.success.join(o.success);
            }
            if fail {
                out.failure.join(o.failure);
            }
            out.seen.join(o.seen);
        }
        out
    }
}

fn leaf(input: &States, success: States, failure: States) -> Outcome {
    let mut seen = input.clone();
    seen.join(success.clone());
    seen.join(failure.clone());
    Outcome {
        success,
        failure,
        seen,
    }
}

/// The initial open/closed state of assets: from the simulation (`open`) and from relations such as
/// `"oven": ["(closed)oven"]`.
pub(crate) fn initial_open(env: &Environment) -> std::collections::BTreeMap<String, bool> {
    use crate::scene::ObjectState;
    let mut m = std::collections::BTreeMap::new();
    if let Some(rels) = &env.asset_object_relations {
        for (asset, e) in rels.iter() {
            for r in e.valid().into_iter().flatten().filter_map(Entry::valid) {
                if env.is_asset(&r.object) || r.object == asset {
                    match r.state {
                        Some(ObjectState::Open) => {
                            m.insert(r.object.clone(), true);
                        }
                        Some(ObjectState::Closed) => {
                            m.insert(r.object.clone(), false);
                        }
                        _ => {}
                    }
                }
            }
        }
    }
    if let Some(assets) = env.sim().and_then(|s| s.assets.as_ref()) {
        for (name, b) in assets.iter() {
            if let Some(open) = b.valid().and_then(|b| b.open) {
                m.insert(name.to_string(), open);
            }
        }
    }
    m
}
