//! One run of a tree in the simulated world: the executor ticks the tree, actions become low-level steps,
//! and simulated time advances by a fixed amount between ticks. Same scene, tree and seed: same trace.

use super::perception::{GroundTruth, Judgement, PendingQuestion, Perception, Question};
use super::situation::{unused_values, MotionMap};
use super::skills::SkillMap;
use super::steps::{ActionRun, Context, Progress};
use super::world::{World, WorldError};
use crate::actions::ActionSet;
use crate::exec::{Event, Executor, InstanceId, LeafCtx, LeafStatus, Leaves, Options, State};
use crate::robot::RobotModel;
use crate::scene::Environment;
use crate::tree::{Call, Tree};
use serde_json::json;
use std::collections::BTreeMap;
use std::sync::Arc;

/// Simulated seconds between two ticks of the tree.
pub const TICK_DT: f64 = 0.1;
/// Physics steps per tick.
pub const PHYSICS_PER_TICK: usize = 6;

/// Everything a run needs that does not change during it.
#[derive(Clone)]
pub struct Setup {
    /// The environment.
    pub env: Arc<Environment>,
    /// The action and condition definitions.
    pub actions: Arc<ActionSet>,
    /// The robot mapping.
    pub skills: Arc<SkillMap>,
    /// The robot model.
    pub robot: Arc<RobotModel>,
    /// The robot's arms and the defaults of the environment's situation fields (from the skills file).
    pub motion: Arc<MotionMap>,
}

/// Something the simulator did, for the trace and the UI.
#[derive(Debug, Clone, PartialEq)]
pub struct SimEvent {
    /// The tick it happened in.
    pub tick: u64,
    /// Simulated seconds.
    pub time: f64,
    /// The action instance.
    pub instance: InstanceId,
    /// The action's label, e.g. `PickUp(cup, table, table_area)`.
    pub action: String,
    /// The low-level step, e.g. `NAVIGATION to=table_area`.
    pub step: String,
    /// What happened: `started`, `done`, `failed`, `perceived yes`, ...
    pub what: String,
    /// Details: a failure's reason, the object found, the perception's reason.
    pub detail: String,
    /// Motion facts of a finished motion step (see [`super::StepEvent::motion`]).
    pub motion: Option<serde_json::Value>,
}

/// A situation value the run could not use, reported once per run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SimNote {
    /// The tick it was first met in (0: found in the environment before the run started).
    pub tick: u64,
    /// The sentence, naming where the value is.
    pub text: String,
}

/// A record of what an action did to which object, for the experiment's criteria.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Deed {
    /// The node name (`PourIntoBucket`).
    pub action: String,
    /// The instance it acted on (the held or found object), if any.
    pub object: Option<String>,
    /// Whether the action succeeded.
    pub succeeded: bool,
}

struct SimLeaves {
    setup: Setup,
    world: World,
    perception: Box<dyn Perception>,
    runs: BTreeMap<InstanceId, ActionRun>,
    tick: u64,
    events: Vec<SimEvent>,
    deeds: Vec<Deed>,
    /// Answers given to `condition [...]` visual checks: question, yes, reason.
    conditions: Vec<(String, bool, String)>,
    /// A condition's answer obtained by `condition_ready`, for the `condition` call that follows.
    stash: Option<(InstanceId, String, Judgement)>,
    /// The physics step of the current tick to run next (0 between ticks).
    substep: usize,
    /// The tick's physics stopped part-way because perception waits for an answer.
    mid_tick: bool,
    /// The action whose perception step asked the question being waited on.
    waiting_run: Option<InstanceId>,
    /// Visual checks answered from outside, with their evidence.
    visual: Vec<VisualRecord>,
    /// Situation values that could not be used, each once.
    notes: Vec<SimNote>,
}

/// What an outside evaluator (a VLM) saw and said for one visual check; kept for the trace and the chat.
#[derive(Debug, Clone, PartialEq)]
pub struct Evidence {
    /// The head-camera image sent, PNG.
    pub image_png: Vec<u8>,
    /// The question as sent (the self-prompt's text).
    pub prompt: String,
    /// The model's reply text.
    pub reply: String,
    /// The model that answered.
    pub model: String,
}

/// One visual check answered from outside.
#[derive(Debug, Clone, PartialEq)]
pub struct VisualRecord {
    /// The tick the question was asked in.
    pub tick: u64,
    /// Simulated seconds then.
    pub time: f64,
    /// The node's text.
    pub question: String,
    /// The judgement.
    pub judgement: Judgement,
    /// What was sent and received.
    pub evidence: Option<Evidence>,
}

