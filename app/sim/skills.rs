//! The per-robot mapping from BT nodes to low-level steps (`assets/robots/<robot>/skills.json`).
//!
//! Trees name hardware-agnostic actions (`PickUp`); this file says how one robot performs each as a
//! sequence of steps (FIND, LOOK, NAVIGATION, BRING, GRASP, PICK, RELEASE, POUR, ...), as in the paper's
//! appendix table. Retargeting trees to other hardware means another URDF and another mapping.
//!
//! A mapping names a node's arguments `@name`; [`resolve_arg`] finds the argument even when a node
//! definition calls it otherwise (by alias, role or position), so one mapping serves the paper's published
//! definitions and this project's.

use crate::actions::{ArgRole, Definition};
use crate::scene::{JsonPath, CURRENT_LOC};
use crate::tree::{Arg, Call};
use serde_json::{Map, Value};
use std::collections::BTreeMap;
use std::fmt;

/// The low-level step kinds the simulator can perform.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StepKind {
    /// Locate an object on an asset (or check an asset is there) from where the robot stands.
    Find,
    /// Check a condition of the robot's state; fail, succeed early or go on.
    Condition,
    /// Point the head camera at an object, asset or location.
    Look,
    /// Drive the base to a location's pose.
    Navigation,
    /// Move the hand to a pose (pre-grasp, grasp, carry, above an asset, ...).
    Bring,
    /// Close the gripper on the object at the hand.
    Grasp,
    /// Lift the grasped object.
    Pick,
    /// Open the gripper and let the object go.
    Release,
    /// Tilt the held object to an angle (pouring out what it holds).
    Pour,
    /// Wait a number of seconds.
    Wait,
    /// Ask the perception system a yes/no question about the camera view.
    Perception,
    /// Tuck the arm before driving.
    Prepare,
    /// Wipe an asset's top with the held object.
    Wipe,
    /// Press a button on an asset.
    Push,
    /// Open an asset (a door, a lid).
    Open,
    /// Close an asset.
    Close,
}

impl StepKind {
    /// All kinds, for listing in messages.
    pub const ALL: [StepKind; 16] = [
        StepKind::Find,
        StepKind::Condition,
        StepKind::Look,
        StepKind::Navigation,
        StepKind::Bring,
        StepKind::Grasp,
        StepKind::Pick,
        StepKind::Release,
        StepKind::Pour,
        StepKind::Wait,
        StepKind::Perception,
        StepKind::Prepare,
        StepKind::Wipe,
        StepKind::Push,
        StepKind::Open,
        StepKind::Close,
    ];

    /// The name used in mapping files and traces (`FIND`, `NAVIGATION`, ...).
    pub fn name(self) -> &'static str {
        match self {
            StepKind::Find => "FIND",
            StepKind::Condition => "CONDITION",
            StepKind::Look => "LOOK",
            StepKind::Navigation => "NAVIGATION",
            StepKind::Bring => "BRING",
            StepKind::Grasp => "GRASP",
            StepKind::Pick => "PICK",
            StepKind::Release => "RELEASE",
            StepKind::Pour => "POUR",
            StepKind::Wait => "WAIT",
            StepKind::Perception => "PERCEPTION",
            StepKind::Prepare => "PREPARE",
            StepKind::Wipe => "WIPE",
            StepKind::Push => "PUSH",
            StepKind::Open => "OPEN",
            StepKind::Close => "CLOSE",
        }
    }

    /// Reads a step name.
    pub fn parse(s: &str) -> Option<StepKind> {
        StepKind::ALL
            .into_iter()
            .find(|k| k.name().eq_ignore_ascii_case(s))
    }
}

/// One step as the mapping file writes it: a kind and parameters, some of which are `@argument`s.
#[derive(Debug, Clone, PartialEq)]
pub struct StepSpec {
    /// The step kind.
    pub kind: StepKind,
    /// Its parameters, as written.
    pub params: Map<String, Value>,
}

/// A step with the node's arguments filled in.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// The step kind.
    pub kind: StepKind,
    /// Its parameters with every `@name` replaced by the node's argument.
    pub params: Map<String, Value>,
}

