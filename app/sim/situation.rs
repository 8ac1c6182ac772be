//! The environment's per-object and per-asset situations resolved into motion parameters.
//!
//! The paper keeps, next to each object and asset, the data "essential for generating motor commands":
//! which hand grasps, from which direction it approaches and leaves, where the base stops, where the hand
//! is brought. This module picks the situation that applies, falls back to the robot mapping's defaults
//! (`situation_defaults` in the skills file) for every field that is missing, `null` or unusable, and
//! collects a note for each value it cannot use ("TODO", `{find_result}` where nothing was found, members
//! this robot has no use for), so the run reports them instead of failing.
//!
//! Frames (all directions are directions: their length is ignored, distances come from the mapping):
//! - `nav_position`: where the target (the found object, or the asset) stands in the robot's base frame
//!   when the base stops (x forward, y left); the base keeps the heading it has at the location. `z` is
//!   ignored (the base moves in the plane).
//! - `approach_direction` / `depart_direction` (objects), `attach_direction` / `detach_direction`
//!   (assets): in the base frame's axes (x forward, y left, z up). The gripper moves along the approach
//!   direction in its final motion to the grasp pose (it keeps facing the object from the base unless
//!   `bring_orientation` gives its orientation); it leaves along the depart
//!   direction when lifting (an object's `depart_direction` first, else the asset's `detach_direction`);
//!   it moves along an asset's `attach_direction` in its final motion when placing.
//! - `bring_position` / `bring_orientation`: the tool pose in `bring_frame`. `{find_result}` is a frame at
//!   what FIND found (the object's centre, the asset's top centre) with the base's axes; `base_link` is the
//!   robot's base; a location name is that location's pose. For an object the bring pose is the pre-grasp
//!   pose; for an asset it is where the hand goes above it (throwing, pouring) or before the attach motion
//!   (placing). `bring_orientation` without `bring_position` is not used.
//!
//! Which situation applies: the one named after the hand (`"right situation"` for the right hand), else
//! `"default situation"`, else the first one (in file order) not named after the other hand. When the hand
//! is still free to choose (an empty hand about to grasp), the mapping's default hand is tried first, then
//! the other; the situation's `hand_laterality` (else the hand in its name) then says which arm grasps.

use super::skills::{NamedPose, SkillMap};
use crate::scene::{Environment, Metadata, Situation};
use serde_json::{Map, Value};
use std::collections::BTreeMap;
use std::fmt;

/// A hand (arm) of the robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Hand {
    /// The right arm.
    Right,
    /// The left arm.
    Left,
}

impl Hand {
    /// `right` or `left`, as the environment writes `hand_laterality`.
    pub fn name(self) -> &'static str {
        match self {
            Hand::Right => "right",
            Hand::Left => "left",
        }
    }

    /// Reads `right` / `left` (case-insensitive).
    pub fn parse(s: &str) -> Option<Hand> {
        match s.trim().to_ascii_lowercase().as_str() {
            "right" => Some(Hand::Right),
            "left" => Some(Hand::Left),
            _ => None,
        }
    }

    /// The other hand.
    pub fn other(self) -> Hand {
        match self {
            Hand::Right => Hand::Left,
            Hand::Left => Hand::Right,
        }
    }
}

