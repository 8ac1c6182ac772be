//! Performing one BT action as its low-level steps: controllers over simulated time.
//!
//! An [`ActionRun`] walks the steps the robot mapping gives for a node. Instant steps (FIND, CONDITION)
//! finish at once; motion steps (NAVIGATION, LOOK, BRING, GRASP, POUR, ...) move the base and joints at
//! their speed limits each physics step. Failures are outcomes with a reason, never panics.

use super::perception::{Judgement, Perception, Question};
use super::situation::{resolve, Arm, BringFrame, BringPose, Hand, MotionMap, Resolved, Target};
use super::skills::{NamedPose, SkillMap, Step, StepKind};
use super::world::{AssetKind, World, PHYSICS_DT};
use crate::robot::{solve_ik, IkOptions, JointKind};
use crate::scene::Environment;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use serde_json::{json, Value};

/// How far an object may be from the camera for FIND to see it, metres.
pub const FIND_RANGE: f64 = 2.5;
/// How close the tool must be to an object's side to close on it, metres.
pub const GRASP_TOLERANCE: f64 = 0.025;
/// How far NAVIGATION near an object may move the base to bring the object into the arm's reach,
/// metres.
pub const STEP_CLOSER_RANGE: f64 = 0.4;
/// The radius of the robot base's collider (`World::build`), metres.
const BASE_RADIUS: f64 = 0.28;
/// How far the base keeps from every asset when it steps closer to an object, metres.
const BASE_CLEARANCE: f64 = 0.02;

/// Where an action stands.
#[derive(Debug, Clone, PartialEq)]
pub enum Progress {
    /// Still moving.
    Running,
    /// All steps done (or a step ended the action early with success).
    Succeeded,
    /// A step failed, with the reason.
    Failed(String),
}

/// Something that happened inside an action, for the trace and the UI.
#[derive(Debug, Clone, PartialEq)]
pub struct StepEvent {
    /// Simulated time, seconds.
    pub time: f64,
    /// Index of the step in the action's list.
    pub index: usize,
    /// The step, described (`NAVIGATION to=table_area`).
    pub step: String,
    /// `started`, `done`, `failed`, `succeeded early`, or a perception answer.
    pub what: String,
    /// Details: the reason of a failure, the answer of a perception.
    pub detail: String,
    /// Motion facts of a finished motion step, for the trace: `arm`, `base` (where the base stopped:
    /// x, y, heading), `approach` / `depart` / `attach` (the direction the tool actually moved in, base
    /// frame, unit length) beside what was asked (`..._requested`), `grasp_type`, `situation` (where the
    /// values came from).
    pub motion: Option<Value>,
}

/// What a step is doing over time.
#[derive(Debug, Clone)]
enum Active {
    /// Driving to x, y, heading.
    Drive { target: [f64; 3], phase: u8 },
    /// Moving joints to targets at their speed limits; then an optional finishing touch.
    Joints {
        target: Vec<f64>,
        speed: f64,
        then: Finish,
    },
    /// Waiting until a time.
    Wait { until: f64 },
    /// Waiting for a perception answer.
    Perceive { question: String },
}

/// What happens when a joint motion ends.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Finish {
    Nothing,
    Attach(usize),
    Release,
    SetOpen(bool),
    Clean,
    Dispense,
}

/// Shared read-only context of a run: the scene and the robot's mapping.
pub struct Context<'a> {
    /// The environment (locations, relations).
    pub env: &'a Environment,
    /// The robot mapping.
    pub skills: &'a SkillMap,
    /// The perception system.
    pub perception: &'a mut dyn Perception,
    /// The mapping's arms and situation defaults.
    pub motion: &'a MotionMap,
}

/// How the current action grasps its object: computed once when the hand is first brought to it.
#[derive(Debug, Clone)]
struct GraspPlan {
    /// The object (index into the world's objects).
    object: usize,
    /// The situation that applies.
    situation: Resolved,
    /// Unit approach direction in the world.
    approach: Vector3<f64>,
    /// Distance from the object's centre at which the tool closes.
    depth: f64,
    /// The pre-grasp tool pose.
    pre: Isometry3<f64>,
    /// The grasp tool pose.
    grasp: Isometry3<f64>,
    /// The mapping's default pre-grasp and grasp poses, with the note to record, when `pre`/`grasp` come
    /// from the situation's bring pose (used if IK cannot reach the situation's poses).
    fallback: Option<(Isometry3<f64>, Isometry3<f64>, String)>,
}

/// A pose to use instead when IK cannot reach the situation's one: the mapping's default, and the note
/// that says so (worded the same every time, so a run records it once).
struct Fallback {
    pose: Isometry3<f64>,
    note: String,
    /// Whether the grasp plan switches to its default poses when this is used.
    swap_plan: bool,
}

/// One BT action being performed.
#[derive(Debug, Clone)]
pub struct ActionRun {
    /// The node's call, for messages (`PickUp(cup, table, table_area)`).
    pub label: String,
    steps: Vec<Step>,
    index: usize,
    active: Option<Active>,
    /// The object FIND found (index into the world's objects).
    pub found: Option<usize>,
    /// The object the action is about: the one in hand when it started, else the one FIND found.
    pub subject: Option<usize>,
    perceived: Option<bool>,
    /// What happened so far.
    pub events: Vec<StepEvent>,
    /// The final outcome once resolved.
    pub outcome: Progress,
    /// Perception exchanges: question, answer yes/no, reason.
    pub perceptions: Vec<(String, bool, String)>,
    /// Situation values this action could not use, each a sentence (the run reports each once).
    pub notes: Vec<String>,
    /// The asset FIND looked on for the object (`on`).
    found_on: Option<String>,
    /// The asset FIND found.
    found_asset: Option<String>,
    /// The grasp being made.
    plan: Option<GraspPlan>,
    /// The tool position when the current motion step started, for measuring the direction it moved in.
    mark: Option<Point3<f64>>,
}

fn yaw_of(d: Vector3<f64>) -> f64 {
    d.y.atan2(d.x)
}

fn level(yaw: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
}

fn wrap_angle(a: f64) -> f64 {
    let mut a = a % std::f64::consts::TAU;
    if a > std::f64::consts::PI {
        a -= std::f64::consts::TAU;
    } else if a < -std::f64::consts::PI {
        a += std::f64::consts::TAU;
    }
    a
}

impl ActionRun {
    /// A run of `steps` for the node labelled `label`.
    pub fn new(label: String, steps: Vec<Step>) -> Self {
        ActionRun {
            label,
            steps,
            index: 0,
            active: None,
            found: None,
            subject: None,
            perceived: None,
            events: Vec::new(),
            outcome: Progress::Running,
            perceptions: Vec::new(),
            notes: Vec::new(),
            found_on: None,
            found_asset: None,
            plan: None,
            mark: None,
        }
    }

    /// The step now being performed, described, if any.
    pub fn current_step(&self) -> Option<String> {
        if self.outcome != Progress::Running {
            return None;
        }
        self.steps.get(self.index).map(|s| s.describe())
    }

    /// The index of the step now being performed.
    pub fn step_index(&self) -> usize {
        self.index
    }

    /// The action's steps.
    pub fn steps(&self) -> &[Step] {
        &self.steps
    }

    /// The object or asset the current step targets, for highlighting.
    pub fn target(&self) -> Option<String> {
        let s = self.steps.get(self.index)?;
        ["object", "at", "asset", "on", "near", "to"]
            .iter()
            .find_map(|k| s.text(k).map(str::to_string))
    }

    fn log(&mut self, world: &World, what: &str, detail: String) {
        self.log_motion(world, what, detail, None);
    }

    fn log_motion(&mut self, world: &World, what: &str, detail: String, motion: Option<Value>) {
        let step = self
            .steps
            .get(self.index)
            .map(|s| s.describe())
            .unwrap_or_default();
        self.events.push(StepEvent {
            time: world.time,
            index: self.index,
            step,
            what: what.to_string(),
            detail,
            motion,
        });
    }

    fn fail(&mut self, world: &World, reason: String) -> Progress {
        self.log(world, "failed", reason.clone());
        self.active = None;
        self.outcome = Progress::Failed(format!("{}: {reason}", self.label));
        self.outcome.clone()
    }

    fn next(&mut self, world: &World) {
        self.next_with(world, None);
    }

    /// Ends the current step; motion steps record what the robot did (see [`StepEvent::motion`]).
    fn next_with(&mut self, world: &World, ctx: Option<&Context<'_>>) {
        let motion = ctx.and_then(|ctx| self.motion_facts(world, ctx));
        self.log_motion(world, "done", String::new(), motion);
        self.active = None;
        self.mark = None;
        self.index += 1;
    }