impl Step {
    /// A text parameter.
    pub fn text(&self, key: &str) -> Option<&str> {
        self.params.get(key).and_then(Value::as_str)
    }

    /// A number parameter.
    pub fn number(&self, key: &str) -> Option<f64> {
        self.params.get(key).and_then(Value::as_f64)
    }

    /// A one-line description for traces: `NAVIGATION to=table_area`.
    pub fn describe(&self) -> String {
        let mut s = self.kind.name().to_string();
        for (k, v) in &self.params {
            if k == "note" {
                continue;
            }
            match v {
                Value::String(t) => s.push_str(&format!(" {k}={t}")),
                other => s.push_str(&format!(" {k}={other}")),
            }
        }
        s
    }
}

/// A pose the arm can be sent to by name, in the base frame.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedPose {
    /// Position of the tool in the base frame.
    pub position: [f64; 3],
    /// Orientation quaternion `[x, y, z, w]` in the base frame.
    pub orientation: [f64; 4],
    /// Joint positions (by name) IK starts from when a BRING step reaches this pose, so the arm takes
    /// it the same way wherever it came from (`"seed"`; empty: from where the arm is).
    pub seed: BTreeMap<String, f64>,
}

/// The robot configuration and node mapping read from a skills file.
#[derive(Debug, Clone, PartialEq)]
pub struct SkillMap {
    /// The robot's name.
    pub robot: String,
    /// The URDF file, relative to the skills file.
    pub urdf: String,
    /// The head camera link.
    pub camera_link: String,
    /// The link IK chains start from.
    pub chain_root: String,
    /// The tool link the arm grasps with.
    pub tool_link: String,
    /// The gripper's driven joint.
    pub gripper_joint: String,
    /// Gripper joint position when open and closed.
    pub gripper_range: (f64, f64),
    /// Head pan and tilt joints.
    pub head_joints: (String, String),
    /// Base linear (m/s) and angular (rad/s) speed.
    pub base_speed: (f64, f64),
    /// Named arm poses (`carry`, `tuck`).
    pub poses: BTreeMap<String, NamedPose>,
    /// Joint positions the robot starts in (by joint name); others start at zero.
    pub home: BTreeMap<String, f64>,
    /// Joint configurations IK starts from when the current one does not reach (by joint name).
    pub ik_seeds: Vec<BTreeMap<String, f64>>,
    /// Each node's steps.
    pub nodes: BTreeMap<String, Vec<StepSpec>>,
}

/// A skills file that could not be read, with the JSON path of the problem.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SkillError(pub String);

impl fmt::Display for SkillError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for SkillError {}

fn at(path: &JsonPath, msg: impl fmt::Display) -> SkillError {
    SkillError(format!("{path}: {msg}"))
}

fn get_str<'a>(
    obj: &'a Map<String, Value>,
    key: &str,
    path: &JsonPath,
) -> Result<&'a str, SkillError> {
    obj.get(key)
        .ok_or_else(|| at(path, format!("missing '{key}'")))?
        .as_str()
        .ok_or_else(|| at(&path.key(key), "expected a string"))
}

fn get_obj<'a>(
    obj: &'a Map<String, Value>,
    key: &str,
    path: &JsonPath,
) -> Result<&'a Map<String, Value>, SkillError> {
    obj.get(key)
        .ok_or_else(|| at(path, format!("missing '{key}'")))?
        .as_object()
        .ok_or_else(|| at(&path.key(key), "expected an object"))
}

fn numbers<const N: usize>(v: Option<&Value>, path: &JsonPath) -> Result<[f64; N], SkillError> {
    let arr = v
        .and_then(Value::as_array)
        .ok_or_else(|| at(path, format!("expected a list of {N} numbers")))?;
    if arr.len() != N {
        return Err(at(
            path,
            format!("expected {N} numbers, found {}", arr.len()),
        ));
    }
    let mut out = [0.0; N];
    for (i, x) in arr.iter().enumerate() {
        out[i] = x
            .as_f64()
            .ok_or_else(|| at(&path.index(i), "expected a number"))?;
    }
    Ok(out)
}

