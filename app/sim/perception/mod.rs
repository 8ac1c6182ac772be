//! Visual conditions: the interface `VisualCheck` and `GoalCheck` call with their free-form text, and the
//! evaluators behind it.
//!
//! - [`GroundTruth`] reads the text as a claim about the simulated world ([`super::claims`]) and answers
//!   from the world's state with the facts it used; text outside the claim grammar cannot be judged (the
//!   node then fails with a reason that says what was understood).
//! - [`Scripted`] answers from a file, for tests.
//! - [`Misjudging`] wraps ground truth with the paper's failure: the stain of an empty cup is taken for
//!   liquid with a given probability, in every claim about its liquid or emptiness.
//! - [`PerceptionSpec`] is the one place where a perception named by the user (`truth`, `misjudge:0.2`,
//!   `scripted:FILE`, `vlm`, `ask`) becomes an evaluator.
//!
//! - [`Deferred`] answers nothing itself: it keeps the question with what the head camera saw and waits
//!   for the caller (a VLM evaluator running asynchronously) to answer. The run freezes meanwhile, so the
//!   time a model takes never changes the trace.

mod spec;

pub use spec::{PerceptionSpec, PERCEPTION_SEED, PERSON};

use super::claims::{self, Claim, Place, Verdict};
use super::world::World;
use crate::exec::SplitMix64;
use crate::render::{Camera, RenderScene};
use crate::scene::Environment;

/// A yes/no question about what the robot's camera sees.
#[derive(Debug, Clone, PartialEq)]
pub struct Question {
    /// The node's free-form text, e.g. `the cup contains liquid`.
    pub text: String,
    /// The object the robot holds or last found, which "the cup" refers to.
    pub focus: Option<usize>,
}

/// An evaluator's answer.
#[derive(Debug, Clone, PartialEq)]
pub enum Judgement {
    /// The statement holds, with the reason.
    Yes(String),
    /// The statement does not hold, with the reason.
    No(String),
    /// The evaluator cannot tell; the node fails with this reason.
    CannotJudge(String),
    /// Still working (a model call in flight); ask again on a later tick.
    Pending,
}

/// Something that answers visual questions.
pub trait Perception: Send {
    /// A short name for tables and traces (`truth`, `scripted`, `vlm`).
    fn name(&self) -> String;
    /// Answers (or starts answering) `q` about `world` as seen from the robot's head camera.
    fn judge(&mut self, q: &Question, world: &World) -> Judgement;
    /// The question waiting for an answer from outside, if this evaluator defers ([`Deferred`]).
    fn pending(&self) -> Option<&PendingQuestion> {
        None
    }
    /// Answers the pending question; false when nothing was pending.
    fn answer(&mut self, judgement: Judgement) -> bool {
        let _ = judgement;
        false
    }
}

/// A question a [`Deferred`] evaluator waits on, with the view at the moment it was asked, so the caller
/// renders exactly what the robot saw.
#[derive(Debug, Clone, PartialEq)]
pub struct PendingQuestion {
    /// The question.
    pub question: Question,
    /// The world as primitives when the question was asked.
    pub scene: RenderScene,
    /// The robot's head camera then.
    pub camera: Camera,
    /// Simulated seconds then.
    pub time: f64,
}

/// An evaluator whose answers come from outside (a VLM call made by the app or the CLI).
///
/// The first time a question is asked it is kept as [`PendingQuestion`] and answered
/// [`Judgement::Pending`]; the run then stands still until [`Perception::answer`] supplies the judgement,
/// which the repeated question receives. Every question is deferred, so a run's trace depends only on the
/// answers, never on how long they took.
#[derive(Debug, Clone, Default)]
pub struct Deferred {
    name: String,
    pending: Option<PendingQuestion>,
    ready: Option<(String, Judgement)>,
}

impl Deferred {
    /// A deferring evaluator named `name` in tables and traces (e.g. `vlm:gpt-4o`).
    pub fn new(name: impl Into<String>) -> Deferred {
        Deferred {
            name: name.into(),
            pending: None,
            ready: None,
        }
    }
}

