//! The executor: ticks an expanded tree with Mistreevous 4.3.1 semantics.
//!
//! Each node's update follows Mistreevous's `Node.update`: skip if resolved; evaluate the guard path
//! (guards of the node and its ancestors, outermost first, `while` before `until`); call `entry` if the node
//! was `Ready`; call `step`; run the node's own update; call `exit` if it resolved. A failing guard unwinds to
//! the node that carries it, which aborts its running subtree (exit callbacks with `aborted = true`, deepest
//! first) and resolves `Failed`, or `Succeeded` with `then succeed`.

use super::event::{Event, StepError, StepReport};
use super::instance::{expand, BuildError, Instance, InstanceId};
use super::leaves::{Callback, LeafCtx, LeafStatus, Leaves};
use super::rng::Random;
use super::state::State;
use super::trace::{TraceHeader, TraceInstance};
use crate::tree::{Count, NodeId, NodeKind, Tree};

/// Settings for an [`Executor`], the counterpart of Mistreevous's `BehaviourTree` options.
#[derive(Debug, Default)]
pub struct Options {
    /// Where lotto draws and `[min, max]` ranges take their random numbers from (Mistreevous's `random`).
    pub random: Random,
}

impl Options {
    /// Options using the built-in generator with `seed`.
    pub fn seeded(seed: u64) -> Self {
        Options {
            random: Random::seeded(seed),
        }
    }
}

/// What a node's own update does; a copy of the kind without its data, so updates can borrow freely.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Op {
    Root,
    Sequence,
    Selector,
    Parallel,
    Race,
    All,
    Lotto,
    Repeat,
    Retry,
    Flip,
    Succeed,
    Fail,
    Action,
    Condition,
    Wait,
}

impl Op {
    fn of(kind: &NodeKind) -> Op {
        match kind {
            NodeKind::Root { .. } => Op::Root,
            NodeKind::Sequence => Op::Sequence,
            NodeKind::Selector => Op::Selector,
            NodeKind::Parallel => Op::Parallel,
            NodeKind::Race => Op::Race,
            NodeKind::All => Op::All,
            NodeKind::Lotto { .. } => Op::Lotto,
            NodeKind::Repeat { .. } => Op::Repeat,
            NodeKind::Retry { .. } => Op::Retry,
            NodeKind::Flip => Op::Flip,
            NodeKind::Succeed => Op::Succeed,
            NodeKind::Fail => Op::Fail,
            NodeKind::Action(_) => Op::Action,
            NodeKind::Condition(_) => Op::Condition,
            NodeKind::Wait { .. } => Op::Wait,
            // Branches never become instances.
            NodeKind::Branch { .. } => Op::Root,
        }
    }
}

/// Per-instance working data of repeat, retry, wait and lotto nodes.
#[derive(Debug, Clone, Copy, Default)]
struct Work {
    /// Repeat/retry: the target count for this run (`None`: forever). Kept as a JavaScript number.
    target: Option<f64>,
    /// Repeat/retry: iterations or attempts made.
    count: u64,
    /// Wait: the total duration in milliseconds (`None`: forever).
    total: Option<f64>,
    /// Wait: milliseconds waited so far.
    waited: f64,
    /// Lotto: the child drawn when it started.
    selected: Option<usize>,
    /// Wait: the last step whose delta time was added, so a resumed step does not add it twice.
    credited: u64,
}

/// Why an update stopped early: a guard failed (unwinds to the node that carries it) or an error.
enum Interrupt {
    Guard {
        source: u32,
        succeed: bool,
    },
    // Boxed so that an update's `Result` stays two words (errors are rare; every update returns one).
    Error(Box<StepError>),
    /// A condition or guard cannot be answered yet ([`Leaves::condition_ready`]): the step stops here and
    /// the next call to [`Executor::step`] resumes it.
    Suspend,
}