impl SkillMap {
    /// Reads a skills file; errors name the JSON path (`$.nodes.PickUp[3].step: unknown step 'FLY'`).
    pub fn from_json_str(text: &str) -> Result<SkillMap, SkillError> {
        let v: Value = serde_json::from_str(text)
            .map_err(|e| SkillError(format!("{}:{}: {e}", e.line(), e.column())))?;
        let root = JsonPath::root();
        let obj = v
            .as_object()
            .ok_or_else(|| at(&root, "expected an object"))?;
        let arm = get_obj(obj, "arm", &root)?;
        let arm_path = root.key("arm");
        let head = get_obj(obj, "head", &root)?;
        let head_path = root.key("head");
        let num = |o: &Map<String, Value>,
                   k: &str,
                   p: &JsonPath,
                   default: f64|
         -> Result<f64, SkillError> {
            match o.get(k) {
                None => Ok(default),
                Some(v) => v.as_f64().ok_or_else(|| at(&p.key(k), "expected a number")),
            }
        };
        let speeds_path = root.key("speeds");
        let empty = Map::new();
        let speeds = obj
            .get("speeds")
            .and_then(Value::as_object)
            .unwrap_or(&empty);
        let mut poses = BTreeMap::new();
        if let Some(p) = obj.get("poses") {
            let pp = root.key("poses");
            for (name, pv) in p.as_object().ok_or_else(|| at(&pp, "expected an object"))? {
                let path = pp.key(name);
                let po = pv
                    .as_object()
                    .ok_or_else(|| at(&path, "expected an object"))?;
                if let Some(frame) = po.get("frame").and_then(Value::as_str) {
                    if frame != "base_link"
                        && Some(frame) != obj.get("base_link").and_then(Value::as_str)
                    {
                        return Err(at(
                            &path.key("frame"),
                            format!("poses are given in the base frame, not '{frame}'"),
                        ));
                    }
                }
                let mut seed = BTreeMap::new();
                if let Some(s) = po.get("seed") {
                    let so = s.as_object().ok_or_else(|| {
                        at(
                            &path.key("seed"),
                            "expected an object: joint name -> position",
                        )
                    })?;
                    for (k, x) in so {
                        let v = x
                            .as_f64()
                            .filter(|v| v.is_finite())
                            .ok_or_else(|| at(&path.key("seed").key(k), "expected a number"))?;
                        seed.insert(k.clone(), v);
                    }
                }
                poses.insert(
                    name.clone(),
                    NamedPose {
                        position: numbers::<3>(po.get("position"), &path.key("position"))?,
                        orientation: numbers::<4>(po.get("orientation"), &path.key("orientation"))?,
                        seed,
                    },
                );
            }
        }
        let joint_map = |v: &Value, path: &JsonPath| -> Result<BTreeMap<String, f64>, SkillError> {
            let o = v
                .as_object()
                .ok_or_else(|| at(path, "expected an object: joint name -> position"))?;
            o.iter()
                .map(|(k, x)| {
                    x.as_f64()
                        .map(|f| (k.clone(), f))
                        .ok_or_else(|| at(&path.key(k), "expected a number"))
                })
                .collect()
        };
        let home = match obj.get("home") {
            Some(v) => joint_map(v, &root.key("home"))?,
            None => BTreeMap::new(),
        };
        let mut ik_seeds = Vec::new();
        if let Some(v) = obj.get("ik_seeds") {
            let sp = root.key("ik_seeds");
            for (i, s) in v
                .as_array()
                .ok_or_else(|| at(&sp, "expected a list"))?
                .iter()
                .enumerate()
            {
                ik_seeds.push(joint_map(s, &sp.index(i))?);
            }
        }
        let mut nodes = BTreeMap::new();
        let np = root.key("nodes");
        for (name, steps) in get_obj(obj, "nodes", &root)? {
            let path = np.key(name);
            let list = steps
                .as_array()
                .ok_or_else(|| at(&path, "expected a list of steps"))?;
            let mut out = Vec::new();
            for (i, s) in list.iter().enumerate() {
                let sp = path.index(i);
                let so = s
                    .as_object()
                    .ok_or_else(|| at(&sp, "expected an object with a 'step'"))?;
                let kind_name = get_str(so, "step", &sp)?;
                let kind = StepKind::parse(kind_name).ok_or_else(|| {
                    let known: Vec<&str> = StepKind::ALL.iter().map(|k| k.name()).collect();
                    at(
                        &sp.key("step"),
                        format!(
                            "unknown step '{kind_name}'; known steps: {}",
                            known.join(", ")
                        ),
                    )
                })?;
                let mut params = so.clone();
                params.remove("step");
                out.push(StepSpec { kind, params });
            }
            nodes.insert(name.clone(), out);
        }
        Ok(SkillMap {
            robot: get_str(obj, "robot", &root)?.to_string(),
            urdf: get_str(obj, "urdf", &root)?.to_string(),
            camera_link: get_str(obj, "camera_link", &root)?.to_string(),
            chain_root: get_str(arm, "chain_root", &arm_path)?.to_string(),
            tool_link: get_str(arm, "tool_link", &arm_path)?.to_string(),
            gripper_joint: get_str(arm, "gripper_joint", &arm_path)?.to_string(),
            gripper_range: (
                num(arm, "gripper_open", &arm_path, 0.05)?,
                num(arm, "gripper_closed", &arm_path, 0.0)?,
            ),
            head_joints: (
                get_str(head, "pan_joint", &head_path)?.to_string(),
                get_str(head, "tilt_joint", &head_path)?.to_string(),
            ),
            base_speed: (
                num(speeds, "base_linear", &speeds_path, 0.5)?,
                num(speeds, "base_angular", &speeds_path, 1.0)?,
            ),
            poses,
            home,
            ik_seeds,
            nodes,
        })
    }