impl Perception for Deferred {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn judge(&mut self, q: &Question, world: &World) -> Judgement {
        if let Some((text, _)) = &self.ready {
            if *text == q.text {
                return self
                    .ready
                    .take()
                    .map(|(_, j)| j)
                    .unwrap_or(Judgement::Pending);
            }
        }
        if self.pending.is_none() {
            self.pending = Some(PendingQuestion {
                question: q.clone(),
                scene: super::view::scene_of(world, None),
                camera: super::view::head_camera(world),
                time: world.time,
            });
        }
        Judgement::Pending
    }

    fn pending(&self) -> Option<&PendingQuestion> {
        self.pending.as_ref()
    }

    fn answer(&mut self, judgement: Judgement) -> bool {
        match self.pending.take() {
            Some(p) if judgement != Judgement::Pending => {
                self.ready = Some((p.question.text, judgement));
                true
            }
            Some(p) => {
                self.pending = Some(p);
                false
            }
            None => false,
        }
    }
}

/// Answers from the simulator's state: the question is read as a claim ([`super::claims`]) and checked
/// against the world, every answer with the facts it rests on. Text outside the claim grammar cannot be
/// judged, and the reason says which words were understood.
///
/// Built with [`GroundTruth::for_scene`] it also knows the scene's locations ("the robot is at
/// table_area"); the plain value `GroundTruth` knows the world only (assets, objects, the robot).
#[derive(Debug, Clone, Default)]
pub struct GroundTruth {
    places: Vec<Place>,
}

/// The ground-truth evaluator without the scene's locations, usable as a plain value (`Box::new(GroundTruth)`)
/// as it was before it learned about locations.
#[allow(non_upper_case_globals)]
pub const GroundTruth: GroundTruth = GroundTruth { places: Vec::new() };

/// The locations of a scene, for claims about where the robot is.
pub fn places_of(env: &Environment) -> Vec<Place> {
    env.location_names()
        .into_iter()
        .filter_map(|name| {
            let l = env.location(name)?;
            Some(Place {
                name: name.to_string(),
                position: l.position?,
                assets: env
                    .assets_at(name)
                    .into_iter()
                    .map(str::to_string)
                    .collect(),
            })
        })
        .collect()
}

/// A judgement with its reason: the evidence, then how the claim was read.
fn to_judgement(claim: &Claim, verdict: &Verdict, prefix: &str) -> Judgement {
    let reason = format!("{prefix}{} (read as: {claim})", verdict.evidence.join("; "));
    if verdict.yes {
        Judgement::Yes(reason)
    } else {
        Judgement::No(reason)
    }
}

impl GroundTruth {
    /// A ground-truth evaluator that knows the scene's locations.
    pub fn for_scene(env: &Environment) -> GroundTruth {
        GroundTruth {
            places: places_of(env),
        }
    }

    /// Judges with the world's true state, without the scene's locations; used by callers that hold only
    /// a world.
    pub fn truth(q: &Question, world: &World) -> Judgement {
        GroundTruth::default().judge_world(q, world)
    }

    /// Judges `q` with the world's true state.
    pub fn judge_world(&self, q: &Question, world: &World) -> Judgement {
        let claim = match claims::understand(&q.text, world, &self.places) {
            Ok(c) => c,
            Err(why) => return Judgement::CannotJudge(why),
        };
        match claims::judge(&claim, world, q.focus, &self.places, &[]) {
            Ok(j) => to_judgement(&claim, &j.verdict, ""),
            Err(why) => Judgement::CannotJudge(format!(
                "cannot judge \"{}\" (read as: {claim}): {why}",
                q.text.trim()
            )),
        }
    }
}

impl Perception for GroundTruth {
    fn name(&self) -> String {
        "truth".into()
    }

    fn judge(&mut self, q: &Question, world: &World) -> Judgement {
        self.judge_world(q, world)
    }
}

/// Ground truth with the paper's failure mode: when a claim looks at the liquid or emptiness of an object
/// that is empty but stained, in whatever phrasing and negated or not, the stain is taken for liquid with
/// probability `rate`, from a seeded random source (one draw per such question).
#[derive(Debug, Clone)]
pub struct Misjudging {
    /// Probability of the misjudgement, 0 to 1.
    pub rate: f64,
    rng: SplitMix64,
    truth: GroundTruth,
}