/// Runs a tree step by step with Mistreevous 4.3.1 semantics; see the [module docs](super).
///
/// The executor owns an expanded copy of the tree (it does not borrow the [`Tree`]), the state of every
/// instance, the random source and the step counter. It never blocks and never reads a clock: leaves answer
/// at once and time comes from [`Leaves::delta_time`].
#[derive(Debug)]
pub struct Executor {
    instances: Vec<Instance>,
    ops: Vec<Op>,
    // Compact copies of what every update reads, so a step does not walk the (large) instances:
    /// The tree node of each instance.
    node_of: Vec<NodeId>,
    /// Each instance's children are `kids[kid_start[i]..kid_start[i + 1]]`.
    kid_start: Vec<u32>,
    kids: Vec<u32>,
    /// Each instance's subtree is `i..subtree_end[i]` (instances are numbered in pre-order).
    subtree_end: Vec<u32>,
    /// Per instance: which of guards ([`HAS_GUARDS`]) and callbacks it has to look at.
    flags: Vec<u8>,
    guard_paths: Vec<Vec<usize>>,
    by_node: Vec<Vec<InstanceId>>,
    states: Vec<State>,
    work: Vec<Work>,
    random: Random,
    tick: u64,
    stamp: u64,
    events: Vec<Event>,
    /// The last step stopped at a condition that could not be answered yet; the next step resumes it.
    suspended: bool,
}

/// [`Executor::flags`]: the instance or one of its ancestors carries a guard.
const HAS_GUARDS: u8 = 1;
/// [`Executor::flags`]: the instance has an `entry` callback.
const HAS_ENTRY: u8 = 2;
/// [`Executor::flags`]: the instance has a `step` callback.
const HAS_STEP: u8 = 4;
/// [`Executor::flags`]: the instance has an `exit` callback.
const HAS_EXIT: u8 = 8;

fn err(i: usize, message: String) -> Interrupt {
    Interrupt::Error(Box::new(StepError {
        instance: Some(InstanceId(i as u32)),
        message,
    }))
}

fn draw_count(c: Count, random: &mut Random) -> Option<f64> {
    match c {
        Count::Unbounded => None,
        Count::Exactly(n) => Some(n as f64),
        Count::Range(min, max) => {
            let (min, max) = (min as f64, max as f64);
            Some((random.next_f64() * (max - min + 1.0) + min).floor())
        }
    }
}

impl Executor {
    /// Checks `tree` as Mistreevous does when it builds a tree (one unnamed main root, unique root names,
    /// child counts, lotto weights, branch references from the main root resolving without cycles) and expands
    /// branches into instances. All instances start `Ready`.
    pub fn new(tree: &Tree, options: Options) -> Result<Executor, BuildError> {
        let instances = expand(tree)?;
        let n = instances.len();
        let ops = instances.iter().map(|i| Op::of(&i.kind)).collect();
        let mut guard_paths: Vec<Vec<usize>> = Vec::with_capacity(n);
        for (i, inst) in instances.iter().enumerate() {
            let mut path = match inst.parent {
                Some(p) => guard_paths[p.index()].clone(),
                None => Vec::new(),
            };
            if inst.attrs.while_.is_some() || inst.attrs.until.is_some() {
                path.push(i);
            }
            guard_paths.push(path);
        }
        let node_of = instances.iter().map(|i| i.node).collect();
        let mut kid_start = Vec::with_capacity(n + 1);
        let mut kids = Vec::with_capacity(n.saturating_sub(1));
        for inst in &instances {
            kid_start.push(kids.len() as u32);
            kids.extend(inst.children.iter().map(|c| c.0));
        }
        kid_start.push(kids.len() as u32);
        let mut subtree_end = vec![0u32; n];
        for i in (0..n).rev() {
            subtree_end[i] = match instances[i].children.last() {
                Some(c) => subtree_end[c.index()],
                None => i as u32 + 1,
            };
        }
        let flags = instances
            .iter()
            .zip(&guard_paths)
            .map(|(inst, path)| {
                let a = &inst.attrs;
                let mut f = 0;
                if !path.is_empty() {
                    f |= HAS_GUARDS;
                }
                if a.entry.is_some() {
                    f |= HAS_ENTRY;
                }
                if a.step.is_some() {
                    f |= HAS_STEP;
                }
                if a.exit.is_some() {
                    f |= HAS_EXIT;
                }
                f
            })
            .collect();
        let mut by_node = vec![Vec::new(); tree.id_bound()];
        for (i, inst) in instances.iter().enumerate() {
            for &b in &inst.branches {
                by_node[b.0 as usize].push(InstanceId(i as u32));
            }
            by_node[inst.node.0 as usize].push(InstanceId(i as u32));
        }
        Ok(Executor {
            instances,
            ops,
            node_of,
            kid_start,
            kids,
            subtree_end,
            flags,
            guard_paths,
            by_node,
            states: vec![State::Ready; n],
            work: vec![Work::default(); n],
            random: options.random,
            tick: 0,
            stamp: 0,
            events: Vec::new(),
            suspended: false,
        })
    }

