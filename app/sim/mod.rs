//! The simulated cafe robot: a rapier3d world built from a scene, the robot's URDF and skill mapping,
//! low-level step controllers, visual-condition evaluators, and runs of trees in it.
//!
//! Deterministic: a fixed physics step, a fixed tick, seeded randomness and insertion-ordered bodies give
//! the same trace and final poses on every run.

pub mod claims;
mod experiment;
mod perception;
mod reach;
mod run;
mod situation;
mod skills;
mod steps;
mod view;
mod world;

pub use experiment::{
    run_trial, run_trial_observed, run_trial_with, table, totals, Check, Criterion, Experiment,
    TrialResult,
};
pub use perception::{
    places_of, Deferred, GroundTruth, Judgement, Misjudging, PendingQuestion, Perception,
    PerceptionSpec, Question, Scripted, PERCEPTION_SEED, PERSON,
};
pub use reach::{reach_findings, ReachChecker};
pub use run::{
    Deed, Evidence, Limit, Limits, Outcome, Setup, SimEvent, SimNote, SimRun, VisualRecord,
    CAFE_BOT_SKILLS, CAFE_BOT_URDF, PHYSICS_PER_TICK, TICK_DT,
};
pub use situation::{
    resolve as resolve_situation, Arm, BringFrame, BringPose, Defaults, Hand, MotionMap, Resolved,
    Target,
};
pub use skills::{NamedPose, SkillError, SkillMap, Step, StepKind, StepSpec};
pub use steps::{ActionRun, Progress, StepEvent, FIND_RANGE, GRASP_TOLERANCE, STEP_CLOSER_RANGE};
pub use view::{head_camera, head_camera_at, overview_camera, scene_of, scene_of_snapshot};
pub use world::{
    from_pose, scene_pose, to_pose, AssetBody, AssetKind, BodyShape, Held, ObjectBody, RobotState,
    Snapshot, World, WorldError, PHYSICS_DT,
};