impl fmt::Display for Hand {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// One arm as the mapping describes it: its tool, gripper, IK seeds and named poses.
#[derive(Debug, Clone, PartialEq)]
pub struct Arm {
    /// The tool link the arm grasps with.
    pub tool_link: String,
    /// The gripper's driven joint.
    pub gripper_joint: String,
    /// Gripper joint position when open and closed.
    pub gripper_range: (f64, f64),
    /// Joint configurations IK starts from when the current one does not reach.
    pub ik_seeds: Vec<BTreeMap<String, f64>>,
    /// Named tool poses in the base frame (`carry`, `tuck`) for this arm.
    pub poses: BTreeMap<String, NamedPose>,
}

/// The mapping's defaults for every situation field (`situation_defaults` in the skills file).
#[derive(Debug, Clone, PartialEq)]
pub struct Defaults {
    /// The hand used when no situation says otherwise.
    pub hand: Hand,
    /// The grasp type used when none is given.
    pub grasp_type: String,
    /// Per grasp type: where the tool closes, as a fraction of the object's half extent along the approach
    /// (smaller is deeper).
    pub grasp_depths: BTreeMap<String, f64>,
    /// Approach direction; `None`: horizontally from the base towards the object.
    pub approach_direction: Option<[f64; 3]>,
    /// How far before the grasp pose the approach starts, metres.
    pub approach_distance: f64,
    /// Direction the hand leaves in when lifting an object.
    pub depart_direction: [f64; 3],
    /// Direction of the final motion when placing on an asset.
    pub attach_direction: [f64; 3],
    /// Length of that final motion, metres.
    pub attach_distance: f64,
    /// Direction an object is lifted off an asset in (when the object gives no depart direction).
    pub detach_direction: [f64; 3],
    /// Where the target stands in the base frame when the base stops; `None`: the base stays where the
    /// location put it.
    pub nav_position: Option<[f64; 3]>,
}

impl Default for Defaults {
    fn default() -> Self {
        Defaults {
            hand: Hand::Right,
            grasp_type: "power".into(),
            grasp_depths: BTreeMap::from([("power".into(), 0.75)]),
            approach_direction: None,
            approach_distance: 0.12,
            depart_direction: [0.0, 0.0, 1.0],
            attach_direction: [0.0, 0.0, -1.0],
            attach_distance: 0.1,
            detach_direction: [0.0, 0.0, 1.0],
            nav_position: None,
        }
    }
}

/// The arms and situation defaults of a robot mapping: what the skills file adds for situations.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionMap {
    /// The arms by hand (at least the mapping's default arm).
    pub arms: BTreeMap<Hand, Arm>,
    /// Defaults for every situation field.
    pub defaults: Defaults,
}

fn vec3(v: &Value, path: &str) -> Result<[f64; 3], String> {
    let a = v
        .as_array()
        .filter(|a| a.len() == 3)
        .ok_or_else(|| format!("{path}: expected a list of 3 numbers"))?;
    let mut out = [0.0; 3];
    for (i, x) in a.iter().enumerate() {
        out[i] = x
            .as_f64()
            .filter(|f| f.is_finite())
            .ok_or_else(|| format!("{path}[{i}]: expected a number"))?;
    }
    Ok(out)
}