fn label(call: &Call) -> String {
    let args: Vec<String> = call
        .args
        .iter()
        .map(|a| {
            a.as_text()
                .map(str::to_string)
                .unwrap_or_else(|| a.to_string())
        })
        .collect();
    format!("{}({})", call.name, args.join(", "))
}

impl SimLeaves {
    fn flush(&mut self, id: InstanceId) {
        let tick = self.tick;
        if let Some(run) = self.runs.get_mut(&id) {
            for e in run.events.drain(..) {
                self.events.push(SimEvent {
                    tick,
                    time: e.time,
                    instance: id,
                    action: run.label.clone(),
                    step: e.step,
                    what: e.what,
                    detail: e.detail,
                    motion: e.motion,
                });
            }
            for text in run.notes.drain(..) {
                if !self.notes.iter().any(|n| n.text == text) {
                    self.notes.push(SimNote { tick, text });
                }
            }
        }
    }

    fn poll_run(&mut self, id: InstanceId) -> Option<Progress> {
        let run = self.runs.get_mut(&id)?;
        let mut ctx = Context {
            env: &self.setup.env,
            skills: &self.setup.skills,
            perception: self.perception.as_mut(),
            motion: &self.setup.motion,
        };
        let p = run.poll(&mut self.world, &mut ctx);
        self.flush(id);
        if self.waiting_run.is_none() && self.perception.pending().is_some() {
            self.waiting_run = Some(id);
        }
        Some(p)
    }

    fn waiting(&self) -> bool {
        self.perception.pending().is_some()
    }

    /// Advances every running action and the world by the rest of the tick's physics steps. Returns false
    /// when it stopped because perception waits for an answer; the next call continues exactly there.
    fn advance(&mut self) -> bool {
        if self.waiting() {
            return false;
        }
        if let Some(id) = self.waiting_run.take() {
            // The answer has arrived: the action that asked hears it before physics moves on.
            self.poll_run(id);
            if self.waiting() {
                return false;
            }
        }
        while self.substep < PHYSICS_PER_TICK {
            if self.waiting() {
                return false;
            }
            self.substep += 1;
            let ids: Vec<InstanceId> = self.runs.keys().copied().collect();
            for id in &ids {
                if let Some(run) = self.runs.get_mut(id) {
                    if run.outcome == Progress::Running {
                        let mut ctx = Context {
                            env: &self.setup.env,
                            skills: &self.setup.skills,
                            perception: self.perception.as_mut(),
                            motion: &self.setup.motion,
                        };
                        run.advance(&mut self.world, &mut ctx);
                    }
                }
            }
            self.world.step();
            for id in ids {
                if self
                    .runs
                    .get(&id)
                    .is_some_and(|r| r.outcome == Progress::Running)
                {
                    self.poll_run(id);
                }
            }
        }
        self.substep = 0;
        true
    }

    fn question(&self, call: &Call) -> Question {
        Question {
            text: call
                .args
                .first()
                .and_then(|a| a.as_text())
                .unwrap_or("")
                .to_string(),
            focus: self.world.held.map(|h| h.object),
        }
    }
}

impl Leaves for SimLeaves {
    fn action(&mut self, ctx: &LeafCtx, call: &Call) -> Result<LeafStatus, String> {
        if ctx.first || !self.runs.contains_key(&ctx.instance) {
            let def = self.setup.actions.get(&call.name);
            let steps = match self.setup.skills.expand(def, call) {
                Some(Ok(s)) => s,
                Some(Err(e)) => return Ok(LeafStatus::FailedWith(e)),
                None => {
                    return Ok(LeafStatus::FailedWith(format!(
                        "{}: the robot '{}' has no mapping for '{}' (add it to its skills file)",
                        label(call),
                        self.setup.skills.robot,
                        call.name
                    )))
                }
            };
            let mut run = ActionRun::new(label(call), steps);
            run.subject = self.world.held.map(|h| h.object);
            self.runs.insert(ctx.instance, run);
        }
        let p = self.poll_run(ctx.instance).unwrap_or(Progress::Running);
        Ok(match p {
            Progress::Running => LeafStatus::Running,
            done => {
                let run = self.runs.remove(&ctx.instance).expect("present");
                self.deeds.push(Deed {
                    action: call.name.clone(),
                    object: run
                        .subject
                        .or(run.found)
                        .map(|i| self.world.objects[i].name.clone()),
                    succeeded: done == Progress::Succeeded,
                });
                match done {
                    Progress::Failed(reason) => LeafStatus::FailedWith(reason),
                    _ => LeafStatus::Succeeded,
                }
            }
        })
    }