impl Misjudging {
    /// A misjudging evaluator with its own seed (without the scene's locations).
    pub fn new(rate: f64, seed: u64) -> Self {
        Misjudging {
            rate,
            rng: SplitMix64::new(seed),
            truth: GroundTruth::default(),
        }
    }

    /// A misjudging evaluator that knows the scene's locations.
    pub fn for_scene(rate: f64, seed: u64, env: &Environment) -> Self {
        Misjudging {
            truth: GroundTruth::for_scene(env),
            ..Misjudging::new(rate, seed)
        }
    }
}

impl Perception for Misjudging {
    fn name(&self) -> String {
        format!("truth+misjudge({})", self.rate)
    }

    fn judge(&mut self, q: &Question, world: &World) -> Judgement {
        let places = &self.truth.places;
        let claim = match claims::understand(&q.text, world, places) {
            Ok(c) => c,
            Err(_) => return self.truth.judge_world(q, world),
        };
        let Ok(truth) = claims::judge(&claim, world, q.focus, places, &[]) else {
            return self.truth.judge_world(q, world);
        };
        let stained_empty: Vec<usize> = truth
            .examined
            .iter()
            .copied()
            .filter(|&i| world.objects[i].stained && world.objects[i].liquid <= 1e-4)
            .collect();
        if stained_empty.is_empty() {
            return to_judgement(&claim, &truth.verdict, "");
        }
        if self.rng.next_f64() >= self.rate {
            return to_judgement(&claim, &truth.verdict, "");
        }
        match claims::judge(&claim, world, q.focus, places, &stained_empty) {
            Ok(seen) => {
                let names: Vec<&str> = stained_empty
                    .iter()
                    .map(|&i| world.objects[i].name.as_str())
                    .collect();
                let prefix = format!(
                    "misjudged: the stain on {} looked like liquid; ",
                    names.join(" and ")
                );
                to_judgement(&claim, &seen.verdict, &prefix)
            }
            Err(_) => to_judgement(&claim, &truth.verdict, ""),
        }
    }
}

/// Answers from a script: for each question text, a list of answers used in turn (the last repeats).
///
/// File form (JSON): `{"the cup contains liquid": [true, false], "there are no cups on the table": [false, true]}`.
/// A question the script does not name cannot be judged.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Scripted {
    answers: Vec<(String, Vec<bool>, usize)>,
}

impl Scripted {
    /// Reads a script; errors say which entry is wrong.
    pub fn from_json_str(text: &str) -> Result<Scripted, String> {
        let v: serde_json::Value =
            serde_json::from_str(text).map_err(|e| format!("{}:{}: {e}", e.line(), e.column()))?;
        let obj = v
            .as_object()
            .ok_or("a perception script is an object: question -> list of true/false")?;
        let mut answers = Vec::new();
        for (q, list) in obj {
            let items = list
                .as_array()
                .ok_or_else(|| format!("$.{q}: expected a list of true/false"))?
                .iter()
                .enumerate()
                .map(|(i, b)| {
                    b.as_bool()
                        .ok_or_else(|| format!("$.{q}[{i}]: expected true or false"))
                })
                .collect::<Result<Vec<bool>, String>>()?;
            if items.is_empty() {
                return Err(format!("$.{q}: the list of answers is empty"));
            }
            answers.push((q.trim().to_lowercase(), items, 0));
        }
        Ok(Scripted { answers })
    }
}

impl Perception for Scripted {
    fn name(&self) -> String {
        "scripted".into()
    }

    fn judge(&mut self, q: &Question, _world: &World) -> Judgement {
        let key = q.text.trim().to_lowercase();
        match self.answers.iter_mut().find(|(k, _, _)| *k == key) {
            Some((_, list, next)) => {
                let a = list[(*next).min(list.len() - 1)];
                *next += 1;
                if a {
                    Judgement::Yes("scripted answer".into())
                } else {
                    Judgement::No("scripted answer".into())
                }
            }
            None => Judgement::CannotJudge(format!(
                "the perception script has no answer for \"{}\"",
                q.text
            )),
        }
    }
}