    /// Ticks the tree once, like Mistreevous's `BehaviourTree.step()`: a resolved tree is reset first, then
    /// the root is updated. Returns every state change of the step, and the error if an agent call failed.
    ///
    /// When a leaf says a condition cannot be answered yet ([`Leaves::condition_ready`] is false), the step
    /// stops at that node with [`StepReport::suspended`] set, and the next call resumes the same step: same
    /// tick number, no reset, nodes resolved before the stop keep their results, waits do not count the
    /// step's time twice.
    pub fn step(&mut self, leaves: &mut dyn Leaves) -> StepReport {
        if !std::mem::take(&mut self.suspended) {
            self.tick += 1;
            self.stamp = self.tick;
            if self.states[0].is_resolved() {
                self.reset_node(0, leaves);
            }
        }
        let error = match self.update(0, leaves) {
            Ok(()) => None,
            Err(Interrupt::Suspend) => {
                self.suspended = true;
                None
            }
            Err(Interrupt::Error(e)) => Some(*e),
            Err(Interrupt::Guard { source, .. }) => Some(StepError {
                instance: Some(InstanceId(source)),
                message: "a guard failure was not handled by its node".into(),
            }),
        };
        StepReport {
            tick: self.tick,
            root: self.states[0],
            events: self.take_events(),
            error,
            suspended: self.suspended,
        }
    }

    /// Whether the last step stopped at a condition that could not be answered yet (the next
    /// [`Executor::step`] resumes it).
    pub fn is_suspended(&self) -> bool {
        self.suspended
    }

    /// Resets every instance to `Ready`, like Mistreevous's `BehaviourTree.reset()` (no exit callbacks);
    /// running actions are told through [`Leaves::abort`]. The returned events carry the tick of the next
    /// step, so a trace's snapshot of the last step stays what that step left.
    pub fn reset(&mut self, leaves: &mut dyn Leaves) -> Vec<Event> {
        self.suspended = false;
        self.stamp = self.tick + 1;
        self.reset_node(0, leaves);
        self.take_events()
    }

    /// The events recorded so far; the next batch starts with room for as many (steps tend to repeat).
    fn take_events(&mut self) -> Vec<Event> {
        let room = self.events.len();
        std::mem::replace(&mut self.events, Vec::with_capacity(room))
    }

    /// The number of steps taken so far (the tick of the last step).
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// The main root's state, like `BehaviourTree.getState()`.
    pub fn root_state(&self) -> State {
        self.states[0]
    }

    /// Whether the main root is `Running`, like `BehaviourTree.isRunning()`.
    pub fn is_running(&self) -> bool {
        self.states[0] == State::Running
    }

    /// The state of one instance (panics on an id that is not from this executor).
    pub fn instance_state(&self, id: InstanceId) -> State {
        self.states[id.index()]
    }

    /// The states of all instances, indexed by [`InstanceId`] (pre-order, as `getTreeNodeDetails()`).
    pub fn states(&self) -> &[State] {
        &self.states
    }

    /// The state shown for a tree node: that of its first instance in pre-order. A branch node shows the
    /// instance that stands in for it; a named root node, or a node no branch reaches, has none.
    pub fn state(&self, node: NodeId) -> Option<State> {
        self.instances_of(node)
            .first()
            .map(|&i| self.states[i.index()])
    }

    /// The instances of a tree node in pre-order (for a branch node: the instance standing in for it).
    pub fn instances_of(&self, node: NodeId) -> &[InstanceId] {
        self.by_node
            .get(node.0 as usize)
            .map(Vec::as_slice)
            .unwrap_or(&[])
    }

    /// All instances in pre-order; instance 0 is the main root.
    pub fn instances(&self) -> &[Instance] {
        &self.instances
    }

    /// One instance (panics on an id that is not from this executor).
    pub fn instance(&self, id: InstanceId) -> &Instance {
        &self.instances[id.index()]
    }

