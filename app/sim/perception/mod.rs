//! Visual conditions: the interface `VisualCheck` and `GoalCheck` call with their free-form text, and the
//! evaluators behind it.
//!
//! - [`GroundTruth`] answers from the simulator's state for the phrasings the shipped scenarios use and
//!   says "cannot judge" for anything else (the node then fails with that reason).
//! - [`Scripted`] answers from a file, for tests.
//! - [`Misjudging`] wraps ground truth with the paper's failure: an empty but stained cup is judged to
//!   contain liquid with a given probability.
//!
//! - [`Deferred`] answers nothing itself: it keeps the question with what the head camera saw and waits
//!   for the caller (a VLM evaluator running asynchronously) to answer. The run freezes meanwhile, so the
//!   time a model takes never changes the trace.

use super::world::{AssetKind, World};
use crate::exec::SplitMix64;
use crate::render::{Camera, RenderScene};
use nalgebra::Point3;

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

/// What a question is about, once its words are understood.
#[derive(Debug, Clone, PartialEq)]
enum Claim {
    /// `the cup contains liquid` (negated: `the cup is empty`); `liquid` is the kind named
    /// (`the cup contains coffee`), if any.
    Liquid {
        object_type: String,
        negated: bool,
        liquid: Option<String>,
    },
    /// `the cup on the table contains coffee` (negated: `the cup on the table is empty`): an object of the
    /// type on or in the asset holds liquid (of the kind named, if any).
    LiquidAt {
        object_type: String,
        asset: String,
        negated: bool,
        liquid: Option<String>,
    },
    /// `there are no cups on the table` (negated: `there are cups on the table`).
    NoneOn { object_type: String, asset: String },
    /// `the cup is in the trash can` / `the cookies are on the tray`.
    At { object_type: String, asset: String },
    /// `the table is clean`.
    Clean { asset: String },
    /// `the oven is open` / `closed`.
    Open { asset: String, open: bool },
}

fn normalise(text: &str) -> Vec<String> {
    text.to_lowercase()
        .replace(['.', ',', '!', '?', '"', '\''], " ")
        .split_whitespace()
        .map(str::to_string)
        .collect()
}

/// Finds a scene name (possibly with underscores, possibly plural) in the words.
fn find_name<'a>(words: &[String], names: &'a [String]) -> Option<(usize, &'a String)> {
    for (i, _) in words.iter().enumerate() {
        for n in names {
            let parts: Vec<&str> = n.split('_').collect();
            if i + parts.len() > words.len() {
                continue;
            }
            let ok = parts.iter().enumerate().all(|(k, p)| {
                let w = words[i + k].as_str();
                w == *p || (k == parts.len() - 1 && (w == format!("{p}s") || w == format!("{p}es")))
            });
            if ok {
                return Some((i, n));
            }
        }
    }
    None
}

fn parse_claim(text: &str, types: &[String], assets: &[String]) -> Option<Claim> {
    let words = normalise(text);
    let joined = format!(" {} ", words.join(" "));
    let has = |p: &str| joined.contains(&format!(" {p} "));
    let object = find_name(&words, types);
    let asset = find_name(&words, assets);
    let negation = has("no") || has("not") || has("none") || has("nothing") || has("without");
    if let Some((_, a)) = asset {
        if has("clean")
            || has("wiped")
            || (has("no") && (has("dirt") || has("stains") || has("crumbs")))
        {
            return Some(Claim::Clean { asset: a.clone() });
        }
        if object.is_none() && (has("open") || has("opened")) {
            return Some(Claim::Open {
                asset: a.clone(),
                open: !negation,
            });
        }
        if object.is_none() && has("closed") {
            return Some(Claim::Open {
                asset: a.clone(),
                open: negation,
            });
        }
    }
    if let Some((_, t)) = object {
        let liquid_words = [
            "liquid", "coffee", "drink", "water", "tea", "juice", "full", "filled",
        ];
        let kind = LIQUID_KINDS.iter().find(|k| has(k)).map(|k| k.to_string());
        let about_liquid = liquid_words.iter().any(|w| has(w));
        if about_liquid && asset.is_none() {
            return Some(Claim::Liquid {
                object_type: t.clone(),
                negated: negation,
                liquid: kind,
            });
        }
        if has("empty") && asset.is_none() {
            return Some(Claim::Liquid {
                object_type: t.clone(),
                negated: true,
                liquid: None,
            });
        }
        let placed = has("on") || has("in") || has("inside");
        if let Some((_, a)) = asset.filter(|_| placed && !negation) {
            // Both where the object is and what it holds: neither part may be dropped.
            if about_liquid || has("empty") {
                return Some(Claim::LiquidAt {
                    object_type: t.clone(),
                    asset: a.clone(),
                    negated: !about_liquid,
                    liquid: kind.filter(|_| about_liquid),
                });
            }
        }
        if let Some((_, a)) = asset {
            if negation || has("cleared") || has("removed") || has("gone") {
                return Some(Claim::NoneOn {
                    object_type: t.clone(),
                    asset: a.clone(),
                });
            }
            if has("on") || has("in") || has("inside") || has("under") {
                return Some(Claim::At {
                    object_type: t.clone(),
                    asset: a.clone(),
                });
            }
        }
    }
    None
}