    fn abort(&mut self, ctx: &LeafCtx, _call: &Call) {
        self.flush(ctx.instance);
        self.runs.remove(&ctx.instance);
    }

    fn condition_ready(&mut self, ctx: &LeafCtx, call: &Call) -> bool {
        let q = self.question(call);
        if matches!(&self.stash, Some((i, t, _)) if *i == ctx.instance && *t == q.text) {
            return true;
        }
        match self.perception.judge(&q, &self.world) {
            Judgement::Pending => false,
            j => {
                self.stash = Some((ctx.instance, q.text, j));
                true
            }
        }
    }

    fn condition(&mut self, ctx: &LeafCtx, call: &Call) -> Result<bool, String> {
        // Visual conditions are answered by perception (asked first by `condition_ready`, which may suspend
        // the step until an outside evaluator answers); other conditions are unknown to the robot.
        let q = self.question(call);
        let text = q.text.clone();
        let judgement = match self.stash.take() {
            Some((i, t, j)) if i == ctx.instance && t == text => j,
            _ => self.perception.judge(&q, &self.world),
        };
        let (yes, reason) = match judgement {
            Judgement::Yes(r) => (true, r),
            Judgement::No(r) => (false, r),
            Judgement::CannotJudge(r) => (false, r),
            Judgement::Pending => (false, "the perception system did not answer in time".into()),
        };
        self.events.push(SimEvent {
            tick: self.tick,
            time: self.world.time,
            instance: ctx.instance,
            action: label(call),
            step: "PERCEPTION".into(),
            what: if yes {
                "perceived yes".into()
            } else {
                "perceived no".into()
            },
            detail: reason.clone(),
            motion: None,
        });
        self.conditions.push((text, yes, reason));
        self.deeds.push(Deed {
            action: call.name.clone(),
            object: self
                .world
                .held
                .map(|h| self.world.objects[h.object].name.clone()),
            succeeded: yes,
        });
        Ok(yes)
    }

    fn delta_time(&mut self) -> f64 {
        TICK_DT
    }
}

/// A tree running in a simulated world.
pub struct SimRun {
    executor: Executor,
    leaves: SimLeaves,
    exec_events: Vec<Event>,
    errors: Vec<String>,
}

/// Bounds on one run, so a runaway tree (retry forever, a model that never says yes) stops with a reason.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Most ticks of the tree.
    pub max_ticks: u64,
    /// Most simulated seconds.
    pub max_sim_time: f64,
    /// Most answers from an outside evaluator (model calls for visual checks).
    pub max_model_calls: u64,
}

impl Limits {
    /// Only a tick limit.
    pub fn ticks(max_ticks: u64) -> Limits {
        Limits {
            max_ticks,
            max_sim_time: f64::INFINITY,
            max_model_calls: u64::MAX,
        }
    }
}

impl Default for Limits {
    /// 20,000 ticks (2,000 simulated seconds), one hour of simulated time, 200 model calls.
    fn default() -> Self {
        Limits {
            max_ticks: 20_000,
            max_sim_time: 3_600.0,
            max_model_calls: 200,
        }
    }
}

/// Which limit stopped a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Limit {
    /// [`Limits::max_ticks`].
    Ticks(u64),
    /// [`Limits::max_sim_time`].
    SimTime(f64),
    /// [`Limits::max_model_calls`].
    ModelCalls(u64),
}

impl std::fmt::Display for Limit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Limit::Ticks(n) => write!(f, "stopped by the tick limit ({n} ticks)"),
            Limit::SimTime(t) => write!(f, "stopped by the simulated-time limit ({t} s)"),
            Limit::ModelCalls(n) => write!(
                f,
                "stopped by the model-call limit ({n} calls): a visual check kept being asked"
            ),
        }
    }
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// The root's final state.
    pub root: State,
    /// Ticks used.
    pub ticks: u64,
    /// Simulated seconds.
    pub time: f64,
    /// Whether a limit stopped it.
    pub timed_out: bool,
    /// Which limit, if one did.
    pub limit: Option<Limit>,
}