    /// The motion facts of the step that just finished, if it moved the base or the hand.
    fn motion_facts(&self, world: &World, ctx: &Context<'_>) -> Option<Value> {
        let step = self.steps.get(self.index)?;
        let hand = current_hand(world, ctx.motion);
        let b = world.robot.base;
        let moved = || -> Option<[f64; 3]> {
            let m = self.mark?;
            let d = world.tool_pose().translation.vector - m.coords;
            let local = level(b[2]).inverse() * d;
            (local.norm() > 1e-6).then(|| round3(local.normalize()))
        };
        let situation = |r: Option<&Resolved>| {
            r.and_then(|r| r.source.clone())
                .map(Value::String)
                .unwrap_or(Value::Null)
        };
        match (step.kind, step.text("to")) {
            (StepKind::Navigation, _) => Some(json!({"base": [b[0], b[1], b[2]]})),
            (StepKind::Bring, Some("pre_grasp")) => Some(json!({"arm": hand.name()})),
            (StepKind::Bring, Some("grasp")) => {
                let plan = self.plan.as_ref();
                Some(json!({
                    "arm": hand.name(),
                    "approach": moved(),
                    "approach_requested": plan.map(|p| round3(level(b[2]).inverse() * p.approach)),
                    "grasp_type": plan.map(|p| p.situation.grasp_type.clone()),
                    "situation": situation(plan.map(|p| &p.situation)),
                }))
            }
            (StepKind::Pick, _) => Some(json!({"arm": hand.name(), "depart": moved()})),
            (StepKind::Bring, Some("place")) => {
                Some(json!({"arm": hand.name(), "attach": moved()}))
            }
            (StepKind::Grasp | StepKind::Release | StepKind::Bring, _) => {
                Some(json!({"arm": hand.name()}))
            }
            _ => None,
        }
    }

    /// Runs instant steps and starts the next motion step; returns where the action stands.
    pub fn poll(&mut self, world: &mut World, ctx: &mut Context<'_>) -> Progress {
        for _ in 0..=self.steps.len() {
            if self.outcome != Progress::Running {
                return self.outcome.clone();
            }
            if let Some(Active::Perceive { question }) = &self.active {
                let question = question.clone();
                match self.perceive(&question, world, ctx) {
                    Some(p) => return p,
                    None => continue,
                }
            }
            if self.active.is_some() {
                return Progress::Running;
            }
            if self.index >= self.steps.len() {
                self.outcome = Progress::Succeeded;
                return Progress::Succeeded;
            }
            let step = self.steps[self.index].clone();
            self.log(world, "started", String::new());
            self.mark = Some(Point3::from(world.tool_pose().translation.vector));
            if let Err(reason) = self.start(&step, world, ctx) {
                if step.params.get("optional").and_then(|v| v.as_bool()) == Some(true) {
                    // An optional step that cannot be done is skipped (e.g. looking into an empty hand).
                    self.log(world, "skipped", reason);
                    self.active = None;
                    self.index += 1;
                    continue;
                }
                return self.fail(world, reason);
            }
        }
        self.outcome.clone()
    }

    /// Asks the perception system; `Some` when the action is resolved or still waiting.
    fn perceive(
        &mut self,
        question: &str,
        world: &World,
        ctx: &mut Context<'_>,
    ) -> Option<Progress> {
        let q = Question {
            text: question.to_string(),
            focus: self.found.or(world.held.map(|h| h.object)),
        };
        match ctx.perception.judge(&q, world) {
            Judgement::Pending => Some(Progress::Running),
            Judgement::CannotJudge(reason) => Some(self.fail(world, reason)),
            Judgement::Yes(reason) => self.perceived(question, true, reason, world),
            Judgement::No(reason) => self.perceived(question, false, reason, world),
        }
    }

    /// Records a perception answer and moves on to the next step.
    fn perceived(
        &mut self,
        question: &str,
        yes: bool,
        reason: String,
        world: &World,
    ) -> Option<Progress> {
        self.perceived = Some(yes);
        self.perceptions
            .push((question.to_string(), yes, reason.clone()));
        self.log(
            world,
            if yes { "perceived yes" } else { "perceived no" },
            reason,
        );
        self.next(world);
        None
    }

    /// Advances the running motion by one physics step (the caller steps the world afterwards).
    pub fn advance(&mut self, world: &mut World, ctx: &mut Context<'_>) {
        let Some(active) = self.active.clone() else {
            return;
        };
        match active {
            Active::Drive { target, phase } => {
                let (lin, ang) = ctx.skills.base_speed;
                let b = world.robot.base;
                let (dx, dy) = (target[0] - b[0], target[1] - b[1]);
                let dist = (dx * dx + dy * dy).sqrt();
                let mut phase = phase;
                let max_turn = ang * PHYSICS_DT;
                let mut base = b;
                match phase {
                    0 if dist > 0.01 => {
                        let err = wrap_angle(dy.atan2(dx) - b[2]);
                        base[2] = wrap_angle(b[2] + err.clamp(-max_turn, max_turn));
                        if err.abs() <= max_turn {
                            phase = 1;
                        }
                    }
                    0 | 1 if dist > 0.0005 => {
                        phase = 1;
                        let stepd = (lin * PHYSICS_DT).min(dist);
                        base[0] += dx / dist * stepd;
                        base[1] += dy / dist * stepd;
                        if dist - stepd <= 0.0005 {
                            base[0] = target[0];
                            base[1] = target[1];
                            phase = 2;
                        }
                    }
                    _ => {
                        base[0] = target[0];
                        base[1] = target[1];
                        let err = wrap_angle(target[2] - b[2]);
                        base[2] = wrap_angle(b[2] + err.clamp(-max_turn, max_turn));
                        phase = 2;
                        if err.abs() <= max_turn {
                            base[2] = target[2];
                            phase = 3;
                        }
                    }
                }
                world.robot.base = base;
                if phase == 3 {
                    self.next_with(world, Some(&*ctx));
                } else {
                    self.active = Some(Active::Drive { target, phase });
                }
            }
            Active::Joints {
                target,
                speed,
                then,
            } => {
                let model = world.robot.model.clone();
                let mut done = true;
                for (i, j) in model.joints.iter().enumerate() {
                    if !j.is_actuated() {
                        continue;
                    }
                    let max = j.velocity * speed * PHYSICS_DT;
                    let d = target[i] - world.robot.q[i];
                    if d.abs() > max {
                        world.robot.q[i] += max * d.signum();
                        done = false;
                    } else {
                        world.robot.q[i] = target[i];
                    }
                }
                if done {
                    match then {
                        Finish::Nothing => {}
                        Finish::Attach(o) => world.attach(o),
                        Finish::Release => {
                            world.release();
                        }
                        Finish::SetOpen(open) => {
                            if let Some(name) =
                                self.steps[self.index].text("asset").map(str::to_string)
                            {
                                if let Some(a) = world.asset_mut(&name) {
                                    a.open = open;
                                }
                            }
                        }
                        Finish::Clean => {
                            if let Some(name) =
                                self.steps[self.index].text("asset").map(str::to_string)
                            {
                                if let Some(a) = world.asset_mut(&name) {
                                    a.dirt = 0.0;
                                }
                            }
                        }
                        Finish::Dispense => {
                            if let Some(name) =
                                self.steps[self.index].text("asset").map(str::to_string)
                            {
                                dispense(world, &name);
                            }
                        }
                    }
                    self.next_with(world, Some(&*ctx));
                } else {
                    self.active = Some(Active::Joints {
                        target,
                        speed,
                        then,
                    });
                }
            }
            Active::Wait { until } => {
                if world.time + PHYSICS_DT + 1e-9 >= until {
                    self.next(world);
                }
            }
            Active::Perceive { .. } => {}
        }
    }