    /// A header describing this executor's instances (and seed), to start a [`super::Trace`].
    pub fn trace_header(&self) -> TraceHeader {
        TraceHeader {
            version: TraceHeader::VERSION,
            tree_hash: None,
            seed: self.random.seed(),
            instances: self
                .instances
                .iter()
                .map(|i| TraceInstance {
                    node: i.node,
                    parent: i.parent,
                    branches: i.branches.clone(),
                    label: i.kind.label(),
                })
                .collect(),
        }
    }

    fn ctx(&self, i: usize, first: bool) -> LeafCtx {
        LeafCtx {
            tick: self.tick,
            instance: InstanceId(i as u32),
            node: self.node_of[i],
            first,
        }
    }

    /// Sets an instance's state, recording the change (the hottest path of a step: every update and reset).
    #[inline(always)]
    fn set_state(&mut self, i: usize, to: State) {
        let from = self.states[i];
        if from != to {
            self.states[i] = to;
            self.push_event(i, from, to, None);
        }
    }

    fn set_state_with_reason(&mut self, i: usize, to: State, reason: Option<String>) {
        let from = self.states[i];
        self.states[i] = to;
        if from != to {
            self.push_event(i, from, to, reason);
        }
    }

    #[inline(always)]
    fn push_event(&mut self, i: usize, from: State, to: State, reason: Option<String>) {
        self.events.push(Event {
            tick: self.stamp,
            instance: InstanceId(i as u32),
            node: self.node_of[i],
            from,
            to,
            reason,
        });
    }

    #[inline]
    fn child(&self, i: usize, k: usize) -> usize {
        self.kids[self.kid_start[i] as usize + k] as usize
    }

    #[inline]
    fn n_children(&self, i: usize) -> usize {
        (self.kid_start[i + 1] - self.kid_start[i]) as usize
    }

    #[inline]
    fn active(&self, i: usize) -> bool {
        matches!(self.states[i], State::Ready | State::Running)
    }

    /// `Node.update`, with the guard-failure catch of the node that carries the guard.
    #[inline]
    fn update(&mut self, i: usize, lv: &mut dyn Leaves) -> Result<(), Interrupt> {
        if self.states[i].is_resolved() {
            return Ok(());
        }
        if self.flags[i] != 0 {
            return self.update_with_attributes(i, lv);
        }
        // No guard on the path and no callbacks: only the node's own update, and no guard failure can
        // unwind to this node (it carries no guard). Leaves, most of a tree, go straight to their update.
        match self.ops[i] {
            Op::Action => self.update_action(i, lv),
            Op::Condition => self.update_condition(i, lv),
            _ => self.on_update(i, lv),
        }
    }

    // Kept out of line so that `update`, run for every node, stays a small function.
    #[inline(never)]
    fn update_with_attributes(&mut self, i: usize, lv: &mut dyn Leaves) -> Result<(), Interrupt> {
        match self.update_guarded(i, lv) {
            Err(Interrupt::Guard { source, succeed }) if source as usize == i => {
                self.abort(i, lv)?;
                let to = if succeed {
                    State::Succeeded
                } else {
                    State::Failed
                };
                self.set_state(i, to);
                Ok(())
            }
            r => r,
        }
    }

    fn update_guarded(&mut self, i: usize, lv: &mut dyn Leaves) -> Result<(), Interrupt> {
        let flags = self.flags[i];
        if flags & HAS_GUARDS != 0 {
            self.evaluate_guards(i, lv)?;
        }
        if flags & HAS_ENTRY != 0 && self.states[i] == State::Ready {
            self.callback(i, Callback::Entry, lv)?;
        }
        if flags & HAS_STEP != 0 {
            self.callback(i, Callback::Step, lv)?;
        }
        self.on_update(i, lv)?;
        if flags & HAS_EXIT != 0 && self.states[i].is_resolved() {
            let succeeded = self.states[i] == State::Succeeded;
            self.callback(
                i,
                Callback::Exit {
                    succeeded,
                    aborted: false,
                },
                lv,
            )?;
        }
        Ok(())
    }

