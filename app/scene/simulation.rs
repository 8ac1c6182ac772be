//! This project's simulation extension: the ground truth of a scene that the paper's environment leaves out.
//!
//! It lives in the same file under the top-level key `"simulation"` (next to `"environment"` when the file is
//! wrapped, next to the five sections when it is not) and is never shown to the planner
//! ([`crate::scene::Environment::planner_view`] drops it). Layout:
//!
//! ```json
//! "simulation": {
//!   "assets": {
//!     "table": { "position": [0.9, 0.2, 0.0], "orientation": [0, 0, 0, 1],
//!                "shape": "box", "size": [0.8, 1.2, 0.75] }
//!   },
//!   "instances": {
//!     "cup_1": { "type": "cup", "asset": "table", "state": "on_something",
//!                "position": [0.75, 0.05, 0.75], "orientation": [0, 0, 0, 1],
//!                "shape": "cylinder", "size": [0.08, 0.08, 0.1],
//!                "hidden": { "contains_liquid": true, "liquid": "coffee", "stained": false } }
//!   },
//!   "robot": { "location": "table_area", "position": [0, 0, 0], "orientation": [0, 0, 0, 1],
//!              "holding": null }
//! }
//! ```
//!
//! - Poses: `position` is the centre of the body's base (its bottom face) in metres, map frame, z up;
//!   `orientation` a unit quaternion `[x, y, z, w]`. A cup standing on a 0.75 m table has z = 0.75.
//! - `shape` is `"box"`, `"cylinder"` (axis along z) or `"sphere"`; `size` is the axis-aligned extent
//!   `[x, y, z]` in the body frame (a cylinder's x and y are its diameter, z its height).
//! - `assets.<name>.open` (optional boolean): whether an openable asset starts open.
//! - `assets.<name>.mounted` (optional boolean): fixed to a wall or a cabinet, so it may hang above the
//!   floor with nothing under it (the layout check does not call it floating).
//! - `instances`: concrete objects. `type` names an entry of `objects_metadata` (the planner speaks of
//!   `cup`; the simulator has `cup_1` and `cup_2`); `asset` is where the instance starts, `state` how
//!   (`on_something` by default, `inside_something`, or `inside_hand` for an instance the robot starts with).
//! - `hidden`: free-form properties the robot can only learn by looking (a VisualCheck), such as
//!   `contains_liquid`, `liquid`, `stained`. The simulator answers visual checks from them.
//! - `robot`: where the robot starts; `location` names a semantic-map location, `holding` an instance.
//!
//! Every level keeps members it does not model, like the rest of the environment.

use super::json::{self, write_object};
use super::names::{Entry, NamedMap};
use super::relation::ObjectState;
use serde_json::{Map, Value};

/// The simulation extension of an environment file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Simulation {
    /// `assets`: poses and extents of the scene's assets.
    pub assets: Option<NamedMap<Entry<Body>>>,
    /// `instances`: concrete objects with their type, start place and hidden properties.
    pub instances: Option<NamedMap<Entry<Instance>>>,
    /// `robot`: the robot's start.
    pub robot: Option<Entry<RobotStart>>,
    /// Members not modelled here (or of the wrong type), kept as written.
    pub extra: Map<String, Value>,
}

/// The shape of a simulated body.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Shape {
    /// A box with extents `size`.
    Box,
    /// An upright cylinder: `size` x and y are the diameter, z the height.
    Cylinder,
    /// A sphere of diameter `size` (all three the same).
    Sphere,
    /// A shape this project does not know, kept as written (validation warns).
    Other(String),
}

impl Shape {
    /// Reads a shape name.
    pub fn parse(s: &str) -> Shape {
        match s {
            "box" => Shape::Box,
            "cylinder" => Shape::Cylinder,
            "sphere" => Shape::Sphere,
            other => Shape::Other(other.to_string()),
        }
    }

    /// The shape's name as written in files.
    pub fn name(&self) -> &str {
        match self {
            Shape::Box => "box",
            Shape::Cylinder => "cylinder",
            Shape::Sphere => "sphere",
            Shape::Other(s) => s,
        }
    }
}