    /// Starts a step: instant steps finish here (moving to the next), motion steps set `active`.
    fn start(
        &mut self,
        step: &Step,
        world: &mut World,
        ctx: &mut Context<'_>,
    ) -> Result<(), String> {
        match step.kind {
            StepKind::Condition => {
                let check = step.text("check").unwrap_or("true");
                let (ok, why) = self.check(check, world, ctx)?;
                let on = |k: &str, default: &str| step.text(k).unwrap_or(default).to_string();
                let action = if ok {
                    on("on_true", "continue")
                } else {
                    on("on_false", "fail")
                };
                match action.as_str() {
                    "continue" => self.next(world),
                    "succeed" => {
                        self.log(world, "succeeded early", why);
                        self.outcome = Progress::Succeeded;
                    }
                    "fail" => {
                        return Err(format!(
                            "condition {check} {}: {why}",
                            if ok { "holds" } else { "does not hold" }
                        ))
                    }
                    other => {
                        return Err(format!(
                            "the mapping's CONDITION has unknown outcome '{other}'"
                        ))
                    }
                }
                Ok(())
            }
            StepKind::Find => {
                if let Some(object) = step.text("object") {
                    let on = step.text("on");
                    let i = self.find_object(object, on, world)?;
                    self.found = Some(i);
                    self.found_on = on.map(str::to_string);
                    self.subject = self.subject.or(Some(i));
                    let name = world.objects[i].name.clone();
                    self.log(world, "found", name);
                } else if let Some(asset) = step.text("asset") {
                    let a = world.asset(asset).ok_or_else(|| {
                        format!("asset not found: there is no {asset} in the scene")
                    })?;
                    let d = distance_2d(&a.top_center(), world.robot.base);
                    if d > FIND_RANGE + a.shape.size()[0].max(a.shape.size()[1]) / 2.0 {
                        return Err(format!(
                            "asset not found: the {asset} is {d:.1} m away, out of view"
                        ));
                    }
                    self.found_asset = Some(asset.to_string());
                }
                self.next(world);
                Ok(())
            }
            StepKind::Navigation if step.text("near").is_some() => {
                let near = step.text("near").unwrap_or_default();
                let (r, at) = self.target_situation(near, world, ctx)?;
                let Some(n) = r.nav_position else {
                    self.notes.extend(r.notes);
                    self.stay_or_step_closer(
                        near,
                        format!("no nav_position for {near}"),
                        world,
                        ctx,
                    );
                    return Ok(());
                };
                self.notes.extend(r.notes.iter().cloned());
                let h = world.robot.base[2];
                let stop = |n: [f64; 3]| {
                    let off = level(h) * Vector3::new(n[0], n[1], 0.0);
                    [at.x - off.x, at.y - off.y, h]
                };
                let mut target = stop(n);
                let from_scene = r.source.is_some() && Some(n) != ctx.motion.defaults.nav_position;
                if from_scene && !self.reachable_from(near, target, world, ctx) {
                    // The situation's stop is for another robot's reach: use the mapping's default.
                    self.notes.push(out_of_reach_note(
                        &r,
                        &format!("nav_position {n:?}"),
                        &format!("{near} from the stop"),
                    ));
                    match ctx.motion.defaults.nav_position {
                        Some(d) => target = stop(d),
                        None => {
                            self.stay_or_step_closer(
                                near,
                                format!("nav_position for {near} is out of reach"),
                                world,
                                ctx,
                            );
                            return Ok(());
                        }
                    }
                }
                self.active = Some(Active::Drive { target, phase: 0 });
                Ok(())
            }
            StepKind::Navigation => {
                let to = step.text("to").ok_or("NAVIGATION needs 'to'")?;
                let loc = ctx
                    .env
                    .location(to)
                    .ok_or_else(|| format!("unknown location '{to}'"))?;
                let p = loc
                    .position
                    .ok_or_else(|| format!("location '{to}' has no position"))?;
                let yaw = loc
                    .orientation
                    .map(|q| {
                        super::world::scene_pose(p, Some(q))
                            .rotation
                            .euler_angles()
                            .2
                    })
                    .unwrap_or(world.robot.base[2]);
                self.active = Some(Active::Drive {
                    target: [p[0], p[1], yaw],
                    phase: 0,
                });
                Ok(())
            }
            StepKind::Look => {
                let at = step.text("at").ok_or("LOOK needs 'at'")?;
                let point = self.point_of(at, world, ctx)?;
                let target = look_joints(world, ctx.skills, &point)?;
                self.active = Some(Active::Joints {
                    target,
                    speed: 1.0,
                    then: Finish::Nothing,
                });
                Ok(())
            }
            StepKind::Bring | StepKind::Prepare | StepKind::Pick => {
                let (pose, fallback) = match step.kind {
                    StepKind::Prepare => (
                        self.named_pose(
                            if world.held.is_some() {
                                "carry"
                            } else {
                                "tuck"
                            },
                            world,
                            ctx,
                        )?,
                        None,
                    ),
                    StepKind::Pick => {
                        if world.held.is_none() {
                            return Err("nothing in hand to lift".into());
                        }
                        let h = step.number("height").unwrap_or(0.1);
                        // `"direction": [x, y, z]` (base frame) overrides the situation's depart direction,
                        // as the mapping's second PICK does to lift the object clear of its neighbours.
                        let fixed = step
                            .params
                            .get("direction")
                            .and_then(Value::as_array)
                            .filter(|a| a.len() == 3)
                            .and_then(|a| {
                                let v: Vec<f64> = a.iter().filter_map(Value::as_f64).collect();
                                (v.len() == 3).then(|| Vector3::new(v[0], v[1], v[2]))
                            })
                            .filter(|v| v.norm() > 1e-9 && v.iter().all(|c| c.is_finite()))
                            .map(|v| (level(world.robot.base[2]) * v).normalize());
                        let d = match fixed {
                            Some(d) => d,
                            None => self.depart_direction(world, ctx),
                        };
                        let t = world.tool_pose();
                        (
                            Isometry3::from_parts(
                                Translation3::from(t.translation.vector + d * h),
                                t.rotation,
                            ),
                            None,
                        )
                    }
                    _ => {
                        if step.text("object") == Some("held") && world.held.is_none() {
                            return Err("nothing in hand to bring".into());
                        }
                        self.bring_target(step, world, ctx)?
                    }
                };
                // A named pose with a `seed`: IK starts from those joint positions instead of where the
                // arm is, so the pose is reached the same way wherever the arm came from (the inspect view
                // of a held cup looks the same in every trial).
                let seed = match step.kind {
                    StepKind::Bring => step
                        .text("to")
                        .and_then(|to| {
                            let arm = current_arm(world, ctx);
                            arm.poses
                                .get(to)
                                .or_else(|| ctx.skills.poses.get(to))
                                .map(|p| p.seed.clone())
                        })
                        .unwrap_or_default(),
                    _ => Default::default(),
                };
                let solved = if seed.is_empty() {
                    reach(world, ctx, &pose, 0.3)
                } else {
                    let saved = world.robot.q.clone();
                    for (name, v) in &seed {
                        if let Some(j) = world.robot.model.joint(name) {
                            world.robot.q[j] = world.robot.model.joints[j].clamp(*v);
                        }
                    }
                    let r = reach(world, ctx, &pose, 0.3);
                    world.robot.q = saved;
                    r
                };
                let mut target = match (solved, fallback) {
                    (Ok(t), _) => t,
                    (Err(e), None) => return Err(e),
                    (Err(_), Some(f)) => {
                        // The situation's pose is for another robot's kinematics: use the default.
                        let t = reach(world, ctx, &f.pose, 0.3)?;
                        if f.swap_plan {
                            if let Some(plan) = self.plan.as_mut() {
                                if let Some((pre, grasp, _)) = plan.fallback.take() {
                                    plan.pre = pre;
                                    plan.grasp = grasp;
                                }
                            }
                        }
                        self.notes.push(f.note);
                        t
                    }
                };
                if step.text("to") == Some("pre_grasp") {
                    let arm = current_arm(world, ctx);
                    if let Some(g) = world.robot.model.joint(&arm.gripper_joint) {
                        target[g] = arm.gripper_range.0;
                    }
                }
                self.active = Some(Active::Joints {
                    target,
                    speed: 1.0,
                    then: Finish::Nothing,
                });
                Ok(())
            }
            StepKind::Grasp => {
                if let Some(h) = world.held {
                    return Err(format!(
                        "the hand already holds {}",
                        world.objects[h.object].name
                    ));
                }
                let object = step.text("object").ok_or("GRASP needs 'object'")?;
                let i = self
                    .found
                    .filter(|&i| matches(world, i, object))
                    .ok_or_else(|| format!("nothing to grasp: no {object} was found first"))?;
                let d = (world.object_center(i) - world.tool_pose().translation.vector)
                    .coords
                    .norm();
                let side = match &self.plan {
                    Some(p) if p.object == i => p.depth,
                    _ => self.grasp_plan(i, world, ctx).depth,
                };
                if d > side + GRASP_TOLERANCE {
                    return Err(format!(
                        "nothing to grasp: {} is {:.2} m from the hand",
                        world.objects[i].name,
                        d - side
                    ));
                }
                let mut target = world.robot.q.clone();
                let arm = current_arm(world, ctx);
                if let Some(g) = world.robot.model.joint(&arm.gripper_joint) {
                    target[g] = contact_opening(world, g, i, arm.gripper_range);
                }
                self.active = Some(Active::Joints {
                    target,
                    speed: 1.0,
                    then: Finish::Attach(i),
                });
                Ok(())
            }
            StepKind::Release => {
                if world.held.is_none() {
                    return Err("nothing in hand to release".into());
                }
                let mut target = world.robot.q.clone();
                let arm = current_arm(world, ctx);
                if let Some(g) = world.robot.model.joint(&arm.gripper_joint) {
                    target[g] = arm.gripper_range.0;
                }
                self.active = Some(Active::Joints {
                    target,
                    speed: 1.0,
                    then: Finish::Release,
                });
                Ok(())
            }
            StepKind::Pour => {
                let h = world.held.ok_or("nothing in hand to pour")?;
                let angle = step.number("angle").unwrap_or(2.0);
                let tool = world.tool_pose();
                let yaw = yaw_of(tool.rotation * Vector3::x());
                // Tilt about the tool's forward axis, from level.
                let rot = level(yaw) * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -angle);
                let pose = Isometry3::from_parts(tool.translation, rot);
                let target = reach(world, ctx, &pose, 1.0)?;
                let _ = h;
                self.active = Some(Active::Joints {
                    target,
                    speed: 0.6,
                    then: Finish::Nothing,
                });
                Ok(())
            }
            StepKind::Wait => {
                let s = step.number("seconds").unwrap_or(1.0).max(0.0);
                self.active = Some(Active::Wait {
                    until: world.time + s,
                });
                Ok(())
            }
            StepKind::Perception => {
                let q = step.text("question").ok_or("PERCEPTION needs 'question'")?;
                self.active = Some(Active::Perceive {
                    question: q.to_string(),
                });
                Ok(())
            }
            StepKind::Wipe => {
                let h = world.held.ok_or("nothing in hand to wipe with")?;
                let o = &world.objects[h.object];
                if !is_wiper(&o.type_name) {
                    return Err(format!("cannot wipe with {} (a {})", o.name, o.type_name));
                }
                let asset = step.text("asset").ok_or("WIPE needs 'asset'")?;
                let a = world
                    .asset(asset)
                    .ok_or_else(|| format!("there is no {asset} in the scene"))?;
                let top = a.top_center();
                let yaw = world.robot.base[2];
                let pose = Isometry3::from_parts(
                    Translation3::new(top.x, top.y, top.z + 0.03),
                    level(yaw),
                );
                let pose = nearer(world, pose, 0.55);
                let target = reach(world, ctx, &pose, 0.0)?;
                self.active = Some(Active::Joints {
                    target,
                    speed: 0.8,
                    then: Finish::Clean,
                });
                Ok(())
            }
            StepKind::Push | StepKind::Open | StepKind::Close => {
                if step.kind != StepKind::Push && world.held.is_some() {
                    return Err("the hand must be empty to grasp the handle".into());
                }
                let asset = step.text("asset").ok_or("the step needs 'asset'")?;
                if world.held.is_none() {
                    // An empty hand: the asset's situation says which arm presses or opens.
                    let found = self.found_asset.as_deref() == Some(asset);
                    let r = resolve(ctx.env, Target::Asset(asset), None, found, ctx.motion);
                    use_arm(world, ctx, r.hand);
                    self.notes.extend(r.notes);
                }
                let a = world
                    .asset(asset)
                    .ok_or_else(|| format!("there is no {asset} in the scene"))?;
                let s = a.shape.size();
                let center = a.pose * Point3::new(0.0, 0.0, s[2] * 0.6);
                let yaw = world.robot.base[2];
                let pose = nearer(
                    world,
                    Isometry3::from_parts(Translation3::from(center.coords), level(yaw)),
                    0.6,
                );
                let target = reach(world, ctx, &pose, 0.0)?;
                let then = match step.kind {
                    StepKind::Push => Finish::Dispense,
                    StepKind::Open => Finish::SetOpen(true),
                    _ => Finish::SetOpen(false),
                };
                self.active = Some(Active::Joints {
                    target,
                    speed: 1.0,
                    then,
                });
                Ok(())
            }
        }
    }

    /// Evaluates a CONDITION check; returns whether it holds and why.
    fn check(
        &self,
        check: &str,
        world: &World,
        ctx: &Context<'_>,
    ) -> Result<(bool, String), String> {
        let held = world.held.map(|h| world.objects[h.object].name.clone());
        let (name, arg) = match check.split_once('(') {
            Some((n, rest)) => (n.trim(), Some(rest.trim_end_matches(')').trim())),
            None => (check.trim(), None),
        };
        Ok(match (name, arg) {
            ("found", _) => (self.found.is_some(), "FIND found nothing".into()),
            ("perceived", _) => match self.perceived {
                Some(yes) => (
                    yes,
                    if yes {
                        "the visual check said yes".into()
                    } else {
                        "the visual check said no".into()
                    },
                ),
                None => (false, "no perception was made".into()),
            },
            ("hand_empty", _) => (
                held.is_none(),
                held.map(|h| format!("the hand holds {h}"))
                    .unwrap_or_else(|| "the hand is empty".into()),
            ),
            ("holding", Some(x)) => {
                let ok = world.held.is_some_and(|h| matches(world, h.object, x));
                (
                    ok,
                    held.map(|h| format!("the hand holds {h}"))
                        .unwrap_or_else(|| "the hand is empty".into()),
                )
            }
            ("at", Some(loc)) => {
                let p = ctx
                    .env
                    .location(loc)
                    .and_then(|l| l.position)
                    .ok_or_else(|| format!("unknown location '{loc}'"))?;
                let d = ((p[0] - world.robot.base[0]).powi(2)
                    + (p[1] - world.robot.base[1]).powi(2))
                .sqrt();
                (d < 0.1, format!("the robot is {d:.2} m from {loc}"))
            }
            ("true", None) => (true, String::new()),
            _ => {
                return Err(format!(
                    "the mapping's CONDITION check '{check}' is unknown"
                ))
            }
        })
    }

    fn find_object(&self, object: &str, on: Option<&str>, world: &World) -> Result<usize, String> {
        let asset = match on {
            Some(a) => Some(
                world
                    .asset(a)
                    .ok_or_else(|| format!("object not found: there is no {a} in the scene"))?,
            ),
            None => None,
        };
        if let Some(a) = asset {
            if !a.open && a.kind == AssetKind::Container && a.openable {
                return Err(format!("object not found: the {} is closed", a.name));
            }
        }
        let cam = world.camera_pose();
        let mut best: Option<(f64, usize)> = None;
        for i in 0..world.objects.len() {
            if !matches(world, i, object) || world.held.is_some_and(|h| h.object == i) {
                continue;
            }
            if let Some(a) = asset {
                if !(world.is_on(i, a) || world.is_inside(i, a)) {
                    continue;
                }
            }
            let d = (world.object_center(i) - cam.translation.vector)
                .coords
                .norm();
            if d > FIND_RANGE {
                continue;
            }
            if best.is_none_or(|(bd, _)| d < bd - 1e-9) {
                best = Some((d, i));
            }
        }
        best.map(|(_, i)| i).ok_or_else(|| match on {
            Some(a) => format!("object not found: no {object} on the {a} in view"),
            None => format!("object not found: no {object} in view"),
        })
    }

    /// A world point for LOOK: an object, an asset, `held` (the object in hand), or a location (its first
    /// asset).
    fn point_of(
        &self,
        name: &str,
        world: &World,
        ctx: &Context<'_>,
    ) -> Result<Point3<f64>, String> {
        if let Some(i) = self.found.filter(|&i| matches(world, i, name)) {
            return Ok(world.object_center(i));
        }
        if let Some(i) = world.objects.iter().position(|o| o.name == name) {
            return Ok(world.object_center(i));
        }
        if let Some(a) = world.asset(name) {
            return Ok(a.top_center());
        }
        if name == "held" {
            // The mapping's word for the object in hand (PickUp and VisualCheck look into the hand).
            return match world.held {
                Some(h) => Ok(world.object_center(h.object)),
                None => Err("nothing in hand to look at".into()),
            };
        }
        if ctx.env.location(name).is_some() {
            if let Some(a) = ctx.env.assets_at(name).first().and_then(|a| world.asset(a)) {
                return Ok(a.top_center());
            }
            let b = world.robot.base;
            return Ok(Point3::new(b[0] + b[2].cos(), b[1] + b[2].sin(), 0.5));
        }
        Err(format!("nothing called '{name}' to look at"))
    }

    fn named_pose(
        &self,
        name: &str,
        world: &World,
        ctx: &Context<'_>,
    ) -> Result<Isometry3<f64>, String> {
        let arm = current_arm(world, ctx);
        let p: &NamedPose = arm
            .poses
            .get(name)
            .or_else(|| ctx.skills.poses.get(name))
            .ok_or_else(|| format!("the robot mapping has no pose '{name}'"))?;
        let local = super::world::scene_pose(p.position, Some(p.orientation));
        Ok(world.robot.base_pose() * local)
    }

    /// Whether, with the base at `base`, the hand can reach where it works on `name`: the object FIND
    /// found (its side facing the base, the tool level) or the asset (0.2 m above its top, as BRING
    /// above does by default). The world's base is
    /// moved for the test and put back.
    fn reachable_from(
        &self,
        name: &str,
        base: [f64; 3],
        world: &mut World,
        ctx: &Context<'_>,
    ) -> bool {
        let saved = world.robot.base;
        world.robot.base = base;
        let pose = if let Some(i) = self.found.filter(|&i| matches(world, i, name)) {
            let c = world.object_center(i);
            let d = Vector3::new(c.x - base[0], c.y - base[1], 0.0);
            let yaw = if d.norm() > 1e-6 { yaw_of(d) } else { base[2] };
            let s = world.objects[i].shape.size();
            let side = level(yaw) * Vector3::x() * (s[0].min(s[1]) / 2.0);
            Some(Isometry3::from_parts(
                Translation3::from(c.coords - side),
                level(yaw),
            ))
        } else {
            world.asset(name).map(|a| {
                let top = a.top_center();
                let d = Vector3::new(top.x - base[0], top.y - base[1], 0.0);
                let yaw = if d.norm() > 1e-6 { yaw_of(d) } else { base[2] };
                let held_h = world
                    .held
                    .map(|h| world.objects[h.object].shape.height())
                    .unwrap_or(0.0);
                Isometry3::from_parts(
                    Translation3::new(top.x, top.y, top.z + 0.2 + held_h / 2.0),
                    level(yaw),
                )
            })
        };
        let ok = pose.is_some_and(|p| reach(world, ctx, &p, 0.3).is_ok());
        world.robot.base = saved;
        ok
    }

    /// NAVIGATION near an object without a usable stop: the base stays where it is when the arm can make
    /// the grasp from there; otherwise it steps to the nearest stop (keeping its heading, at most
    /// [`STEP_CLOSER_RANGE`] away, clear of every asset) from which IK reaches both the pre-grasp and the
    /// grasp pose, as a mobile manipulator shuffles along a table. With no such stop, or when `name` is
    /// not the found object, it stays (and the grasp fails later, saying how far short the hand stops).
    fn stay_or_step_closer(
        &mut self,
        name: &str,
        why: String,
        world: &mut World,
        ctx: &mut Context<'_>,
    ) {
        if let Some(i) = self.found.filter(|&i| matches(world, i, name)) {
            if let Some(stop) = self.stop_in_reach(i, world, ctx) {
                let b = world.robot.base;
                let d = ((stop[0] - b[0]).powi(2) + (stop[1] - b[1]).powi(2)).sqrt();
                self.log(
                    world,
                    "steps closer",
                    format!(
                        "{why}; {} is out of the arm's reach from here: the base moves {d:.2} m to ({:.2}, {:.2})",
                        world.objects[i].name, stop[0], stop[1]
                    ),
                );
                self.active = Some(Active::Drive {
                    target: stop,
                    phase: 0,
                });
                return;
            }
        }
        self.log(world, "stays", format!("{why}: the base stays where it is"));
        self.next_with(world, Some(&*ctx));
    }

    /// Where the base should stand to grasp object `i`: `None` when it can from where it stands (or from
    /// nowhere nearby), else the nearest clear stop from which it can. Candidates lie on a 5 cm grid in
    /// the base frame, nearest first, so the choice is deterministic.
    fn stop_in_reach(
        &mut self,
        i: usize,
        world: &mut World,
        ctx: &Context<'_>,
    ) -> Option<[f64; 3]> {
        let b = world.robot.base;
        // A stop from which the object lies beyond the stretched arm cannot work: skip its IK (a sound
        // bound, so the stop found is the one the full search finds).
        let bound = ArmBound::of(world, ctx, i);
        let target = world.object_center(i);
        if bound.allows(b, &target) && self.grasp_reachable_from(i, b, world, ctx) {
            return None;
        }
        let step = 0.05;
        let n = (STEP_CLOSER_RANGE / step).round() as i32;
        let mut offsets: Vec<(f64, i32, i32)> = Vec::new();
        for fx in -n..=n {
            for ly in -n..=n {
                let d = step * f64::from(fx * fx + ly * ly).sqrt();
                if (fx, ly) != (0, 0) && d <= STEP_CLOSER_RANGE + 1e-9 {
                    offsets.push((d, fx, ly));
                }
            }
        }
        offsets.sort_by(|a, c| a.0.total_cmp(&c.0).then(a.1.cmp(&c.1)).then(a.2.cmp(&c.2)));
        let axes = level(b[2]);
        for (_, fx, ly) in offsets {
            let off = axes * Vector3::new(step * f64::from(fx), step * f64::from(ly), 0.0);
            let stop = [b[0] + off.x, b[1] + off.y, b[2]];
            let centre = Point3::new(stop[0], stop[1], 0.0);
            let clear = world
                .assets
                .iter()
                .all(|a| footprint_distance(a, &centre) >= BASE_RADIUS + BASE_CLEARANCE);
            let within = bound.allows(stop, &target);
            if clear && within && self.grasp_reachable_from(i, stop, world, ctx) {
                return Some(stop);
            }
        }
        None
    }

    /// How the robot, its base standing at `base` (x, y, yaw), would reach object `i` for a grasp as
    /// PickUp's steps do: `Ok(None)` straight from there, `Ok(Some(stop))` after NAVIGATION steps the base
    /// closer to `stop`, `Err(why)` (how far short the hand stops) when neither works. The world is left as
    /// it was. Used by the scene checks ([`crate::sim::reach_findings`]) so they judge as a run would.
    pub fn grasp_reach(
        world: &mut World,
        ctx: &Context<'_>,
        i: usize,
        base: [f64; 3],
    ) -> Result<Option<[f64; 3]>, String> {
        let mut run = ActionRun::new(String::new(), Vec::new());
        let (saved_base, saved_q, saved_tool) =
            (world.robot.base, world.robot.q.clone(), world.tool_link);
        world.robot.base = base;
        let bound = ArmBound::of(world, ctx, i);
        let short = bound.shortfall(base, &world.object_center(i));
        let out = if short.is_none() && run.grasp_reachable_from(i, base, world, ctx) {
            Ok(None)
        } else if let Some(stop) = run.stop_in_reach(i, world, ctx) {
            Ok(Some(stop))
        } else if let Some(d) = short {
            Err(format!(
                "it lies {d:.2} m beyond the stretched arm, and no stop within {STEP_CLOSER_RANGE} m is closer"
            ))
        } else {
            let plan = run.grasp_plan(i, world, ctx);
            Err(match reach(world, ctx, &plan.pre, 0.3) {
                Err(e) => e,
                Ok(q) => {
                    world.robot.q = q;
                    match reach(world, ctx, &plan.grasp, 0.3) {
                        Err(e) => format!("the grasp itself is {e}"),
                        Ok(_) => "the grasp is out of reach".to_string(),
                    }
                }
            })
        };
        world.robot.base = saved_base;
        world.robot.q = saved_q;
        world.tool_link = saved_tool;
        out
    }

    /// Whether, with the base at `base`, IK reaches the pre-grasp pose of object `i` and then, from
    /// there, its grasp pose (or the mapping's default pair when the situation's bring pose is out of
    /// reach), as the BRING steps will. The world and this run are left as they were.
    fn grasp_reachable_from(
        &mut self,
        i: usize,
        base: [f64; 3],
        world: &mut World,
        ctx: &Context<'_>,
    ) -> bool {
        let (saved_base, saved_q, saved_tool) =
            (world.robot.base, world.robot.q.clone(), world.tool_link);
        let (saved_plan, saved_notes) = (self.plan.take(), self.notes.len());
        world.robot.base = base;
        let plan = self.grasp_plan(i, world, ctx);
        let both = |world: &mut World, pre: &Isometry3<f64>, grasp: &Isometry3<f64>| {
            let Ok(q) = reach(world, ctx, pre, 0.3) else {
                return false;
            };
            let start = std::mem::replace(&mut world.robot.q, q);
            let ok = reach(world, ctx, grasp, 0.3).is_ok();
            world.robot.q = start;
            ok
        };
        let ok = both(world, &plan.pre, &plan.grasp)
            || plan
                .fallback
                .as_ref()
                .is_some_and(|(pre, grasp, _)| both(world, pre, grasp));
        world.robot.base = saved_base;
        world.robot.q = saved_q;
        world.tool_link = saved_tool;
        self.plan = saved_plan;
        self.notes.truncate(saved_notes);
        ok
    }

    /// The situation of the object FIND found (when it matches `name`) or of the asset `name`, and the
    /// point `nav_position` is measured from (the object's centre, the asset's base).
    fn target_situation(
        &mut self,
        name: &str,
        world: &World,
        ctx: &Context<'_>,
    ) -> Result<(Resolved, Point3<f64>), String> {
        let hand = world.held.map(|_| current_hand(world, ctx.motion));
        if let Some(i) = self.found.filter(|&i| matches(world, i, name)) {
            let type_name = world.objects[i].type_name.clone();
            let r = resolve(ctx.env, Target::Object(&type_name), hand, true, ctx.motion);
            return Ok((r, world.object_center(i)));
        }
        if let Some(a) = world.asset(name) {
            let found = self.found_asset.as_deref() == Some(name);
            let r = resolve(ctx.env, Target::Asset(name), hand, found, ctx.motion);
            return Ok((r, Point3::from(a.pose.translation.vector)));
        }
        Err(format!(
            "NAVIGATION near {name}: no {name} was found and there is no asset of that name"
        ))
    }

    /// How the tool grasps object `i`: the situation (choosing the arm when the hand is empty), the
    /// approach direction, the pre-grasp and grasp poses.
    fn grasp_plan(&mut self, i: usize, world: &mut World, ctx: &Context<'_>) -> GraspPlan {
        let hand = world.held.map(|_| current_hand(world, ctx.motion));
        let type_name = world.objects[i].type_name.clone();
        let r = resolve(ctx.env, Target::Object(&type_name), hand, true, ctx.motion);
        self.notes.extend(r.notes.iter().cloned());
        if world.held.is_none() {
            use_arm(world, ctx, r.hand);
        }
        let b = world.robot.base;
        let axes = level(b[2]);
        let c = world.object_center(i);
        let approach = match r.approach {
            Some(a) => axes * Vector3::new(a[0], a[1], a[2]),
            None => {
                let d = Vector3::new(c.x - b[0], c.y - b[1], 0.0);
                if d.norm() > 1e-6 {
                    d.normalize()
                } else {
                    axes * Vector3::x()
                }
            }
        };
        let fraction = ctx
            .motion
            .defaults
            .grasp_depths
            .get(&r.grasp_type)
            .copied()
            .unwrap_or(0.75);
        let s = world.objects[i].shape.size();
        let horizontal = (approach.x * approach.x + approach.y * approach.y).sqrt();
        let depth = fraction * (horizontal * s[0].min(s[1]) / 2.0 + approach.z.abs() * s[2] / 2.0);
        // The approach direction is how the tool moves, not where it points: the tool faces the object
        // from the base (level), unless the situation's bring_orientation says otherwise.
        let toward = Vector3::new(c.x - b[0], c.y - b[1], 0.0);
        let rot0 = level(if toward.norm() > 1e-6 {
            yaw_of(toward)
        } else {
            b[2]
        });
        let mut rot = rot0;
        // The tool closes `depth` short of the centre along the direction its fingers point (its x axis),
        // centred across the object: the fingers stand either side of it, around its wall, however the
        // hand moved in.
        let grasp_at = c.coords - rot0 * Vector3::x() * depth;
        let pre0 = Isometry3::from_parts(
            Translation3::from(grasp_at - approach * ctx.motion.defaults.approach_distance),
            rot0,
        );
        let grasp0 = Isometry3::from_parts(Translation3::from(grasp_at), rot0);
        let fallback = r.bring.as_ref().map(|bp| {
            (
                pre0,
                grasp0,
                out_of_reach_note(&r, &bring_fields(bp), "pre-grasp pose"),
            )
        });
        let pre = match &r.bring {
            Some(bp) => {
                let frame = bring_frame(
                    bp,
                    world,
                    ctx,
                    &Isometry3::from_parts(Translation3::from(c.coords), axes),
                );
                if let Some(q) = bp.orientation {
                    rot = frame.rotation * super::world::scene_pose([0.0; 3], Some(q)).rotation;
                }
                let p = frame * Point3::from(Vector3::from(bp.position));
                Isometry3::from_parts(Translation3::from(p.coords), rot)
            }
            None => pre0,
        };
        GraspPlan {
            object: i,
            situation: r,
            approach,
            depth,
            pre,
            grasp: Isometry3::from_parts(Translation3::from(grasp_at), rot),
            fallback,
        }
    }

    /// The direction (world) PICK lifts in: the object's depart direction, else the detach direction of
    /// the asset it was found on, else the mapping's default.
    fn depart_direction(&mut self, world: &World, ctx: &Context<'_>) -> Vector3<f64> {
        let axes = level(world.robot.base[2]);
        let v = |d: [f64; 3]| (axes * Vector3::new(d[0], d[1], d[2])).normalize();
        let hand = Some(current_hand(world, ctx.motion));
        let object = match &self.plan {
            Some(p) => Some(p.situation.clone()),
            None => world.held.map(|h| {
                let t = world.objects[h.object].type_name.clone();
                resolve(ctx.env, Target::Object(&t), hand, true, ctx.motion)
            }),
        };
        if let Some(d) = object.as_ref().and_then(|r| r.depart) {
            return v(d);
        }
        if let Some(asset) = self.found_on.clone() {
            let found = self.found_asset.as_deref() == Some(asset.as_str());
            let r = resolve(ctx.env, Target::Asset(&asset), hand, found, ctx.motion);
            if let Some(d) = r.detach {
                // Only the detach direction is read here: notes about its other fields (a bring pose in
                // the frame of a FIND that did not look for the asset) belong to the steps that use them.
                return v(d);
            }
        }
        v(ctx.motion.defaults.depart_direction)
    }

    /// The situation of the asset `asset` for the hand in use, noting what it cannot use.
    fn asset_situation(&mut self, asset: &str, world: &World, ctx: &Context<'_>) -> Resolved {
        let hand = world.held.map(|_| current_hand(world, ctx.motion));
        let found = self.found_asset.as_deref() == Some(asset);
        let r = resolve(ctx.env, Target::Asset(asset), hand, found, ctx.motion);
        self.notes.extend(r.notes.iter().cloned());
        r
    }

    /// The tool pose a BRING step asks for, and the mapping's default pose to use instead when that pose
    /// comes from the situation and IK cannot reach it.
    fn bring_target(
        &mut self,
        step: &Step,
        world: &mut World,
        ctx: &Context<'_>,
    ) -> Result<(Isometry3<f64>, Option<Fallback>), String> {
        let to = step.text("to").ok_or("BRING needs 'to'")?;
        let base = world.robot.base;
        match to {
            "pre_grasp" | "grasp" => {
                let object = step
                    .text("object")
                    .ok_or("BRING to a grasp needs 'object'")?;
                let i = self
                    .found
                    .filter(|&i| matches(world, i, object))
                    .ok_or_else(|| format!("no {object} was found to reach for"))?;
                if self.plan.as_ref().is_none_or(|p| p.object != i) {
                    let plan = self.grasp_plan(i, world, ctx);
                    self.plan = Some(plan);
                }
                let plan = self.plan.as_ref().expect("just set");
                let pick = |pre: Isometry3<f64>, grasp: Isometry3<f64>| {
                    if to == "pre_grasp" {
                        pre
                    } else {
                        grasp
                    }
                };
                let fallback = plan.fallback.as_ref().map(|(pre, grasp, note)| Fallback {
                    pose: pick(*pre, *grasp),
                    note: note.clone(),
                    swap_plan: true,
                });
                Ok((pick(plan.pre, plan.grasp), fallback))
            }
            "above" => {
                let asset = step.text("asset").ok_or("BRING above needs 'asset'")?;
                let r = self.asset_situation(asset, world, ctx);
                let a = world
                    .asset(asset)
                    .ok_or_else(|| format!("there is no {asset} in the scene"))?;
                let h = step.number("height").unwrap_or(0.2);
                let top = a.top_center();
                let d = Vector3::new(top.x - base[0], top.y - base[1], 0.0);
                let yaw = if d.norm() > 1e-6 { yaw_of(d) } else { base[2] };
                let held_h = world
                    .held
                    .map(|h| world.objects[h.object].shape.height())
                    .unwrap_or(0.0);
                let default = Isometry3::from_parts(
                    Translation3::new(top.x, top.y, top.z + h + held_h / 2.0),
                    level(yaw),
                );
                if let Some(bp) = &r.bring {
                    return Ok((
                        bring_pose(bp, world, ctx, &top, yaw),
                        Some(Fallback {
                            pose: default,
                            note: out_of_reach_note(
                                &r,
                                &bring_fields(bp),
                                &format!("pose above the {asset}"),
                            ),
                            swap_plan: false,
                        }),
                    ));
                }
                Ok((default, None))
            }
            "place" | "pre_place" => {
                let asset = step.text("asset").ok_or("BRING to place needs 'asset'")?;
                let r = if to == "pre_place" {
                    self.asset_situation(asset, world, ctx)
                } else {
                    let hand = world.held.map(|_| current_hand(world, ctx.motion));
                    let found = self.found_asset.as_deref() == Some(asset);
                    resolve(ctx.env, Target::Asset(asset), hand, found, ctx.motion)
                };
                let a = world
                    .asset(asset)
                    .ok_or_else(|| format!("there is no {asset} in the scene"))?;
                let h = world.held.ok_or("nothing in hand to place")?;
                let top = a.top_center();
                let offset_z = -(h.offset.translation.z);
                let d = Vector3::new(top.x - base[0], top.y - base[1], 0.0);
                let yaw = if d.norm() > 1e-6 { yaw_of(d) } else { base[2] };
                let pose = Isometry3::from_parts(
                    Translation3::new(top.x, top.y, top.z + offset_z + 0.005),
                    level(yaw),
                );
                let place = nearer(world, pose, 0.55);
                if to == "place" {
                    return Ok((place, None));
                }
                // Before the final motion along the attach direction.
                let at = r.attach;
                let dir = (level(base[2]) * Vector3::new(at[0], at[1], at[2])).normalize();
                let default = Isometry3::from_parts(
                    Translation3::from(
                        place.translation.vector - dir * ctx.motion.defaults.attach_distance,
                    ),
                    place.rotation,
                );
                if let Some(bp) = &r.bring {
                    return Ok((
                        bring_pose(bp, world, ctx, &top, yaw),
                        Some(Fallback {
                            pose: default,
                            note: out_of_reach_note(&r, &bring_fields(bp), "pre-place pose"),
                            swap_plan: false,
                        }),
                    ));
                }
                Ok((default, None))
            }
            named => Ok((self.named_pose(named, world, ctx)?, None)),
        }
    }
}