/// Liquids a question may name; a named one must be the liquid the object holds.
const LIQUID_KINDS: [&str; 4] = ["coffee", "tea", "water", "juice"];

/// Whether object `i` holds liquid (of kind `liquid` when one is named), and what it holds, for reasons.
fn holds_liquid(world: &World, i: usize, liquid: Option<&str>) -> (bool, String) {
    let o = &world.objects[i];
    let full = o.liquid > 1e-4;
    let what = if full {
        format!(
            "{} holds {:.0} ml of {}",
            o.name,
            o.liquid * 1000.0,
            o.liquid_kind
        )
    } else if o.stained {
        format!("{} is empty (stained)", o.name)
    } else {
        format!("{} is empty", o.name)
    };
    (full && liquid.is_none_or(|k| o.liquid_kind == k), what)
}

/// Answers from the simulator's state, for the phrasings the shipped scenarios use.
#[derive(Debug, Clone, Default)]
pub struct GroundTruth;

/// Farthest an asset may be from the camera and still be judged, metres.
const VIEW_RANGE: f64 = 3.0;

impl GroundTruth {
    fn types(world: &World) -> Vec<String> {
        let mut t: Vec<String> = world.objects.iter().map(|o| o.type_name.clone()).collect();
        t.extend(world.objects.iter().map(|o| o.name.clone()));
        t.sort_by_key(|s| std::cmp::Reverse(s.len()));
        t.dedup();
        t
    }

    fn assets(world: &World) -> Vec<String> {
        let mut a: Vec<String> = world.assets.iter().map(|a| a.name.clone()).collect();
        a.sort_by_key(|s| std::cmp::Reverse(s.len()));
        a
    }

    fn in_view(world: &World, p: &Point3<f64>) -> bool {
        let cam = world.camera_pose();
        let local = cam.inverse() * p;
        let dist = local.coords.norm();
        // The camera looks along +X: a 90-degree horizontal and 70-degree vertical field of view.
        dist <= VIEW_RANGE
            && local.x > 0.05
            && (local.y / local.x).abs() <= 1.0
            && (local.z / local.x).abs() <= 0.7
    }

