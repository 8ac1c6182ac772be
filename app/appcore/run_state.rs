//! A run shown in the app: the simulated run, a frame per tick for the timeline, play/pause/step, and
//! breakpoints. No egui here; the views read it.

use crate::exec::State;
use crate::sim::{Limit, Limits, PerceptionSpec, Setup, SimRun, Snapshot};
use crate::tree::{NodeId, Tree};
use std::collections::HashSet;

/// Which perception answers the visual checks in the app.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PerceptionKind {
    /// The simulator's ground truth.
    Truth,
    /// Ground truth that misjudges stained empty cups with this probability.
    Misjudging(f64),
    /// A VLM answers from the head-camera image; the run waits for each answer.
    Vlm,
    /// A person answers each visual check ("ask me"); the run waits for each answer.
    Ask,
}

impl PerceptionKind {
    /// The perception spec this choice stands for (the one factory of evaluators).
    pub fn spec(self) -> PerceptionSpec {
        match self {
            PerceptionKind::Truth => PerceptionSpec::Truth,
            PerceptionKind::Misjudging(rate) => PerceptionSpec::Misjudge(rate),
            PerceptionKind::Vlm => PerceptionSpec::Vlm(None),
            PerceptionKind::Ask => PerceptionSpec::Ask,
        }
    }
}

/// What one tick looked like, for scrubbing back to it.
#[derive(Debug, Clone)]
pub struct Frame {
    /// The tick (0 = before the first).
    pub tick: u64,
    /// Each tree node's state, by node id (`None` for nodes without an instance).
    pub states: Vec<Option<State>>,
    /// The moving parts of the world.
    pub snapshot: Snapshot,
    /// The low-level step being performed, e.g. `PickUp(cup, ...) · GRASP object=cup`.
    pub step: Option<String>,
    /// What the current step targets, for highlighting.
    pub focus: Option<String>,
}

/// A run in the app.
pub struct RunState {
    /// The simulated run.
    pub run: SimRun,
    /// One frame per tick, starting with the state before the first tick.
    pub frames: Vec<Frame>,
    /// Whether it advances by itself.
    pub playing: bool,
    /// Simulated seconds per real second while playing.
    pub speed: f32,
    /// The frame shown (the last one unless the user scrubbed back).
    pub cursor: usize,
    /// Seed of the run.
    pub seed: u64,
    /// The perception used.
    pub perception: PerceptionKind,
    /// Why it paused by itself (a breakpoint, the end), for the status line.
    pub paused_because: Option<String>,
    /// Bounds on the run (ticks, simulated time, model calls), so a runaway tree stops with a reason.
    pub limits: Limits,
    /// With "ask me" perception: the question a person is being asked (see [`super::ask`]).
    pub person: Option<super::ask::PersonAsk>,
    carry: f64,
}

/// Most ticks kept for the timeline (about 17 simulated minutes).
pub const MAX_FRAMES: usize = 10_000;

impl RunState {
    /// Builds a run of `tree` in the setup's world.
    pub fn new(
        setup: &Setup,
        tree: &Tree,
        seed: u64,
        perception: PerceptionKind,
    ) -> Result<RunState, String> {
        let p = perception.spec().build(&setup.env, seed);
        let run = SimRun::new(setup, tree, p, seed)?;
        let mut s = RunState {
            run,
            frames: Vec::new(),
            playing: false,
            speed: 4.0,
            cursor: 0,
            seed,
            perception,
            paused_because: None,
            limits: Limits::default(),
            person: None,
            carry: 0.0,
        };
        s.record();
        Ok(s)
    }

    fn record(&mut self) {
        let ex = self.run.executor();
        let bound = self.run_tree_bound();
        let mut states = vec![None; bound];
        for (i, slot) in states.iter_mut().enumerate() {
            *slot = ex.state(NodeId(i as u32));
        }
        let step = self
            .run
            .running_actions()
            .first()
            .map(|(_, label, step)| match step {
                Some(s) => format!("{label} · {s}"),
                None => label.clone(),
            });
        let frame = Frame {
            tick: ex.tick(),
            states,
            snapshot: self.run.world().snapshot(),
            step,
            focus: self.run.focus(),
        };
        if self.frames.len() >= MAX_FRAMES {
            self.frames.remove(1);
        }
        self.frames.push(frame);
        self.cursor = self.frames.len() - 1;
    }