impl SimRun {
    /// Builds the world and the executor; `perception` answers visual checks, `seed` drives lotto and ranges.
    pub fn new(
        setup: &Setup,
        tree: &Tree,
        perception: Box<dyn Perception>,
        seed: u64,
    ) -> Result<SimRun, String> {
        let world = World::build(&setup.env, setup.robot.clone(), &setup.skills)
            .map_err(|e: WorldError| e.0)?;
        let executor = Executor::new(tree, Options::seeded(seed)).map_err(|e| e.to_string())?;
        Ok(SimRun {
            executor,
            leaves: SimLeaves {
                setup: setup.clone(),
                world,
                perception,
                runs: BTreeMap::new(),
                tick: 0,
                events: Vec::new(),
                deeds: Vec::new(),
                conditions: Vec::new(),
                stash: None,
                substep: 0,
                mid_tick: false,
                waiting_run: None,
                visual: Vec::new(),
                notes: unused_values(&setup.env)
                    .into_iter()
                    .map(|text| SimNote { tick: 0, text })
                    .collect(),
            },
            exec_events: Vec::new(),
            errors: Vec::new(),
        })
    }

    /// A run with ground-truth perception.
    pub fn with_truth(setup: &Setup, tree: &Tree, seed: u64) -> Result<SimRun, String> {
        SimRun::new(setup, tree, Box::new(GroundTruth), seed)
    }

    /// Ticks the tree once and advances the world by [`TICK_DT`]. Returns the root's state.
    ///
    /// While a visual check waits for an outside answer ([`SimRun::waiting`]) nothing moves and the call
    /// returns at once; after [`SimRun::answer`] the next call finishes the interrupted tick exactly where
    /// it stopped (the rest of the executor's step, or the rest of the tick's physics).
    pub fn tick(&mut self) -> State {
        if self.leaves.waiting() {
            return self.executor.root_state();
        }
        if self.leaves.mid_tick {
            if self.leaves.advance() {
                self.leaves.mid_tick = false;
            }
            return self.executor.root_state();
        }
        self.leaves.tick = self.executor.tick() + u64::from(!self.executor.is_suspended());
        let report = self.executor.step(&mut self.leaves);
        if let Some(e) = &report.error {
            self.errors.push(e.to_string());
        }
        self.exec_events.extend(report.events);
        if report.suspended {
            return report.root;
        }
        if report.root == State::Running && !self.leaves.advance() {
            self.leaves.mid_tick = true;
        }
        report.root
    }

    /// Whether the run is part-way through a tick (waiting, or just answered and not yet resumed).
    pub fn mid_tick(&self) -> bool {
        self.leaves.mid_tick || self.executor.is_suspended()
    }

    /// The visual check waiting for an outside answer, with the view when it was asked.
    pub fn waiting(&self) -> Option<&PendingQuestion> {
        self.leaves.perception.pending()
    }

    /// Answers the waiting visual check; `evidence` (image, prompt, reply) goes into the trace. False when
    /// nothing was waiting.
    pub fn answer(&mut self, judgement: Judgement, evidence: Option<Evidence>) -> bool {
        let Some(p) = self.leaves.perception.pending().cloned() else {
            return false;
        };
        if !self.leaves.perception.answer(judgement.clone()) {
            return false;
        }
        self.leaves.visual.push(VisualRecord {
            tick: self.leaves.tick,
            time: p.time,
            question: p.question.text,
            judgement,
            evidence,
        });
        true
    }

    /// The visual checks answered from outside so far.
    pub fn visual_records(&self) -> &[VisualRecord] {
        &self.leaves.visual
    }

    /// Ticks until the root resolves, `max_ticks` ticks of the run have passed, a step fails with an
    /// error, or a visual check waits for an outside answer (then answer it and call again).
    pub fn run_to_end(&mut self, max_ticks: u64) -> Outcome {
        self.run_within(&Limits::ticks(max_ticks))
    }

    /// [`SimRun::run_to_end`] with every limit of `limits` (ticks, simulated time, outside answers).
    pub fn run_within(&mut self, limits: &Limits) -> Outcome {
        self.run_within_observed(limits, &mut |_| {})
    }