/// The world pose of a bring frame; `found` is the `{find_result}` frame.
fn bring_frame(
    bp: &BringPose,
    world: &World,
    ctx: &Context<'_>,
    found: &Isometry3<f64>,
) -> Isometry3<f64> {
    match &bp.frame {
        BringFrame::FindResult => *found,
        BringFrame::Base => world.robot.base_pose(),
        BringFrame::Location(l) => ctx
            .env
            .location(l)
            .and_then(|l| {
                l.position
                    .map(|p| super::world::scene_pose(p, l.orientation))
            })
            .unwrap_or_else(|| world.robot.base_pose()),
    }
}

/// The tool pose a situation's bring pose asks for at an asset whose found point is `top`; without an
/// orientation the tool is level, facing `yaw`.
fn bring_pose(
    bp: &BringPose,
    world: &World,
    ctx: &Context<'_>,
    top: &Point3<f64>,
    yaw: f64,
) -> Isometry3<f64> {
    let found = Isometry3::from_parts(Translation3::from(top.coords), level(world.robot.base[2]));
    let frame = bring_frame(bp, world, ctx, &found);
    let p = frame * Point3::from(Vector3::from(bp.position));
    let rot = match bp.orientation {
        Some(q) => frame.rotation * super::world::scene_pose([0.0; 3], Some(q)).rotation,
        None => level(yaw),
    };
    Isometry3::from_parts(Translation3::from(p.coords), rot)
}