    fn evaluate_guards(&self, i: usize, lv: &mut dyn Leaves) -> Result<(), Interrupt> {
        for &g in &self.guard_paths[i] {
            let attrs = &self.instances[g].attrs;
            for (guard, until) in [(&attrs.while_, false), (&attrs.until, true)] {
                let Some(guard) = guard else { continue };
                if !lv.condition_ready(&self.ctx(g, false), &guard.call) {
                    return Err(Interrupt::Suspend);
                }
                let value = lv.guard(&self.ctx(g, false), &guard.call).map_err(|m| {
                    err(
                        g,
                        format!("guard condition function '{}' threw: {m}", guard.call.name),
                    )
                })?;
                if value == until {
                    return Err(Interrupt::Guard {
                        source: g as u32,
                        succeed: guard.succeed_on_abort,
                    });
                }
            }
        }
        Ok(())
    }

    fn callback(&self, i: usize, kind: Callback, lv: &mut dyn Leaves) -> Result<(), Interrupt> {
        let attrs = &self.instances[i].attrs;
        let (call, what) = match kind {
            Callback::Entry => (&attrs.entry, "entry"),
            Callback::Step => (&attrs.step, "step"),
            Callback::Exit { .. } => (&attrs.exit, "exit"),
        };
        let Some(call) = call else { return Ok(()) };
        lv.callback(&self.ctx(i, false), kind, call)
            .map_err(|m| err(i, format!("{what} function '{}' threw: {m}", call.name)))
    }

    /// `abort`: only a running node is aborted; children first, then the reset, then `exit(aborted)`.
    fn abort(&mut self, i: usize, lv: &mut dyn Leaves) -> Result<(), Interrupt> {
        if self.states[i] != State::Running {
            return Ok(());
        }
        for k in 0..self.n_children(i) {
            let c = self.child(i, k);
            self.abort(c, lv)?;
        }
        self.reset_node(i, lv);
        self.callback(
            i,
            Callback::Exit {
                succeeded: false,
                aborted: true,
            },
            lv,
        )
    }

    /// `reset`: the node, then its children, back to `Ready`; a running action is told to stop.
    ///
    /// Instances are numbered in pre-order, so the subtree is the range `i..subtree_end[i]`, and walking it
    /// in order visits nodes exactly as the recursive reset does (a node, then its children in order).
    fn reset_node(&mut self, i: usize, lv: &mut dyn Leaves) {
        let end = self.subtree_end[i] as usize;
        // Borrow the tables once (the loop would otherwise reload them after every event it records).
        let Executor {
            instances,
            ops,
            node_of,
            states,
            work,
            events,
            tick,
            stamp,
            ..
        } = self;
        let (ops, node_of) = (&ops[i..end], &node_of[i..end]);
        for (k, state) in states[i..end].iter_mut().enumerate() {
            let was = *state;
            if was != State::Ready {
                *state = State::Ready;
                events.push(Event {
                    tick: *stamp,
                    instance: InstanceId((i + k) as u32),
                    node: node_of[k],
                    from: was,
                    to: State::Ready,
                    reason: None,
                });
                if was == State::Running && ops[k] == Op::Action {
                    if let NodeKind::Action(call) = &instances[i + k].kind {
                        let ctx = LeafCtx {
                            tick: *tick,
                            instance: InstanceId((i + k) as u32),
                            node: node_of[k],
                            first: false,
                        };
                        lv.abort(&ctx, call);
                    }
                }
            }
            // Only repeat and retry nodes keep a count (and their working data is a cache line each).
            if matches!(ops[k], Op::Repeat | Op::Retry) {
                work[i + k].count = 0;
            }
        }
    }

    fn on_update(&mut self, i: usize, lv: &mut dyn Leaves) -> Result<(), Interrupt> {
        match self.ops[i] {
            Op::Root => {
                let c = self.child(i, 0);
                if self.active(c) {
                    self.update(c, lv)?;
                }
                self.set_state(i, self.states[c]);
            }
            Op::Flip | Op::Succeed | Op::Fail => {
                let c = self.child(i, 0);
                if self.active(c) {
                    self.update(c, lv)?;
                }
                let to = match (self.ops[i], self.states[c]) {
                    (_, State::Running) => State::Running,
                    (_, State::Ready) => State::Ready,
                    (Op::Flip, State::Succeeded) => State::Failed,
                    (Op::Flip, _) => State::Succeeded,
                    (Op::Succeed, _) => State::Succeeded,
                    _ => State::Failed,
                };
                self.set_state(i, to);
            }
            Op::Sequence | Op::Selector => self.update_ordered(i, lv)?,
            Op::Parallel | Op::Race | Op::All => self.update_concurrent(i, lv)?,
            Op::Lotto => self.update_lotto(i, lv)?,
            Op::Repeat | Op::Retry => self.update_loop(i, lv)?,
            Op::Action => self.update_action(i, lv)?,
            Op::Condition => self.update_condition(i, lv)?,
            Op::Wait => self.update_wait(i, lv)?,
        }
        Ok(())
    }