    /// [`SimRun::run_within`], calling `observe` after every tick (for a live view of the run, such as the
    /// Groot2 server of `bt-builder run --serve-groot2`; it may also sleep to pace the run).
    pub fn run_within_observed(
        &mut self,
        limits: &Limits,
        observe: &mut dyn FnMut(&SimRun),
    ) -> Outcome {
        loop {
            let root = self.executor.root_state();
            let between = !self.mid_tick();
            let resolved = root.is_resolved() && between;
            // A question waiting beyond the model-call budget stops the run mid-tick; the other limits
            // are checked between ticks.
            let limit = if self.waiting().is_some()
                && self.leaves.visual.len() as u64 >= limits.max_model_calls
            {
                Some(Limit::ModelCalls(limits.max_model_calls))
            } else if !between || root.is_resolved() {
                None
            } else if self.executor.tick() >= limits.max_ticks {
                Some(Limit::Ticks(limits.max_ticks))
            } else if self.leaves.world.time >= limits.max_sim_time {
                Some(Limit::SimTime(limits.max_sim_time))
            } else {
                None
            };
            if resolved || limit.is_some() || self.waiting().is_some() || !self.errors.is_empty() {
                return Outcome {
                    root,
                    ticks: self.executor.tick(),
                    time: self.leaves.world.time,
                    timed_out: limit.is_some(),
                    limit,
                };
            }
            self.tick();
            observe(self);
        }
    }

    /// What the run was built from.
    pub fn setup(&self) -> &Setup {
        &self.leaves.setup
    }

    /// The world.
    pub fn world(&self) -> &World {
        &self.leaves.world
    }

    /// The executor (node states).
    pub fn executor(&self) -> &Executor {
        &self.executor
    }

    /// The simulator's events so far.
    pub fn sim_events(&self) -> &[SimEvent] {
        &self.leaves.events
    }

    /// The executor's state changes so far.
    pub fn exec_events(&self) -> &[Event] {
        &self.exec_events
    }

    /// What each finished action did to which object.
    pub fn deeds(&self) -> &[Deed] {
        &self.leaves.deeds
    }

    /// Situation values the run could not use ("TODO", `{find_result}` where nothing was found, members
    /// this robot does not read), each reported once, in the order they were met.
    pub fn notes(&self) -> &[SimNote] {
        &self.leaves.notes
    }

    /// Errors that stopped steps (a leaf that threw).
    pub fn errors(&self) -> &[String] {
        &self.errors
    }

    /// What the running action's current step is about (an object instance, an asset or a location), for
    /// highlighting it.
    pub fn focus(&self) -> Option<String> {
        let run = self
            .leaves
            .runs
            .values()
            .find(|r| r.outcome == Progress::Running)?;
        let target = run.target()?;
        let w = &self.leaves.world;
        if let Some(i) = run
            .found
            .filter(|&i| w.objects[i].type_name == target || w.objects[i].name == target)
        {
            return Some(w.objects[i].name.clone());
        }
        if let Some(h) = w.held.filter(|h| w.objects[h.object].type_name == target) {
            return Some(w.objects[h.object].name.clone());
        }
        if let Some(a) = self.leaves.setup.env.assets_at(&target).first() {
            return Some(a.to_string());
        }
        Some(target)
    }

    /// The running actions: instance, label, current low-level step.
    pub fn running_actions(&self) -> Vec<(InstanceId, String, Option<String>)> {
        self.leaves
            .runs
            .iter()
            .map(|(id, r)| (*id, r.label.clone(), r.current_step()))
            .collect()
    }

    /// The whole run as JSON lines: a header, then per tick the executor's state changes, the
    /// simulator's events and a closing `step` line, then the final poses of every object.
    pub fn trace_jsonl(&self, header: serde_json::Value) -> String {
        let mut out = String::new();
        let mut line = |v: serde_json::Value| {
            out.push_str(&v.to_string());
            out.push('\n');
        };
        line(
            json!({"type": "header", "run": header, "instances": self.executor.trace_header().instances}),
        );
        let last = self.executor.tick();
        let (mut ei, mut si, mut vi, mut ni) = (0, 0, 0, 0);
        let ev = &self.exec_events;
        let se = &self.leaves.events;
        let vr = &self.leaves.visual;
        let notes = &self.leaves.notes;
        for tick in 1..=last {
            while ei < ev.len() && ev[ei].tick == tick {
                line(
                    json!({"type": "event", "tick": tick, "instance": ev[ei].instance, "node": ev[ei].node.0,
                            "from": ev[ei].from, "to": ev[ei].to, "reason": ev[ei].reason}),
                );
                ei += 1;
            }
            while ni < notes.len() && notes[ni].tick <= tick {
                line(json!({"type": "note", "tick": notes[ni].tick, "text": notes[ni].text}));
                ni += 1;
            }
            while si < se.len() && se[si].tick <= tick {
                let s = &se[si];
                let mut v = json!({"type": "sim", "tick": s.tick, "time": s.time, "instance": s.instance, "action": s.action,
                            "step": s.step, "what": s.what, "detail": s.detail});
                if let Some(m) = &s.motion {
                    v["motion"] = m.clone();
                }
                line(v);
                si += 1;
            }
            while vi < vr.len() && vr[vi].tick <= tick {
                line(visual_line(&vr[vi]));
                vi += 1;
            }
        }
        let w = &self.leaves.world;
        for (i, o) in w.objects.iter().enumerate() {
            let p = w.object_pose(i);
            let t = p.translation.vector;
            let q = p.rotation.coords;
            line(
                json!({"type": "final", "object": o.name, "position": [t.x, t.y, t.z],
                        "orientation": [q.x, q.y, q.z, q.w], "liquid": o.liquid}),
            );
        }
        line(
            json!({"type": "end", "ticks": last, "time": w.time, "root": self.executor.root_state()}),
        );
        out
    }
}