/// The situation fields a bring pose came from, for notes.
fn bring_fields(bp: &BringPose) -> String {
    match bp.orientation {
        Some(q) => format!(
            "bring_position {:?} / bring_orientation {:?}",
            bp.position, q
        ),
        None => format!("bring_position {:?}", bp.position),
    }
}

/// The note for a situation value this robot cannot reach (one wording per target and field, so a run
/// records it once).
fn out_of_reach_note(r: &Resolved, field: &str, what: &str) -> String {
    format!(
        "{}: {field} is out of this robot's reach (IK cannot reach the {what} it asks for); the mapping's default is used",
        r.source.as_deref().unwrap_or("situation")
    )
}

/// The hand whose tool the world grasps with now.
fn current_hand(world: &World, motion: &MotionMap) -> Hand {
    let name = &world.robot.model.links[world.tool_link].name;
    motion.hand_of_tool(name).unwrap_or(motion.defaults.hand)
}

/// The arm the world grasps with now (the skills file's `arm` if the motion map names none).
fn current_arm(world: &World, ctx: &Context<'_>) -> Arm {
    let hand = current_hand(world, ctx.motion);
    match ctx
        .motion
        .arms
        .get(&hand)
        .or_else(|| ctx.motion.arms.values().next())
    {
        Some(a) => a.clone(),
        None => Arm {
            tool_link: ctx.skills.tool_link.clone(),
            gripper_joint: ctx.skills.gripper_joint.clone(),
            gripper_range: ctx.skills.gripper_range,
            ik_seeds: ctx.skills.ik_seeds.clone(),
            poses: ctx.skills.poses.clone(),
        },
    }
}