    /// Judges with the world's true state; used by [`Misjudging`] too.
    pub fn truth(q: &Question, world: &World) -> Judgement {
        let Some(claim) = parse_claim(&q.text, &Self::types(world), &Self::assets(world)) else {
            return Judgement::CannotJudge(format!(
                "cannot judge \"{}\": the ground-truth evaluator understands liquid in an object (held, in focus, or on or in an asset), objects on or in an asset, clean assets and open/closed assets",
                q.text
            ));
        };
        let matches_type =
            |i: usize, t: &str| world.objects[i].type_name == t || world.objects[i].name == t;
        match claim {
            Claim::Liquid {
                object_type,
                negated,
                liquid,
            } => {
                let subject = q
                    .focus
                    .filter(|&i| matches_type(i, &object_type))
                    .or_else(|| {
                        world
                            .held
                            .map(|h| h.object)
                            .filter(|&i| matches_type(i, &object_type))
                    });
                let Some(i) = subject else {
                    return Judgement::CannotJudge(format!(
                        "no {object_type} in hand or in focus to look at"
                    ));
                };
                let (full, what) = holds_liquid(world, i, liquid.as_deref());
                if full != negated {
                    Judgement::Yes(what)
                } else {
                    Judgement::No(what)
                }
            }
            Claim::LiquidAt {
                object_type,
                asset,
                negated,
                liquid,
            } => {
                let Some(a) = world.asset(&asset) else {
                    return Judgement::CannotJudge(format!("there is no {asset} in the scene"));
                };
                let there: Vec<usize> = (0..world.objects.len())
                    .filter(|&i| {
                        matches_type(i, &object_type)
                            && match a.kind {
                                AssetKind::Container => world.is_inside(i, a),
                                AssetKind::Surface => world.is_on(i, a),
                            }
                    })
                    .collect();
                if there.is_empty() {
                    return Judgement::No(format!("no {object_type} at the {asset}"));
                }
                let seen: Vec<(bool, String)> = there
                    .iter()
                    .map(|&i| holds_liquid(world, i, liquid.as_deref()))
                    .collect();
                let why = format!(
                    "{} at the {asset}",
                    seen.iter()
                        .map(|(_, w)| w.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                );
                if seen.iter().any(|(full, _)| *full != negated) {
                    Judgement::Yes(why)
                } else {
                    Judgement::No(why)
                }
            }
            Claim::NoneOn { object_type, asset } | Claim::At { object_type, asset }
                if world.asset(&asset).is_none() =>
            {
                let _ = object_type;
                Judgement::CannotJudge(format!("there is no {asset} in the scene"))
            }
            Claim::NoneOn { object_type, asset } => {
                let a = world.asset(&asset).expect("checked");
                if !Self::in_view(world, &a.top_center()) {
                    return Judgement::CannotJudge(format!("the {asset} is not in view from here"));
                }
                let on: Vec<&str> = (0..world.objects.len())
                    .filter(|&i| {
                        matches_type(i, &object_type)
                            && (world.is_on(i, a) || world.is_inside(i, a))
                    })
                    .map(|i| world.objects[i].name.as_str())
                    .collect();
                if on.is_empty() {
                    Judgement::Yes(format!("no {object_type} on the {asset}"))
                } else {
                    Judgement::No(format!("{} still on the {asset}", on.join(", ")))
                }
            }
            Claim::At { object_type, asset } => {
                let a = world.asset(&asset).expect("checked");
                let there: Vec<&str> = (0..world.objects.len())
                    .filter(|&i| {
                        matches_type(i, &object_type)
                            && match a.kind {
                                AssetKind::Container => world.is_inside(i, a),
                                AssetKind::Surface => world.is_on(i, a),
                            }
                    })
                    .map(|i| world.objects[i].name.as_str())
                    .collect();
                if there.is_empty() {
                    Judgement::No(format!("no {object_type} at the {asset}"))
                } else {
                    Judgement::Yes(format!("{} at the {asset}", there.join(", ")))
                }
            }
            Claim::Clean { asset } => match world.asset(&asset) {
                None => Judgement::CannotJudge(format!("there is no {asset} in the scene")),
                Some(a) if a.dirt < 0.05 => Judgement::Yes(format!("the {asset} is clean")),
                Some(a) => Judgement::No(format!("the {asset} is {:.0}% dirty", a.dirt * 100.0)),
            },
            Claim::Open { asset, open } => match world.asset(&asset) {
                None => Judgement::CannotJudge(format!("there is no {asset} in the scene")),
                Some(a) if a.open == open => Judgement::Yes(format!(
                    "the {asset} is {}",
                    if a.open { "open" } else { "closed" }
                )),
                Some(a) => Judgement::No(format!(
                    "the {asset} is {}",
                    if a.open { "open" } else { "closed" }
                )),
            },
        }
    }
}

impl Perception for GroundTruth {
    fn name(&self) -> String {
        "truth".into()
    }

    fn judge(&mut self, q: &Question, world: &World) -> Judgement {
        Self::truth(q, world)
    }
}

/// Ground truth with the paper's failure mode: an empty but stained object asked about liquid is judged to
/// contain liquid with probability `rate`, from a seeded random source.
#[derive(Debug, Clone)]
pub struct Misjudging {
    /// Probability of the misjudgement, 0 to 1.
    pub rate: f64,
    rng: SplitMix64,
}

impl Misjudging {
    /// A misjudging evaluator with its own seed.
    pub fn new(rate: f64, seed: u64) -> Self {
        Misjudging {
            rate,
            rng: SplitMix64::new(seed),
        }
    }
}

impl Perception for Misjudging {
    fn name(&self) -> String {
        format!("truth+misjudge({})", self.rate)
    }

    fn judge(&mut self, q: &Question, world: &World) -> Judgement {
        let truth = GroundTruth::truth(q, world);
        let types = GroundTruth::types(world);
        let about_liquid = matches!(
            parse_claim(&q.text, &types, &GroundTruth::assets(world)),
            Some(Claim::Liquid { .. })
        );
        let subject = q.focus.or(world.held.map(|h| h.object));
        let stained_empty =
            subject.is_some_and(|i| world.objects[i].stained && world.objects[i].liquid <= 1e-4);
        if !about_liquid || !stained_empty {
            return truth;
        }
        let roll = self.rng.next_f64();
        if roll >= self.rate {
            return truth;
        }
        let name = &world.objects[subject.expect("checked")].name;
        match truth {
            Judgement::Yes(_) => {
                Judgement::No(format!("misjudged: the stain on {name} looked like liquid"))
            }
            Judgement::No(_) => {
                Judgement::Yes(format!("misjudged: the stain on {name} looked like liquid"))
            }
            other => other,
        }
    }
}

/// Answers from a script: for each question text, a list of answers used in turn (the last repeats).
///
/// File form (JSON): `{"the cup contains liquid": [true, false], "there are no cups on the table": [false, true]}`.
/// A question the script does not name cannot be judged.
#[derive(Debug, Clone, Default)]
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