    /// The steps that perform `call`, with `@arguments` filled in from the call ([`resolve_arg`] says
    /// which argument a mapping's `@name` is). `None` when this robot has no mapping for the node.
    ///
    /// `current_loc` (the paper's "where the robot already is") is no place to go: a `NAVIGATION` to it,
    /// a `LOOK` at it and a `CONDITION` `at(current_loc)` are left out, so `GoalCheck [..., "current_loc"]`
    /// checks from where the robot stands, looking where it looked last.
    pub fn expand(
        &self,
        def: Option<&Definition>,
        call: &Call,
    ) -> Option<Result<Vec<Step>, String>> {
        let specs = self.nodes.get(&call.name)?;
        let mut out = Vec::new();
        for spec in specs {
            let mut params = Map::new();
            for (k, v) in &spec.params {
                let value = match v.as_str() {
                    Some(text) if text.contains('@') => match substitute(text, def, call) {
                        Ok(v) => v,
                        Err(e) => return Some(Err(e)),
                    },
                    _ => v.clone(),
                };
                params.insert(k.clone(), value);
            }
            let here = |key: &str| params.get(key).and_then(Value::as_str) == Some(CURRENT_LOC);
            let stays = match spec.kind {
                StepKind::Navigation => here("to"),
                StepKind::Look => here("at"),
                StepKind::Condition => {
                    params.get("check").and_then(Value::as_str)
                        == Some(format!("at({CURRENT_LOC})").as_str())
                }
                _ => false,
            };
            if stays {
                continue;
            }
            out.push(Step {
                kind: spec.kind,
                params,
            });
        }
        Some(Ok(out))
    }
}

/// Names a robot mapping may use for one argument whatever the node definition calls it: the paper's
/// published `GoalCheck` has `@what_to_check` and `@where_to_check`, this project's `@ultimate_goal` and
/// `@where_to_check_goal`. A mapping's `@name` in one group addresses the definition's argument named by
/// any name of the same group.
pub const ARG_ALIASES: [&[&str]; 3] = [
    &[
        "ultimate_goal",
        "what_to_check",
        "what_to_check_goal",
        "goal",
    ],
    &["where_to_check_goal", "where_to_check", "where"],
    &["true_situation", "situation", "what_to_see"],
];