/// Switches the grasping arm to `hand` (only ever called with an empty hand).
fn use_arm(world: &mut World, ctx: &Context<'_>, hand: Hand) {
    if world.held.is_some() {
        return;
    }
    if let Some(arm) = ctx.motion.arms.get(&hand) {
        if let Some(l) = world.robot.model.link(&arm.tool_link) {
            world.tool_link = l;
        }
    }
}

/// A vector rounded to 1e-3 for the trace (what the tests and readers compare).
fn round3(v: Vector3<f64>) -> [f64; 3] {
    let r = |x: f64| (x * 1000.0).round() / 1000.0 + 0.0;
    [r(v.x), r(v.y), r(v.z)]
}

/// Whether object `i` is `name` or of type `name`.
fn matches(world: &World, i: usize, name: &str) -> bool {
    world.objects[i].name == name || world.objects[i].type_name == name
}

fn is_wiper(type_name: &str) -> bool {
    ["cloth", "sponge", "towel", "rag"]
        .iter()
        .any(|w| type_name.contains(w))
}

/// The gripper position at which the closing fingers meet object `i`'s sides rather than closing through
/// it: the object's half width across the fingers less where the finger's inner face sits at position 0
/// (its joint's offset along the closing axis minus half the finger's thickness), kept within the
/// gripper's `(open, closed)` range.
fn contact_opening(world: &World, g: usize, i: usize, (open, closed): (f64, f64)) -> f64 {
    let model = &world.robot.model;
    let j = &model.joints[g];
    let axis = j.axis;
    let offset = j.origin.translation.vector.dot(&axis).abs();
    let thickness = model.links[j.child]
        .visuals
        .iter()
        .map(|v| match v.shape {
            crate::robot::Shape::Box { size } => {
                let a = v.origin.rotation.inverse() * axis;
                (a.x.abs() * size[0] + a.y.abs() * size[1] + a.z.abs() * size[2]) / 2.0
            }
            crate::robot::Shape::Cylinder { radius, .. }
            | crate::robot::Shape::Capsule { radius, .. }
            | crate::robot::Shape::Sphere { radius } => radius,
        })
        .fold(0.0, f64::max);
    let s = world.objects[i].shape.size();
    let half = s[0].min(s[1]) / 2.0;
    let touch = half - (offset - thickness) + 0.001;
    let (lo, hi) = if open < closed {
        (open, closed)
    } else {
        (closed, open)
    };
    // Closing moves from `open` towards `closed`: the contact lies between them.
    let q = closed + (touch - closed.abs()) * (open - closed).signum();
    q.clamp(lo, hi)
}