/// The pose and extent of a simulated asset or instance.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Body {
    /// `position`: centre of the base, `[x, y, z]` in metres.
    pub position: Option<[f64; 3]>,
    /// `orientation`: a unit quaternion `[x, y, z, w]`.
    pub orientation: Option<[f64; 4]>,
    /// `shape`.
    pub shape: Option<Shape>,
    /// `size`: extent `[x, y, z]` in metres, all positive.
    pub size: Option<[f64; 3]>,
    /// `open`: whether an openable asset starts open.
    pub open: Option<bool>,
    /// Members not modelled here (or of the wrong type), kept as written.
    pub extra: Map<String, Value>,
}

/// A concrete object of the simulation, such as `cup_1`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Instance {
    /// `type`: the object type in `objects_metadata`.
    pub type_name: Option<String>,
    /// `asset`: the asset it starts on or in.
    pub asset: Option<String>,
    /// `state`: how it starts relative to `asset` (`on_something` when absent).
    pub state: Option<ObjectState>,
    /// `hidden`: properties only a visual check can reveal.
    pub hidden: Option<Map<String, Value>>,
    /// Pose and extent (`position`, `orientation`, `shape`, `size`) and any members not modelled.
    pub body: Body,
}

impl Body {
    /// Whether the asset is an open container things can be put into (`"kind": "container"`).
    pub fn is_container(&self) -> bool {
        self.extra.get("kind").and_then(Value::as_str) == Some("container")
    }
}

impl Instance {
    /// A hidden property, e.g. `contains_liquid`.
    pub fn hidden_property(&self, key: &str) -> Option<&Value> {
        self.hidden.as_ref()?.get(key)
    }
}

/// Where the robot starts.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RobotStart {
    /// `location`: a semantic-map location name.
    pub location: Option<String>,
    /// `position`: the base position.
    pub position: Option<[f64; 3]>,
    /// `orientation`: the base orientation.
    pub orientation: Option<[f64; 4]>,
    /// `holding`: the instance in the robot's hand at the start.
    pub holding: Option<String>,
    /// Members not modelled here (or of the wrong type), kept as written.
    pub extra: Map<String, Value>,
}

impl Simulation {
    /// Reads the extension; fails only when it is not an object.
    pub fn from_value(v: &Value) -> Result<Simulation, String> {
        let mut extra = json::object(v)?.clone();
        Ok(Simulation {
            assets: json::take(&mut extra, "assets", |v| {
                Ok(named(json::object(v)?, read_body))
            }),
            instances: json::take(&mut extra, "instances", |v| {
                Ok(named(json::object(v)?, read_instance))
            }),
            robot: json::take(&mut extra, "robot", |v| {
                Ok(match read_robot(v) {
                    Ok(r) => Entry::Valid(r),
                    Err(_) => Entry::Invalid(v.clone()),
                })
            }),
            extra,
        })
    }

    /// The extension as JSON.
    pub fn to_value(&self) -> Value {
        let entry = |e: &Entry<Value>| match e {
            Entry::Valid(v) | Entry::Invalid(v) => v.clone(),
        };
        let assets = self.assets.as_ref().map(|m| {
            Value::Object(
                m.iter()
                    .map(|(k, e)| (k.to_string(), entry(&map_entry(e, Body::to_value))))
                    .collect(),
            )
        });
        let instances = self.instances.as_ref().map(|m| {
            Value::Object(
                m.iter()
                    .map(|(k, e)| (k.to_string(), entry(&map_entry(e, Instance::to_value))))
                    .collect(),
            )
        });
        let robot = self
            .robot
            .as_ref()
            .map(|e| entry(&map_entry(e, RobotStart::to_value)));
        write_object(
            vec![
                ("assets", assets),
                ("instances", instances),
                ("robot", robot),
            ],
            &self.extra,
        )
    }

    /// The understood instance `name`.
    pub fn instance(&self, name: &str) -> Option<&Instance> {
        self.instances.as_ref()?.get(name)?.valid()
    }

    /// The understood body of asset `name`.
    pub fn asset(&self, name: &str) -> Option<&Body> {
        self.assets.as_ref()?.get(name)?.valid()
    }