    #[inline(never)]
    fn update_condition(&mut self, i: usize, lv: &mut dyn Leaves) -> Result<(), Interrupt> {
        let NodeKind::Condition(call) = &self.instances[i].kind else {
            return Ok(());
        };
        if !lv.condition_ready(&self.ctx(i, true), call) {
            return Err(Interrupt::Suspend);
        }
        let ok = lv
            .condition(&self.ctx(i, true), call)
            .map_err(|m| err(i, format!("condition function '{}' threw: {m}", call.name)))?;
        let to = if ok { State::Succeeded } else { State::Failed };
        self.set_state(i, to);
        Ok(())
    }

    /// Sequence and selector: children in order, skipping resolved ones; a running child stops the step.
    fn update_ordered(&mut self, i: usize, lv: &mut dyn Leaves) -> Result<(), Interrupt> {
        let (first, n) = (self.kid_start[i] as usize, self.n_children(i));
        let (go_on, stop) = if self.ops[i] == Op::Sequence {
            (State::Succeeded, State::Failed)
        } else {
            (State::Failed, State::Succeeded)
        };
        for k in 0..n {
            let c = self.kids[first + k] as usize;
            if self.active(c) {
                self.update(c, lv)?;
            }
            match self.states[c] {
                s if s == go_on => {
                    if k == n - 1 {
                        self.set_state(i, go_on);
                        return Ok(());
                    }
                }
                s if s == stop => {
                    self.set_state(i, stop);
                    return Ok(());
                }
                State::Running => {
                    self.set_state(i, State::Running);
                    return Ok(());
                }
                _ => return Err(err(i, "child node was not in an expected state.".into())),
            }
        }
        Ok(())
    }

    /// Parallel, race and all: every unresolved child is updated each step.
    fn update_concurrent(&mut self, i: usize, lv: &mut dyn Leaves) -> Result<(), Interrupt> {
        let (first, n) = (self.kid_start[i] as usize, self.n_children(i));
        for k in first..first + n {
            let c = self.kids[k] as usize;
            if self.active(c) {
                self.update(c, lv)?;
            }
        }
        let (mut succeeded, mut failed) = (0, 0);
        for &c in &self.kids[first..first + n] {
            match self.states[c as usize] {
                State::Succeeded => succeeded += 1,
                State::Failed => failed += 1,
                _ => {}
            }
        }
        let decided = match self.ops[i] {
            Op::Parallel if failed > 0 => Some((State::Failed, true)),
            Op::Parallel if succeeded == n => Some((State::Succeeded, false)),
            Op::Race if succeeded > 0 => Some((State::Succeeded, true)),
            Op::Race if failed == n => Some((State::Failed, false)),
            Op::All if succeeded + failed == n => {
                let s = if succeeded > 0 {
                    State::Succeeded
                } else {
                    State::Failed
                };
                Some((s, false))
            }
            _ => None,
        };
        match decided {
            Some((to, abort_running)) => {
                self.set_state(i, to);
                if abort_running {
                    for k in 0..n {
                        let c = self.child(i, k);
                        if self.states[c] == State::Running {
                            self.abort(c, lv)?;
                        }
                    }
                }
            }
            None => self.set_state(i, State::Running),
        }
        Ok(())
    }