    fn run_tree_bound(&self) -> usize {
        self.run
            .executor()
            .instances()
            .iter()
            .map(|i| i.node.0 as usize + 1)
            .max()
            .unwrap_or(0)
    }

    /// The root's state now.
    pub fn root(&self) -> State {
        self.run.executor().root_state()
    }

    /// Whether the run has ended (resolved, failed with an error, or stopped by a limit).
    pub fn finished(&self) -> bool {
        self.root().is_resolved() || !self.run.errors().is_empty() || self.limit_reached().is_some()
    }

    /// The limit the run has reached, if any: ticks and simulated time between ticks, model calls when a
    /// visual check waits beyond the budget.
    pub fn limit_reached(&self) -> Option<Limit> {
        let l = &self.limits;
        if self.run.waiting().is_some()
            && self.run.visual_records().len() as u64 >= l.max_model_calls
        {
            return Some(Limit::ModelCalls(l.max_model_calls));
        }
        if self.run.mid_tick() {
            return None;
        }
        if self.run.executor().tick() >= l.max_ticks {
            return Some(Limit::Ticks(l.max_ticks));
        }
        if self.run.world().time >= l.max_sim_time {
            return Some(Limit::SimTime(l.max_sim_time));
        }
        None
    }

    /// One tick. Returns the nodes that just started running.
    pub fn step_tick(&mut self) -> Vec<NodeId> {
        if self.finished() || self.run.waiting().is_some() {
            return Vec::new();
        }
        let before = self.run.exec_events().len();
        self.run.tick();
        if self.run.mid_tick() {
            // Stopped part-way for a visual check: the tick's frame is recorded when it completes.
            return Vec::new();
        }
        self.record();
        self.run.exec_events()[before..]
            .iter()
            .filter(|e| e.to == State::Running)
            .map(|e| e.node)
            .collect()
    }

    /// Ticks until the low-level step changes (or the run ends, or 5,000 ticks pass).
    pub fn step_low_level(&mut self, breakpoints: &HashSet<NodeId>) {
        let start = self.frames.last().and_then(|f| f.step.clone());
        for _ in 0..5_000 {
            if self.finished() {
                break;
            }
            let started = self.step_tick();
            if self.hit_breakpoint(&started, breakpoints) {
                break;
            }
            if self.frames.last().and_then(|f| f.step.clone()) != start {
                break;
            }
        }
    }

    fn hit_breakpoint(&mut self, started: &[NodeId], breakpoints: &HashSet<NodeId>) -> bool {
        if let Some(n) = started.iter().find(|n| breakpoints.contains(n)) {
            self.playing = false;
            self.paused_because = Some(format!("breakpoint at node {n}"));
            return true;
        }
        false
    }

    /// While playing: advances as many ticks as `dt` real seconds at the current speed (at most 200).
    pub fn advance(&mut self, dt: f64, breakpoints: &HashSet<NodeId>) {
        if !self.playing {
            return;
        }
        self.cursor = self.frames.len() - 1;
        self.carry += dt * self.speed as f64;
        let mut n = 0;
        while self.carry >= crate::sim::TICK_DT && n < 200 {
            if self.run.waiting().is_some() {
                // Waiting for the model: simulated time stands still.
                self.carry = 0.0;
                return;
            }
            self.carry -= crate::sim::TICK_DT;
            n += 1;
            let started = self.step_tick();
            if self.hit_breakpoint(&started, breakpoints) {
                self.carry = 0.0;
                return;
            }
            if self.finished() {
                self.playing = false;
                self.paused_because = Some(match self.limit_reached() {
                    Some(l) => l.to_string(),
                    None => format!("the tree {}", self.root().as_str()),
                });
                self.carry = 0.0;
                return;
            }
        }
    }

    /// The frame being shown.
    pub fn shown(&self) -> &Frame {
        &self.frames[self.cursor.min(self.frames.len() - 1)]
    }

    /// Whether the view shows the live end of the run (not a moment scrubbed back to).
    pub fn is_live(&self) -> bool {
        self.cursor + 1 >= self.frames.len()
    }
}