fn direction(v: &Value, path: &str) -> Result<[f64; 3], String> {
    let d = vec3(v, path)?;
    if (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() < 1e-9 {
        return Err(format!("{path}: a direction cannot be zero"));
    }
    Ok(d)
}

fn joint_map(v: &Value, path: &str) -> Result<BTreeMap<String, f64>, String> {
    let o = v
        .as_object()
        .ok_or_else(|| format!("{path}: expected an object: joint name -> position"))?;
    o.iter()
        .filter(|(k, _)| !k.starts_with('_'))
        .map(|(k, x)| {
            x.as_f64()
                .map(|f| (k.clone(), f))
                .ok_or_else(|| format!("{path}.{k}: expected a number"))
        })
        .collect()
}

fn pose(v: &Value, path: &str) -> Result<NamedPose, String> {
    let o = v
        .as_object()
        .ok_or_else(|| format!("{path}: expected an object"))?;
    let p = vec3(
        o.get("position").unwrap_or(&Value::Null),
        &format!("{path}.position"),
    )?;
    let q = o
        .get("orientation")
        .and_then(Value::as_array)
        .filter(|a| a.len() == 4)
        .and_then(|a| {
            let v: Vec<f64> = a.iter().filter_map(Value::as_f64).collect();
            (v.len() == 4).then(|| [v[0], v[1], v[2], v[3]])
        })
        .ok_or_else(|| format!("{path}.orientation: expected a list of 4 numbers"))?;
    let mut seed = std::collections::BTreeMap::new();
    if let Some(s) = o.get("seed") {
        let so = s
            .as_object()
            .ok_or_else(|| format!("{path}.seed: expected an object: joint name -> position"))?;
        for (k, x) in so {
            let v = x
                .as_f64()
                .filter(|v| v.is_finite())
                .ok_or_else(|| format!("{path}.seed.{k}: expected a number"))?;
            seed.insert(k.clone(), v);
        }
    }
    Ok(NamedPose {
        position: p,
        orientation: q,
        seed,
    })
}

impl MotionMap {
    /// Reads `arms` and `situation_defaults` from a skills file's text; `skills` (the same file read by
    /// [`SkillMap`]) gives the default arm when `arms` does not name it. Errors name the JSON path.
    pub fn from_json_str(text: &str, skills: &SkillMap) -> Result<MotionMap, String> {
        let v: Value = serde_json::from_str(text).map_err(|e| e.to_string())?;
        let empty = Map::new();
        let obj = v.as_object().unwrap_or(&empty);
        let mut defaults = Defaults::default();
        if let Some(d) = obj.get("situation_defaults") {
            let p = "$.situation_defaults";
            let d = d
                .as_object()
                .ok_or_else(|| format!("{p}: expected an object"))?;
            let present = |k: &str| d.get(k).filter(|v| !v.is_null());
            if let Some(h) = present("hand_laterality") {
                defaults.hand = h.as_str().and_then(Hand::parse).ok_or_else(|| {
                    format!("{p}.hand_laterality: expected \"right\" or \"left\"")
                })?;
            }
            if let Some(g) = present("grasp_type") {
                defaults.grasp_type = g
                    .as_str()
                    .ok_or_else(|| format!("{p}.grasp_type: expected a string"))?
                    .to_string();
            }
            if let Some(g) = present("grasp_types") {
                let m = joint_map(g, &format!("{p}.grasp_types"))?;
                if let Some((k, _)) = m.iter().find(|(_, f)| !(0.0..=1.5).contains(*f)) {
                    return Err(format!(
                        "{p}.grasp_types.{k}: expected a fraction between 0 and 1.5"
                    ));
                }
                defaults.grasp_depths = m;
            }
            if !defaults.grasp_depths.contains_key(&defaults.grasp_type) {
                return Err(format!(
                    "{p}.grasp_type: '{}' is not one of grasp_types",
                    defaults.grasp_type
                ));
            }
            if let Some(a) = present("approach_direction") {
                defaults.approach_direction =
                    Some(direction(a, &format!("{p}.approach_direction"))?);
            }
            for (key, slot) in [
                ("depart_direction", &mut defaults.depart_direction),
                ("attach_direction", &mut defaults.attach_direction),
                ("detach_direction", &mut defaults.detach_direction),
            ] {
                if let Some(a) = present(key) {
                    *slot = direction(a, &format!("{p}.{key}"))?;
                }
            }
            if let Some(n) = present("nav_position") {
                defaults.nav_position = Some(vec3(n, &format!("{p}.nav_position"))?);
            }
            for (key, slot) in [
                ("approach_distance", &mut defaults.approach_distance),
                ("attach_distance", &mut defaults.attach_distance),
            ] {
                if let Some(x) = present(key) {
                    *slot = x
                        .as_f64()
                        .filter(|f| f.is_finite() && (0.0..=1.0).contains(f))
                        .ok_or_else(|| {
                            format!("{p}.{key}: expected a distance between 0 and 1 m")
                        })?;
                }
            }
        }
        let mut arms = BTreeMap::new();
        if let Some(a) = obj.get("arms") {
            let p = "$.arms";
            let a = a
                .as_object()
                .ok_or_else(|| format!("{p}: expected an object: hand -> arm"))?;
            for (name, av) in a {
                if name.starts_with('_') {
                    continue;
                }
                let ap = format!("{p}.{name}");
                let hand = Hand::parse(name)
                    .ok_or_else(|| format!("{ap}: arms are named \"right\" or \"left\""))?;
                let ao = av
                    .as_object()
                    .ok_or_else(|| format!("{ap}: expected an object"))?;
                let text = |k: &str| -> Result<String, String> {
                    ao.get(k)
                        .and_then(Value::as_str)
                        .map(str::to_string)
                        .ok_or_else(|| format!("{ap}: missing '{k}' (a string)"))
                };
                let num = |k: &str, d: f64| -> Result<f64, String> {
                    match ao.get(k) {
                        None => Ok(d),
                        Some(v) => v
                            .as_f64()
                            .ok_or_else(|| format!("{ap}.{k}: expected a number")),
                    }
                };
                let mut ik_seeds = Vec::new();
                if let Some(s) = ao.get("ik_seeds") {
                    let list = s
                        .as_array()
                        .ok_or_else(|| format!("{ap}.ik_seeds: expected a list"))?;
                    for (i, s) in list.iter().enumerate() {
                        ik_seeds.push(joint_map(s, &format!("{ap}.ik_seeds[{i}]"))?);
                    }
                }
                let mut poses = BTreeMap::new();
                if let Some(ps) = ao.get("poses") {
                    let po = ps
                        .as_object()
                        .ok_or_else(|| format!("{ap}.poses: expected an object"))?;
                    for (k, v) in po {
                        poses.insert(k.clone(), pose(v, &format!("{ap}.poses.{k}"))?);
                    }
                }
                arms.insert(
                    hand,
                    Arm {
                        tool_link: text("tool_link")?,
                        gripper_joint: text("gripper_joint")?,
                        gripper_range: (num("gripper_open", 0.05)?, num("gripper_closed", 0.0)?),
                        ik_seeds,
                        poses,
                    },
                );
            }
        }
        // The skills file's `arm` is the default hand's arm; its seeds and poses fill what `arms` leaves out.
        let base = Arm {
            tool_link: skills.tool_link.clone(),
            gripper_joint: skills.gripper_joint.clone(),
            gripper_range: skills.gripper_range,
            ik_seeds: skills.ik_seeds.clone(),
            poses: skills.poses.clone(),
        };
        match arms.get_mut(&defaults.hand) {
            None => {
                arms.insert(defaults.hand, base);
            }
            Some(a) => {
                if a.tool_link != skills.tool_link {
                    return Err(format!(
                        "$.arms.{}.tool_link: '{}' differs from $.arm.tool_link '{}' (the default hand's arm)",
                        defaults.hand, a.tool_link, skills.tool_link
                    ));
                }
                if a.ik_seeds.is_empty() {
                    a.ik_seeds = base.ik_seeds.clone();
                }
                for (k, p) in &base.poses {
                    a.poses.entry(k.clone()).or_insert_with(|| p.clone());
                }
            }
        }
        Ok(MotionMap { arms, defaults })
    }

    /// The map a skills file without `arms` or `situation_defaults` implies: one arm, built-in defaults.
    pub fn of_skills(skills: &SkillMap) -> MotionMap {
        MotionMap::from_json_str("{}", skills).expect("an empty object always reads")
    }

    /// The hand whose arm has `tool_link`.
    pub fn hand_of_tool(&self, tool_link: &str) -> Option<Hand> {
        self.arms
            .iter()
            .find(|(_, a)| a.tool_link == tool_link)
            .map(|(h, _)| *h)
    }
}

/// What a situation's pose is relative to.
#[derive(Debug, Clone, PartialEq)]
pub enum BringFrame {
    /// `{find_result}`: what FIND found (object centre, asset top centre), base axes.
    FindResult,
    /// The robot's base.
    Base,
    /// A location of the semantic map.
    Location(String),
}

/// A bring pose: tool position and optional orientation in a frame.
#[derive(Debug, Clone, PartialEq)]
pub struct BringPose {
    /// The frame.
    pub frame: BringFrame,
    /// Tool position in the frame.
    pub position: [f64; 3],
    /// Tool orientation `[x, y, z, w]` in the frame; `None`: the motion's own orientation.
    pub orientation: Option<[f64; 4]>,
}

/// The situation fields that apply to one target, every one resolved (a default where the scene gives
/// none), with notes on what could not be used.
#[derive(Debug, Clone, PartialEq)]
pub struct Resolved {
    /// `objects_metadata.cup."right situation"` (the JSON place the values came from), or `None` when no
    /// situation applied and everything is the mapping's default.
    pub source: Option<String>,
    /// The hand.
    pub hand: Hand,
    /// The grasp type (a key of the mapping's grasp types).
    pub grasp_type: String,
    /// The approach direction in the base frame; `None`: horizontally towards the target.
    pub approach: Option<[f64; 3]>,
    /// Whether the approach came from the scene (not the default).
    pub approach_from_scene: bool,
    /// The depart direction, when the scene gives one.
    pub depart: Option<[f64; 3]>,
    /// The attach direction in the base frame.
    pub attach: [f64; 3],
    /// The detach direction, when the scene gives one.
    pub detach: Option<[f64; 3]>,
    /// Where the target stands in the base frame at the stop; `None`: stay at the location.
    pub nav_position: Option<[f64; 3]>,
    /// The bring pose, when the scene gives a usable one.
    pub bring: Option<BringPose>,
    /// Values that were not used, each a sentence naming where it is.
    pub notes: Vec<String>,
}

/// What a situation is being resolved for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target<'a> {
    /// An object type (`objects_metadata` key) or instance name.
    Object(&'a str),
    /// An asset (`assets_metadata` key).
    Asset(&'a str),
}

/// The situation of `md` that applies to `hand`, by the rule in the module's documentation.
fn pick(md: &Metadata, hand: Hand) -> Option<(&str, &Situation)> {
    let own = format!("{} situation", hand.name());
    let other = format!("{} situation", hand.other().name());
    let mut first = None;
    for (name, s) in md.situations.iter() {
        if name.eq_ignore_ascii_case(&own) {
            return Some((name, s));
        }
        if first.is_none() && !name.eq_ignore_ascii_case(&other) {
            first = Some((name, s));
        }
    }
    md.situations
        .iter()
        .find(|(n, _)| n.eq_ignore_ascii_case("default situation"))
        .or(first)
}

/// Members of a situation this robot reads (a wrong-typed value of one of them sits in `extra`).
const FIELDS: [&str; 10] = [
    "grasp_type",
    "hand_laterality",
    "approach_direction",
    "depart_direction",
    "attach_direction",
    "detach_direction",
    "nav_position",
    "bring_frame",
    "bring_position",
    "bring_orientation",
];

/// Notes on a situation's values of the wrong type ("TODO", "todo", text where numbers belong) and on
/// members this robot does not read: reported, never used. `at` names the situation.
fn unused_members(at: &str, s: &Situation) -> Vec<String> {
    let mut out = Vec::new();
    for (k, v) in &s.extra {
        if FIELDS.contains(&k.as_str()) {
            if !v.is_null() {
                out.push(format!(
                    "{at}: {k} = {} is not used (not a usable value); the mapping's default applies",
                    short(v)
                ));
            }
        } else if !k.starts_with('_') {
            out.push(format!(
                "{at}: {k} = {} is not used by this robot",
                short(v)
            ));
        }
    }
    out
}

/// Notes on every situation value of the environment this robot cannot use, whether or not a run
/// reaches it (a run reports them once, at its start; [`resolve`] words them the same way).
pub fn unused_values(env: &Environment) -> Vec<String> {
    let mut out = Vec::new();
    for (section, catalog) in [
        ("objects_metadata", &env.objects_metadata),
        ("assets_metadata", &env.assets_metadata),
    ] {
        let Some(c) = catalog else { continue };
        for name in c.names() {
            if let Some(md) = c.metadata(name) {
                for (sname, s) in md.situations.iter() {
                    out.extend(unused_members(&format!("{section}.{name}.\"{sname}\""), s));
                }
            }
        }
    }
    out
}

fn short(v: &Value) -> String {
    let s = v.to_string();
    if s.chars().count() > 40 {
        format!("{}…", s.chars().take(40).collect::<String>())
    } else {
        s
    }
}

fn unit(d: [f64; 3]) -> Option<[f64; 3]> {
    let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    (n.is_finite() && n > 1e-9).then(|| [d[0] / n, d[1] / n, d[2] / n])
}

/// Resolves the situation for `target`. `hand`: the hand in use (it holds something), or `None` when the
/// hand is free to choose. `found`: whether FIND found the target in this action (for `{find_result}`).
/// `arms`: the hands the robot has.
pub fn resolve(
    env: &Environment,
    target: Target<'_>,
    hand: Option<Hand>,
    found: bool,
    motion: &MotionMap,
) -> Resolved {
    let d = &motion.defaults;
    let (section, name) = match target {
        Target::Object(n) => ("objects_metadata", n),
        Target::Asset(n) => ("assets_metadata", n),
    };
    let md = match target {
        Target::Object(n) => env.objects_metadata.as_ref().and_then(|c| c.metadata(n)),
        Target::Asset(n) => env.assets_metadata.as_ref().and_then(|c| c.metadata(n)),
    };
    let mut notes = Vec::new();
    let chosen = md.and_then(|md| match hand {
        Some(h) => pick(md, h).map(|(n, s)| (n, s, h)),
        None => pick(md, d.hand)
            .map(|(n, s)| (n, s, d.hand))
            .or_else(|| pick(md, d.hand.other()).map(|(n, s)| (n, s, d.hand.other()))),
    });
    if let (Some(md), Some(h), None) = (md, hand, chosen) {
        if !md.situations.is_empty() {
            notes.push(format!(
                "{section}.{name}: no situation applies to the {h} hand (its situations: {}); the mapping's defaults are used",
                md.situations.keys().collect::<Vec<_>>().join(", ")
            ));
        }
    }
    let mut r = Resolved {
        source: None,
        hand: hand.unwrap_or(d.hand),
        grasp_type: d.grasp_type.clone(),
        approach: d.approach_direction,
        approach_from_scene: false,
        depart: None,
        attach: d.attach_direction,
        detach: None,
        nav_position: d.nav_position,
        bring: None,
        notes,
    };
    let Some((sname, s, picked_for)) = chosen else {
        return r;
    };
    let at = format!("{section}.{name}.\"{sname}\"");
    r.source = Some(at.clone());
    r.notes.extend(unused_members(&at, s));
    let mut note = |msg: String| r.notes.push(format!("{at}: {msg}"));
    // The hand: the situation's hand_laterality, else the hand its name was matched for.
    let named = sname
        .to_ascii_lowercase()
        .strip_suffix(" situation")
        .and_then(Hand::parse);
    r.hand = match (hand, &s.hand_laterality) {
        (Some(h), Some(l)) => {
            if Hand::parse(l) != Some(h) {
                note(format!(
                    "hand_laterality \"{l}\" is not used: the {h} hand already holds the object"
                ));
            }
            h
        }
        (Some(h), None) => h,
        (None, Some(l)) => match Hand::parse(l) {
            Some(x) => x,
            None => {
                note(format!(
                    "hand_laterality \"{l}\" is neither right nor left; the {} hand is used",
                    named.unwrap_or(picked_for)
                ));
                named.unwrap_or(picked_for)
            }
        },
        (None, None) => named.unwrap_or(picked_for),
    };
    if !motion.arms.contains_key(&r.hand) {
        note(format!(
            "the robot has no {} arm; the {} hand is used",
            r.hand, d.hand
        ));
        r.hand = d.hand;
    }
    if let Some(g) = &s.grasp_type {
        if d.grasp_depths.contains_key(g) {
            r.grasp_type = g.clone();
        } else {
            note(format!(
                "grasp_type \"{g}\" is not one this robot knows ({}); \"{}\" is used",
                d.grasp_depths
                    .keys()
                    .cloned()
                    .collect::<Vec<_>>()
                    .join(", "),
                d.grasp_type
            ));
        }
    }
    let dir = |v: Option<[f64; 3]>, key: &str, note: &mut dyn FnMut(String)| match v {
        Some(x) => match unit(x) {
            Some(u) => Some(u),
            None => {
                note(format!(
                    "{key} {x:?} has no direction; the mapping's default applies"
                ));
                None
            }
        },
        None => None,
    };
    if let Some(a) = dir(s.approach_direction, "approach_direction", &mut note) {
        r.approach = Some(a);
        r.approach_from_scene = true;
    }
    r.depart = dir(s.depart_direction, "depart_direction", &mut note);
    if let Some(a) = dir(s.attach_direction, "attach_direction", &mut note) {
        r.attach = a;
    }
    r.detach = dir(s.detach_direction, "detach_direction", &mut note);
    if let Some(n) = s.nav_position {
        r.nav_position = Some(n);
    }
    // The bring pose needs a position and a frame it can place.
    match (&s.bring_position, &s.bring_frame) {
        (Some(p), frame) => {
            let frame = match frame.as_deref() {
                None | Some("{find_result}") if found => Some(BringFrame::FindResult),
                None | Some("{find_result}") => {
                    note(format!(
                        "bring_frame {} is not used: no FIND found the {name} in this action; the mapping's default applies",
                        frame.as_deref().unwrap_or("(missing: {find_result} assumed)")
                    ));
                    None
                }
                Some("base_link") | Some("base") => Some(BringFrame::Base),
                Some(l) if env.location(l).is_some() => Some(BringFrame::Location(l.to_string())),
                Some(other) => {
                    note(format!(
                        "bring_frame \"{other}\" is not a frame this robot knows ({{find_result}}, base_link or a location); the mapping's default applies"
                    ));
                    None
                }
            };
            if let Some(frame) = frame {
                r.bring = Some(BringPose {
                    frame,
                    position: *p,
                    orientation: s.bring_orientation,
                });
            }
        }
        (None, _) => {
            if s.bring_orientation.is_some() {
                note("bring_orientation is not used without bring_position".into());
            }
            if let Some(f) = &s.bring_frame {
                note(format!(
                    "bring_frame \"{f}\" is not used without bring_position"
                ));
            }
        }
    }
    r
}