/// Which argument of `def` a robot mapping's `@name` (without `@`) addresses, as an index into the call's
/// arguments, tried in this order:
///
/// 1. the argument of that name;
/// 2. `@1`, `@2`, ...: the argument at that position (1-based);
/// 3. an alias ([`ARG_ALIASES`]): `@ultimate_goal` is `@what_to_check` when the definition has that;
/// 4. its role ([`ArgRole::infer`] of the name: object, asset, location or text): the definition's one
///    argument of that role (`@location` is `@where` when that is its only location argument).
///
/// Two arguments of the role, or none, is an error that names the definition's arguments.
pub fn resolve_arg(name: &str, def: &Definition) -> Result<usize, String> {
    if let Some(i) = def.arg_index(name) {
        return Ok(i);
    }
    if !name.is_empty() && name.chars().all(|c| c.is_ascii_digit()) {
        return match name.parse::<usize>() {
            Ok(n) if n >= 1 && n <= def.args.len() => Ok(n - 1),
            _ => Err(format!(
                "the mapping uses @{name}, but {} has {} argument{}",
                def.signature(),
                def.args.len(),
                if def.args.len() == 1 { "" } else { "s" }
            )),
        };
    }
    if let Some(group) = ARG_ALIASES.iter().find(|g| g.contains(&name)) {
        if let Some(i) = def
            .args
            .iter()
            .position(|a| group.contains(&a.name.as_str()))
        {
            return Ok(i);
        }
    }
    let role = ArgRole::infer(name);
    let same: Vec<usize> = (0..def.args.len())
        .filter(|&i| def.args[i].role == role)
        .collect();
    match same.as_slice() {
        [i] => Ok(*i),
        [] => Err(format!(
            "the mapping uses @{name}, which is not an argument of {} (and it has no {role} argument)",
            def.signature()
        )),
        several => Err(format!(
            "the mapping uses @{name}, which is not an argument of {}, and it has {} {role} arguments ({}); \
             write the argument's name or its position (@1, @2, ...)",
            def.signature(),
            several.len(),
            several
                .iter()
                .map(|&i| format!("@{}", def.args[i].name))
                .collect::<Vec<_>>()
                .join(", ")
        )),
    }
}

/// Fills `@name` references in a mapping string from the call's arguments: a string that is exactly one
/// reference takes the argument's value (number, text, ...); references inside text are replaced by the
/// argument's text, as in `holding(@object)`.
fn substitute(text: &str, def: Option<&Definition>, call: &Call) -> Result<Value, String> {
    let arg_value = |name: &str| -> Result<&Arg, String> {
        let Some(d) = def else {
            // Without a definition only positions mean anything.
            let n = name.parse::<usize>().ok().filter(|&n| n >= 1);
            return n.and_then(|n| call.args.get(n - 1)).ok_or_else(|| {
                format!(
                    "{}: the mapping uses @{name} but the node has no definition",
                    call.name
                )
            });
        };
        let i = resolve_arg(name, d).map_err(|e| format!("{}: {e}", call.name))?;
        call.args.get(i).ok_or_else(|| {
            format!(
                "{} needs argument @{} (argument {} of {})",
                call.name,
                d.args[i].name,
                i + 1,
                d.signature()
            )
        })
    };
    let is_ident = |c: char| c.is_ascii_alphanumeric() || c == '_';
    if let Some(name) = text.strip_prefix('@') {
        if !name.is_empty() && name.chars().all(is_ident) {
            return Ok(match arg_value(name)? {
                Arg::Str(s) => Value::String(s.clone()),
                Arg::Number(n) => serde_json::json!(n),
                Arg::Bool(b) => Value::Bool(*b),
                other => Value::String(other.to_string()),
            });
        }
    }
    let mut out = String::new();
    let mut rest = text;
    while let Some(at) = rest.find('@') {
        out.push_str(&rest[..at]);
        let after = &rest[at + 1..];
        let len = after.find(|c: char| !is_ident(c)).unwrap_or(after.len());
        if len == 0 {
            out.push('@');
        } else {
            let a = arg_value(&after[..len])?;
            out.push_str(
                &a.as_text()
                    .map(str::to_string)
                    .unwrap_or_else(|| a.to_string()),
            );
        }
        rest = &after[len..];
    }
    out.push_str(rest);
    Ok(Value::String(out))
}