/// Horizontal distance from a point to an asset's footprint (0 inside it).
fn footprint_distance(a: &super::world::AssetBody, p: &Point3<f64>) -> f64 {
    let local = a.pose.inverse() * p;
    let s = a.shape.size();
    match a.shape {
        super::world::BodyShape::Box(_) => {
            let dx = (local.x.abs() - s[0] / 2.0).max(0.0);
            let dy = (local.y.abs() - s[1] / 2.0).max(0.0);
            (dx * dx + dy * dy).sqrt()
        }
        _ => ((local.x * local.x + local.y * local.y).sqrt() - s[0] / 2.0).max(0.0),
    }
}

fn distance_2d(p: &Point3<f64>, base: [f64; 3]) -> f64 {
    ((p.x - base[0]).powi(2) + (p.y - base[1]).powi(2)).sqrt()
}

/// Pulls a target towards the robot so it is at most `max` metres (horizontally) from the base.
fn nearer(world: &World, pose: Isometry3<f64>, max: f64) -> Isometry3<f64> {
    let b = world.robot.base;
    let p = pose.translation.vector;
    let d = Vector3::new(p.x - b[0], p.y - b[1], 0.0);
    if d.norm() <= max {
        return pose;
    }
    let q = Vector3::new(b[0], b[1], p.z) + d.normalize() * max;
    Isometry3::from_parts(Translation3::from(q), pose.rotation)
}