    /// Lotto: draws a child when it starts (weight 0 counts as 1, as in Mistreevous) and mirrors it.
    fn update_lotto(&mut self, i: usize, lv: &mut dyn Leaves) -> Result<(), Interrupt> {
        if self.states[i] == State::Ready {
            let n = self.n_children(i);
            let tickets: Vec<u64> = (0..n)
                .map(|k| match &self.instances[i].kind {
                    NodeKind::Lotto { weights: Some(w) } => {
                        w.get(k).copied().filter(|&w| w != 0).unwrap_or(1)
                    }
                    _ => 1,
                })
                .collect();
            let r = self.random.next_f64();
            if !(0.0..1.0).contains(&r) {
                return Err(err(
                    i,
                    "the 'random' function provided did not return a number between 0 (inclusive) and 1"
                        .into(),
                ));
            }
            let total: f64 = tickets.iter().map(|&t| t as f64).sum();
            let mut pick = (r * total).floor() as u64;
            let mut selected = n - 1;
            for (k, &t) in tickets.iter().enumerate() {
                if pick < t {
                    selected = k;
                    break;
                }
                pick -= t;
            }
            self.work[i].selected = Some(self.child(i, selected));
        }
        let Some(c) = self.work[i].selected else {
            return Err(err(
                i,
                "failed to update lotto node as it has no active child".into(),
            ));
        };
        if self.active(c) {
            self.update(c, lv)?;
        }
        self.set_state(i, self.states[c]);
        Ok(())
    }

    /// Repeat and retry: at most one run of the child per step.
    fn update_loop(&mut self, i: usize, lv: &mut dyn Leaves) -> Result<(), Interrupt> {
        let repeat = self.ops[i] == Op::Repeat;
        let (again_on, done_on) = if repeat {
            (State::Succeeded, State::Failed)
        } else {
            (State::Failed, State::Succeeded)
        };
        let c = self.child(i, 0);
        if self.states[i] == State::Ready {
            self.reset_node(c, lv);
            let count = match self.instances[i].kind {
                NodeKind::Repeat { iterations } => iterations,
                NodeKind::Retry { attempts } => attempts,
                _ => Count::Unbounded,
            };
            let target = draw_count(count, &mut self.random);
            self.work[i].count = 0;
            self.work[i].target = target;
        }
        let w = self.work[i];
        let can = w.target.is_none_or(|t| (w.count as f64) < t);
        if !can {
            self.set_state(i, done_on_exhausted(repeat));
            return Ok(());
        }
        self.set_state(i, State::Running);
        if self.states[c] == again_on {
            self.reset_node(c, lv);
        }
        self.update(c, lv)?;
        if self.states[c] == done_on {
            self.set_state(i, done_on);
        } else if self.states[c] == again_on {
            self.work[i].count += 1;
        }
        Ok(())
    }

    #[inline(never)]
    fn update_action(&mut self, i: usize, lv: &mut dyn Leaves) -> Result<(), Interrupt> {
        let first = self.states[i] == State::Ready;
        let ctx = self.ctx(i, first);
        let NodeKind::Action(call) = &self.instances[i].kind else {
            return Ok(());
        };
        let status = lv
            .action(&ctx, call)
            .map_err(|m| err(i, format!("action function '{}' threw: {m}", call.name)))?;
        match status {
            LeafStatus::Running => self.set_state(i, State::Running),
            LeafStatus::Succeeded => self.set_state(i, State::Succeeded),
            LeafStatus::Failed => self.set_state(i, State::Failed),
            LeafStatus::FailedWith(reason) => {
                self.set_state_with_reason(i, State::Failed, Some(reason))
            }
        }
        Ok(())
    }

    fn update_wait(&mut self, i: usize, lv: &mut dyn Leaves) -> Result<(), Interrupt> {
        if self.states[i] == State::Ready {
            let duration = match self.instances[i].kind {
                NodeKind::Wait { duration } => duration,
                _ => Count::Unbounded,
            };
            self.work[i].waited = 0.0;
            self.work[i].total = draw_count(duration, &mut self.random);
            self.set_state(i, State::Running);
        }
        let Some(total) = self.work[i].total else {
            return Ok(());
        };
        if self.work[i].credited == self.tick {
            // A resumed step: this wait already counted the step's time.
            return Ok(());
        }
        self.work[i].credited = self.tick;
        let dt = lv.delta_time();
        if dt.is_nan() {
            return Err(err(
                i,
                "The delta time must be a valid number and not NaN.".into(),
            ));
        }
        self.work[i].waited += dt * 1000.0;
        if self.work[i].waited >= total {
            self.set_state(i, State::Succeeded);
        }
        Ok(())
    }
}

/// What a repeat (succeeded) or retry (failed) resolves to once its count is used up.
fn done_on_exhausted(repeat: bool) -> State {
    if repeat {
        State::Succeeded
    } else {
        State::Failed
    }
}