    /// The understood robot start.
    pub fn robot_start(&self) -> Option<&RobotStart> {
        self.robot.as_ref()?.valid()
    }
}

impl Body {
    fn fields(&self) -> Vec<(&'static str, Option<Value>)> {
        vec![
            ("position", self.position.map(|p| json::numbers_value(&p))),
            (
                "orientation",
                self.orientation.map(|q| json::numbers_value(&q)),
            ),
            (
                "shape",
                self.shape.as_ref().map(|s| Value::String(s.name().into())),
            ),
            ("size", self.size.map(|s| json::numbers_value(&s))),
            ("open", self.open.map(Value::Bool)),
        ]
    }

    /// The body as JSON.
    pub fn to_value(&self) -> Value {
        write_object(self.fields(), &self.extra)
    }
}

impl Instance {
    /// The instance as JSON.
    pub fn to_value(&self) -> Value {
        let mut fields = vec![
            ("type", self.type_name.clone().map(Value::String)),
            ("asset", self.asset.clone().map(Value::String)),
            (
                "state",
                self.state.as_ref().map(|s| Value::String(s.name().into())),
            ),
        ];
        fields.extend(self.body.fields());
        fields.push(("hidden", self.hidden.clone().map(Value::Object)));
        write_object(fields, &self.body.extra)
    }
}

impl RobotStart {
    /// The robot start as JSON.
    pub fn to_value(&self) -> Value {
        write_object(
            vec![
                ("location", self.location.clone().map(Value::String)),
                ("position", self.position.map(|p| json::numbers_value(&p))),
                (
                    "orientation",
                    self.orientation.map(|q| json::numbers_value(&q)),
                ),
                ("holding", self.holding.clone().map(Value::String)),
            ],
            &self.extra,
        )
    }
}

fn map_entry<T>(e: &Entry<T>, f: impl Fn(&T) -> Value) -> Entry<Value> {
    match e {
        Entry::Valid(t) => Entry::Valid(f(t)),
        Entry::Invalid(v) => Entry::Invalid(v.clone()),
    }
}

fn named<T>(
    m: &Map<String, Value>,
    read: impl Fn(&Value) -> Result<T, String>,
) -> NamedMap<Entry<T>> {
    m.iter()
        .map(|(k, v)| {
            let e = match read(v) {
                Ok(t) => Entry::Valid(t),
                Err(_) => Entry::Invalid(v.clone()),
            };
            (k.clone(), e)
        })
        .collect()
}

fn take_body(extra: &mut Map<String, Value>) -> Body {
    Body {
        position: json::take(extra, "position", json::vec3),
        orientation: json::take(extra, "orientation", json::quat),
        shape: json::take(extra, "shape", |v| {
            json::string(v).map(|s| Shape::parse(&s))
        }),
        size: json::take(extra, "size", json::vec3),
        open: json::take(extra, "open", json::boolean),
        extra: Map::new(),
    }
}

pub(crate) fn read_body(v: &Value) -> Result<Body, String> {
    let mut extra = json::object(v)?.clone();
    let mut b = take_body(&mut extra);
    b.extra = extra;
    Ok(b)
}

pub(crate) fn read_instance(v: &Value) -> Result<Instance, String> {
    let mut extra = json::object(v)?.clone();
    let type_name = json::take(&mut extra, "type", json::string);
    let asset = json::take(&mut extra, "asset", json::string);
    let state = json::take(&mut extra, "state", |v| {
        json::string(v).map(|s| ObjectState::parse(&s))
    });
    let hidden = json::take(&mut extra, "hidden", |v| json::object(v).cloned());
    let mut body = take_body(&mut extra);
    body.extra = extra;
    Ok(Instance {
        type_name,
        asset,
        state,
        hidden,
        body,
    })
}

pub(crate) fn read_robot(v: &Value) -> Result<RobotStart, String> {
    let mut extra = json::object(v)?.clone();
    Ok(RobotStart {
        location: json::take(&mut extra, "location", json::string),
        position: json::take(&mut extra, "position", json::vec3),
        orientation: json::take(&mut extra, "orientation", json::quat),
        holding: json::take(&mut extra, "holding", json::string),
        extra,
    })
}