/// Where a grasp of one object can be made from, as far as the stretched arms tell: for each arm that
/// may make it, the shoulder's offset in the base's plane and how far from it the tool can close on the
/// object. `None` inside: no sound bound for this robot (nothing is ruled out).
struct ArmBound(Option<Vec<([f64; 2], f64)>>);

impl ArmBound {
    fn of(world: &World, ctx: &Context<'_>, i: usize) -> ArmBound {
        // Only the grasp pose is bounded (it is at the object whatever the situation's bring pose says;
        // a stop must reach both it and the pre-grasp pose). Every arm the grasp may use (hand_laterality picks one) counts.
        let mut tools = vec![world.tool_link];
        tools.extend(
            ctx.motion
                .arms
                .values()
                .filter_map(|a| world.robot.model.link(&a.tool_link)),
        );
        // The tool closes at most this far from the object's centre (the grasp depth's bound).
        let s = world.objects[i].shape.size();
        let deepest = ctx
            .motion
            .defaults
            .grasp_depths
            .values()
            .copied()
            .fold(1.0_f64, f64::max);
        let half = deepest * s[0].max(s[1]).max(s[2]) / 2.0;
        ArmBound(
            tools
                .iter()
                .map(|&t| {
                    planar_arm_bound(world, t).map(|(sh, arm)| (sh, arm + half + ARM_BOUND_SLACK))
                })
                .collect(),
        )
    }

    /// The shortest planar distance from a shoulder to `target` beyond what that arm reaches, with the
    /// base at `stop`: `None` when some arm may reach (or there is no bound).
    fn shortfall(&self, stop: [f64; 3], target: &Point3<f64>) -> Option<f64> {
        let bs = self.0.as_ref()?;
        let axes = level(stop[2]);
        bs.iter()
            .map(|(shoulder, reach)| {
                let sh = axes * Vector3::new(shoulder[0], shoulder[1], 0.0);
                let d = ((target.x - stop[0] - sh.x).powi(2) + (target.y - stop[1] - sh.y).powi(2))
                    .sqrt();
                d - reach
            })
            .fold(None, |m: Option<f64>, v| Some(m.map_or(v, |m| m.min(v))))
            .filter(|v| *v > 0.0)
    }

    fn allows(&self, stop: [f64; 3], target: &Point3<f64>) -> bool {
        self.shortfall(stop, target).is_none()
    }
}

/// Metres added to the stretched arm's length before a stop is ruled out (IK's position tolerance,
/// with a margin).
const ARM_BOUND_SLACK: f64 = 0.02;

/// The shoulder's offset in the base's plane and the stretched arm's length beyond it (joint offsets
/// after the shoulder, plus prismatic travel), so a target farther than that from the shoulder in the
/// plane is out of reach whatever the joints do. `None` when the joints before the shoulder could move
/// it in the plane (anything but fixed joints and vertical prismatic ones): then nothing is ruled out.
fn planar_arm_bound(world: &World, tool: usize) -> Option<([f64; 2], f64)> {
    let model = &world.robot.model;
    let mut joints = Vec::new();
    let mut link = tool;
    while let Some(j) = model.parent_joint.get(link).copied().flatten() {
        joints.push(j);
        link = model.joints[j].parent;
        if joints.len() > model.joints.len() {
            return None;
        }
    }
    joints.reverse();
    let k = joints.iter().position(|&j| {
        matches!(
            model.joints[j].kind,
            JointKind::Revolute | JointKind::Continuous
        )
    })?;
    let rest = model.rest_positions();
    let poses = model.link_poses(&Isometry3::identity(), &rest);
    for &j in &joints[..k] {
        let jt = &model.joints[j];
        match jt.kind {
            JointKind::Fixed => {}
            JointKind::Prismatic => {
                let axis = (poses[jt.parent] * jt.origin).rotation * jt.axis;
                if axis.x.abs() > 1e-9 || axis.y.abs() > 1e-9 {
                    return None;
                }
            }
            _ => return None,
        }
    }
    let s = poses[model.joints[joints[k]].child].translation.vector;
    let arm: f64 = joints[k + 1..]
        .iter()
        .map(|&j| {
            let jt = &model.joints[j];
            let travel = if jt.kind == JointKind::Prismatic {
                jt.limits.0.abs().max(jt.limits.1.abs())
            } else {
                0.0
            };
            jt.origin.translation.vector.norm() + travel
        })
        .sum();
    Some(([s.x, s.y], arm))
}

/// Solves IK for the tool to reach `pose`; an error says how far short it falls.
fn reach(
    world: &World,
    ctx: &Context<'_>,
    pose: &Isometry3<f64>,
    orientation_weight: f64,
) -> Result<Vec<f64>, String> {
    let skills = ctx.skills;
    let arm = current_arm(world, ctx);
    let model = &world.robot.model;
    let root = model
        .link(&skills.chain_root)
        .ok_or_else(|| format!("the robot has no link '{}'", skills.chain_root))?;
    let chain = model
        .chain(root, world.tool_link)
        .ok_or("the tool link is not below the chain root")?;
    let opts = IkOptions {
        orientation_weight: orientation_weight.max(0.0),
        position_tolerance: 0.01,
        orientation_tolerance: 0.15,
        ..IkOptions::default()
    };
    let base = world.robot.base_pose();
    let mut best = solve_ik(
        model,
        &base,
        &chain,
        world.tool_link,
        pose,
        &world.robot.q,
        &opts,
    );
    // The current configuration may sit in a poor basin (a stretched arm is singular): try the mapping's
    // seed configurations in order, deterministically.
    for seed in &arm.ik_seeds {
        if best.converged {
            break;
        }
        let mut q0 = world.robot.q.clone();
        for (name, v) in seed {
            if let Some(j) = model.joint(name) {
                q0[j] = model.joints[j].clamp(*v);
            }
        }
        let sol = solve_ik(model, &base, &chain, world.tool_link, pose, &q0, &opts);
        if sol.converged || sol.position_error < best.position_error {
            best = sol;
        }
    }
    if !best.converged {
        let p = pose.translation.vector;
        return Err(format!(
            "target out of reach: the hand stops {:.2} m short of ({:.2}, {:.2}, {:.2})",
            best.position_error, p.x, p.y, p.z
        ));
    }
    Ok(best.q)
}

/// Head pan and tilt that point the camera at `p`, other joints unchanged.
fn look_joints(world: &World, skills: &SkillMap, p: &Point3<f64>) -> Result<Vec<f64>, String> {
    let model = &world.robot.model;
    let pan = model
        .joint(&skills.head_joints.0)
        .ok_or("the robot has no head pan joint")?;
    let tilt = model
        .joint(&skills.head_joints.1)
        .ok_or("the robot has no head tilt joint")?;
    let mut q = world.robot.q.clone();
    // Two fixed-point passes: pan from the pan joint's frame, then tilt from the tilt joint's frame.
    for _ in 0..3 {
        let poses = model.link_poses(&world.robot.base_pose(), &q);
        let pj = &model.joints[pan];
        let frame = poses[pj.parent] * pj.origin;
        let local = frame.inverse() * p;
        q[pan] = pj.clamp(local.y.atan2(local.x));
        let poses = model.link_poses(&world.robot.base_pose(), &q);
        let tj = &model.joints[tilt];
        let frame = poses[tj.parent] * tj.origin;
        let local = frame.inverse() * p;
        let horizontal = (local.x * local.x + local.y * local.y).sqrt();
        q[tilt] = tj.clamp((-local.z).atan2(horizontal));
    }
    Ok(q)
}

/// A PUSH on a dispenser fills every container standing on it.
fn dispense(world: &mut World, asset: &str) {
    let Some(a) = world.asset(asset).cloned() else {
        return;
    };
    let Some(kind) = a.dispenses.clone() else {
        return;
    };
    for i in 0..world.objects.len() {
        if world.is_on(i, &a) {
            let o = &mut world.objects[i];
            o.liquid = 0.2;
            o.liquid_kind = kind.clone();
        }
    }
}