/// A trace line for a visual check answered from outside: question, answer, reason, model, and the image as
/// a PNG data URL (so a trace alone shows what the robot saw).
fn visual_line(r: &VisualRecord) -> serde_json::Value {
    let (answer, reason) = match &r.judgement {
        Judgement::Yes(w) => ("yes", w.as_str()),
        Judgement::No(w) => ("no", w.as_str()),
        Judgement::CannotJudge(w) => ("cannot judge", w.as_str()),
        Judgement::Pending => ("pending", ""),
    };
    let mut v = json!({"type": "vlm", "tick": r.tick, "time": r.time, "question": r.question,
                       "answer": answer, "reason": reason});
    if let Some(e) = &r.evidence {
        v["model"] = json!(e.model);
        v["prompt"] = json!(e.prompt);
        v["reply"] = json!(e.reply);
        v["image"] = json!(format!(
            "data:image/png;base64,{}",
            crate::model::base64_encode(&e.image_png)
        ));
    }
    v
}

/// The robot shipped with the program (`assets/robots/cafe_bot`), embedded so it works everywhere.
pub const CAFE_BOT_URDF: &str = include_str!("../../assets/robots/cafe_bot/robot.urdf");
/// The shipped robot's skill mapping.
pub const CAFE_BOT_SKILLS: &str = include_str!("../../assets/robots/cafe_bot/skills.json");

impl Setup {
    /// A setup from a scene's environment and actions and a robot's skills and URDF texts.
    pub fn new(
        env: Environment,
        actions: ActionSet,
        skills_json: &str,
        urdf: &str,
    ) -> Result<Setup, String> {
        let skills = SkillMap::from_json_str(skills_json).map_err(|e| format!("skills: {e}"))?;
        let robot = RobotModel::from_urdf(urdf).map_err(|e| format!("URDF: {e}"))?;
        let motion =
            MotionMap::from_json_str(skills_json, &skills).map_err(|e| format!("skills: {e}"))?;
        for (hand, arm) in &motion.arms {
            for link in [&arm.tool_link] {
                if robot.link(link).is_none() {
                    return Err(format!(
                        "skills: $.arms.{hand}.tool_link: the robot has no link '{link}'"
                    ));
                }
            }
            if robot.joint(&arm.gripper_joint).is_none() {
                return Err(format!(
                    "skills: $.arms.{hand}.gripper_joint: the robot has no joint '{}'",
                    arm.gripper_joint
                ));
            }
        }
        Ok(Setup {
            env: Arc::new(env),
            actions: Arc::new(actions),
            skills: Arc::new(skills),
            robot: Arc::new(robot),
            motion: Arc::new(motion),
        })
    }

    /// A setup with the shipped cafe_bot.
    pub fn with_cafe_bot(env: Environment, actions: ActionSet) -> Result<Setup, String> {
        Setup::new(env, actions, CAFE_BOT_SKILLS, CAFE_BOT_URDF)
    }

    /// A setup from a robot folder holding `skills.json` and the URDF it names (native only).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn with_robot_dir(
        env: Environment,
        actions: ActionSet,
        dir: &std::path::Path,
    ) -> Result<Setup, String> {
        let read = |p: std::path::PathBuf| {
            std::fs::read_to_string(&p).map_err(|e| format!("{}: cannot read: {e}", p.display()))
        };
        let skills_text = read(dir.join("skills.json"))?;
        let skills = SkillMap::from_json_str(&skills_text)
            .map_err(|e| format!("{}/skills.json: {e}", dir.display()))?;
        let urdf = read(dir.join(&skills.urdf))?;
        Setup::new(env, actions, &skills_text, &urdf)
    }
}
