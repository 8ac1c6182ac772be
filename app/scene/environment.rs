//! The paper's environment description: locations, objects, assets and their relations.
//!
//! The model reads leniently: a value of the wrong type is kept exactly as written (in an `extra` map or an
//! [`Entry::Invalid`]) and reported by [`crate::scene::validate`], and members the model does not know are
//! kept too, so a file written by another tool survives a load and save with its meaning unchanged. Modelled
//! members are written first, then the kept ones in their original order.

use super::json::{self, write_object};
use super::names::{Entry, NamedMap};
use super::relation::Relation;
use super::simulation::Simulation;
use crate::format::ParseError;
use serde_json::{Map, Value};

/// The top-level key under which the paper's prompt wraps the environment.
pub const ENVIRONMENT_KEY: &str = "environment";
/// The key of this project's simulation extension (see [`Simulation`]).
pub const SIMULATION_KEY: &str = "simulation";

/// A navigable place of the semantic map: where the robot base stands and which way it faces.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Location {
    /// `position`: `[x, y, z]` in metres, map frame.
    pub position: Option<[f64; 3]>,
    /// `orientation`: a unit quaternion `[x, y, z, w]`.
    pub orientation: Option<[f64; 4]>,
    /// Members not modelled here (or of the wrong type), kept as written.
    pub extra: Map<String, Value>,
}

/// Grasp or manipulation data for one situation of an object or asset (the paper's `"right situation"`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Situation {
    /// `grasp_type`, e.g. `"power"`.
    pub grasp_type: Option<String>,
    /// `hand_laterality`: `"right"` or `"left"`.
    pub hand_laterality: Option<String>,
    /// `approach_direction`: how the hand approaches, `[x, y, z]`.
    pub approach_direction: Option<[f64; 3]>,
    /// `depart_direction`: how the hand leaves, `[x, y, z]`.
    pub depart_direction: Option<[f64; 3]>,
    /// `attach_direction` (assets): direction to place something onto the asset.
    pub attach_direction: Option<[f64; 3]>,
    /// `detach_direction` (assets): direction to lift something off the asset.
    pub detach_direction: Option<[f64; 3]>,
    /// `nav_position`: where the base goes relative to the thing, `[x, y, z]`.
    pub nav_position: Option<[f64; 3]>,
    /// `bring_frame`: the frame `bring_position` is relative to, e.g. `"{find_result}"`.
    pub bring_frame: Option<String>,
    /// `bring_position`: where the hand is brought, `[x, y, z]`.
    pub bring_position: Option<[f64; 3]>,
    /// `bring_orientation`: the hand's orientation there, a unit quaternion.
    pub bring_orientation: Option<[f64; 4]>,
    /// Members not modelled here (or of the wrong type), kept as written.
    pub extra: Map<String, Value>,
}

/// The metadata of one object or asset: its situations (object-valued members) and anything else.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Metadata {
    /// Members whose value is an object, read as situations, in file order.
    pub situations: NamedMap<Situation>,
    /// Members that are not objects, kept as written.
    pub extra: Map<String, Value>,
}

/// `objects_metadata` or `assets_metadata`: an object keyed by name, or (as the paper's appendix writes
/// assets) a bare list of names. The form is kept on save.
#[derive(Debug, Clone, PartialEq)]
pub enum Catalog {
    /// `{ "table": {...}, ... }`.
    Map(NamedMap<Entry<Metadata>>),
    /// `["table", "trash_can", "bucket"]`; non-string items are kept as invalid entries.
    List(Vec<Entry<String>>),
}

impl Default for Catalog {
    fn default() -> Self {
        Catalog::Map(NamedMap::new())
    }
}

impl Catalog {
    /// The names in the catalog, in file order.
    pub fn names(&self) -> Vec<&str> {
        match self {
            Catalog::Map(m) => m.keys().collect(),
            Catalog::List(l) => l
                .iter()
                .filter_map(|e| e.valid().map(String::as_str))
                .collect(),
        }
    }

    /// Whether the catalog names `name`.
    pub fn contains(&self, name: &str) -> bool {
        match self {
            Catalog::Map(m) => m.contains_key(name),
            Catalog::List(l) => l.iter().any(|e| e.valid().is_some_and(|s| s == name)),
        }
    }

    /// The metadata of `name` (only the map form has any).
    pub fn metadata(&self, name: &str) -> Option<&Metadata> {
        match self {
            Catalog::Map(m) => m.get(name).and_then(Entry::valid),
            Catalog::List(_) => None,
        }
    }
}

/// An asset's list in `asset_object_relations`.
pub type RelationList = Vec<Entry<Relation>>;

/// A location's list in `location_asset_relations`.
pub type AssetList = Vec<Entry<String>>;

/// A whole environment file: the paper's five sections plus the simulation extension.
///
/// Sections are `None` when the file does not have them (the paper allows leaving sections out), and stay
/// absent on save.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Environment {
    /// Whether the sections sit under a top-level `"environment"` key, as in the paper's prompt.
    pub wrapped: bool,
    /// `semantic_map_locations`: location name -> pose.
    pub semantic_map_locations: Option<NamedMap<Entry<Location>>>,
    /// `objects_metadata`: object name -> per-situation grasp data.
    pub objects_metadata: Option<Catalog>,
    /// `assets_metadata`: asset name -> per-situation data, or a bare list of names.
    pub assets_metadata: Option<Catalog>,
    /// `asset_object_relations`: asset name -> objects on or in it.
    pub asset_object_relations: Option<NamedMap<Entry<RelationList>>>,
    /// `location_asset_relations`: location name -> assets near it.
    pub location_asset_relations: Option<NamedMap<Entry<AssetList>>>,
    /// The simulation extension, if the file has one.
    pub simulation: Option<Entry<Simulation>>,
    /// Whether `"simulation"` sat inside the `"environment"` object rather than at the top level.
    pub simulation_nested: bool,
    /// Members of the environment object the model does not know (or of the wrong type), kept as written.
    pub extra: Map<String, Value>,
    /// When wrapped: top-level members other than `"environment"` and `"simulation"`, kept as written.
    pub outer_extra: Map<String, Value>,
}

/// The five sections' keys, in the paper's order.
pub const SECTIONS: [&str; 5] = [
    "semantic_map_locations",
    "objects_metadata",
    "assets_metadata",
    "asset_object_relations",
    "location_asset_relations",
];

impl Environment {
    /// Parses an environment file from text. Never panics; malformed JSON gives its line and column.
    pub fn from_json_str(text: &str) -> Result<Environment, ParseError> {
        let value: Value = serde_json::from_str(text).map_err(|e| {
            ParseError::new(
                e.line().max(1) as u32,
                e.column().max(1) as u32,
                e.to_string(),
            )
        })?;
        Environment::from_value(value).map_err(|m| ParseError::new(1, 1, m))
    }

    /// Builds the model from a parsed JSON value; fails only when the top level is not an object.
    pub fn from_value(value: Value) -> Result<Environment, String> {
        let Value::Object(mut top) = value else {
            return Err(format!(
                "an environment file must be a JSON object, found {}",
                json::type_name(&value)
            ));
        };
        let mut env = Environment::default();
        let top_sim = top.shift_remove(SIMULATION_KEY);
        let mut body = match top.shift_remove(ENVIRONMENT_KEY) {
            Some(Value::Object(inner)) => {
                env.wrapped = true;
                env.outer_extra = top;
                inner
            }
            Some(other) => {
                // Not an object: the file is not wrapped; keep the member where it was for validation.
                top.insert(ENVIRONMENT_KEY.to_string(), other);
                top
            }
            None => top,
        };
        let sim = match top_sim {
            Some(v) => Some(v),
            None if env.wrapped => {
                let nested = body.shift_remove(SIMULATION_KEY);
                env.simulation_nested = nested.is_some();
                nested
            }
            None => None,
        };
        env.simulation = sim.map(|v| match Simulation::from_value(&v) {
            Ok(s) => Entry::Valid(s),
            Err(_) => Entry::Invalid(v),
        });
        env.semantic_map_locations = json::take(&mut body, SECTIONS[0], |v| {
            Ok(named(json::object(v)?, read_location))
        });
        env.objects_metadata = json::take(&mut body, SECTIONS[1], read_catalog);
        env.assets_metadata = json::take(&mut body, SECTIONS[2], read_catalog);
        env.asset_object_relations = json::take(&mut body, SECTIONS[3], |v| {
            Ok(named(json::object(v)?, |v| {
                read_list(v, |x| Relation::parse(&json::string(x)?))
            }))
        });
        env.location_asset_relations = json::take(&mut body, SECTIONS[4], |v| {
            Ok(named(json::object(v)?, |v| read_list(v, json::string)))
        });
        env.extra = body;
        Ok(env)
    }

    /// The whole file as a JSON value, in the form it was read (wrapped or not, list or map catalogs).
    pub fn to_value(&self) -> Value {
        let sim = self.simulation.as_ref().map(|s| match s {
            Entry::Valid(s) => s.to_value(),
            Entry::Invalid(v) => v.clone(),
        });
        let mut body = self.sections_value();
        if self.wrapped {
            if self.simulation_nested {
                if let (Some(s), Value::Object(m)) = (sim.clone(), &mut body) {
                    m.insert(SIMULATION_KEY.into(), s);
                }
            }
            let mut top = Map::new();
            top.insert(ENVIRONMENT_KEY.into(), body);
            for (k, v) in &self.outer_extra {
                top.insert(k.clone(), v.clone());
            }
            if !self.simulation_nested {
                if let Some(s) = sim {
                    top.insert(SIMULATION_KEY.into(), s);
                }
            }
            Value::Object(top)
        } else {
            if let (Some(s), Value::Object(m)) = (sim, &mut body) {
                m.insert(SIMULATION_KEY.into(), s);
            }
            body
        }
    }

    /// The file as pretty-printed JSON text with a final newline.
    pub fn to_json_string(&self) -> String {
        let mut s = serde_json::to_string_pretty(&self.to_value()).unwrap_or_default();
        s.push('\n');
        s
    }

    /// What the planner may see: the environment object (never wrapped) without the simulation extension,
    /// which holds ground truth such as whether a cup still has coffee in it that the robot must find out by
    /// looking.
    pub fn planner_view(&self) -> Value {
        self.sections_value()
    }

    fn sections_value(&self) -> Value {
        let locations = self
            .semantic_map_locations
            .as_ref()
            .map(|m| write_named(m, |e| entry_value(e, Location::to_value)));
        let relations = self.asset_object_relations.as_ref().map(|m| {
            write_named(m, |e| {
                entry_value(e, |l| write_list(l, |r| Value::String(r.to_string())))
            })
        });
        let assets_at = self.location_asset_relations.as_ref().map(|m| {
            write_named(m, |e| {
                entry_value(e, |l| write_list(l, |s| Value::String(s.clone())))
            })
        });
        write_object(
            vec![
                (SECTIONS[0], locations),
                (
                    SECTIONS[1],
                    self.objects_metadata.as_ref().map(catalog_value),
                ),
                (
                    SECTIONS[2],
                    self.assets_metadata.as_ref().map(catalog_value),
                ),
                (SECTIONS[3], relations),
                (SECTIONS[4], assets_at),
            ],
            &self.extra,
        )
    }

    /// The JSON path of the paper's sections in the file: `$.environment` when the file wraps them, `$`
    /// otherwise (what findings' paths start with).
    pub fn sections_path(&self) -> json::JsonPath {
        if self.wrapped {
            json::JsonPath::root().key(ENVIRONMENT_KEY)
        } else {
            json::JsonPath::root()
        }
    }

    /// The JSON path of the `simulation` block: inside the wrapped sections when it is nested there,
    /// else at the top (`$.simulation`).
    pub fn simulation_path(&self) -> json::JsonPath {
        if self.simulation_nested {
            self.sections_path().key(SIMULATION_KEY)
        } else {
            json::JsonPath::root().key(SIMULATION_KEY)
        }
    }

    /// The location named `name`, if it is understood.
    pub fn location(&self, name: &str) -> Option<&Location> {
        self.semantic_map_locations.as_ref()?.get(name)?.valid()
    }

    /// The names of all locations, in file order.
    pub fn location_names(&self) -> Vec<&str> {
        self.semantic_map_locations
            .as_ref()
            .map(|m| m.keys().collect())
            .unwrap_or_default()
    }

    /// The names of all object types (`objects_metadata`), in file order.
    pub fn object_names(&self) -> Vec<&str> {
        self.objects_metadata
            .as_ref()
            .map(Catalog::names)
            .unwrap_or_default()
    }

    /// The names of all assets (`assets_metadata`), in file order.
    pub fn asset_names(&self) -> Vec<&str> {
        self.assets_metadata
            .as_ref()
            .map(Catalog::names)
            .unwrap_or_default()
    }

    /// The understood simulation extension, if any.
    pub fn sim(&self) -> Option<&Simulation> {
        self.simulation.as_ref().and_then(Entry::valid)
    }

    /// The names of the simulation's object instances, in file order.
    pub fn instance_names(&self) -> Vec<&str> {
        self.sim()
            .and_then(|s| s.instances.as_ref())
            .map(|m| m.keys().collect())
            .unwrap_or_default()
    }

    /// The type of instance `name` (`cup` for `cup_1`), if the simulation declares one.
    pub fn instance_type(&self, name: &str) -> Option<&str> {
        self.sim()?.instance(name)?.type_name.as_deref()
    }

    /// Whether `name` is an object type or an object instance.
    pub fn is_object(&self, name: &str) -> bool {
        self.objects_metadata
            .as_ref()
            .is_some_and(|c| c.contains(name))
            || self.sim().is_some_and(|s| s.instance(name).is_some())
    }

    /// Whether `name` is an asset.
    pub fn is_asset(&self, name: &str) -> bool {
        self.assets_metadata
            .as_ref()
            .is_some_and(|c| c.contains(name))
    }

    /// Whether `name` is a location of the semantic map.
    pub fn is_location(&self, name: &str) -> bool {
        self.semantic_map_locations
            .as_ref()
            .is_some_and(|m| m.contains_key(name))
    }

    /// The understood relations listed under `asset` in `asset_object_relations`.
    pub fn relations_of(&self, asset: &str) -> Vec<&Relation> {
        self.asset_object_relations
            .as_ref()
            .and_then(|m| m.get(asset))
            .and_then(Entry::valid)
            .map(|l| l.iter().filter_map(Entry::valid).collect())
            .unwrap_or_default()
    }

    /// The assets listed at `location` in `location_asset_relations`.
    pub fn assets_at(&self, location: &str) -> Vec<&str> {
        self.location_asset_relations
            .as_ref()
            .and_then(|m| m.get(location))
            .and_then(Entry::valid)
            .map(|l| {
                l.iter()
                    .filter_map(|e| e.valid().map(String::as_str))
                    .collect()
            })
            .unwrap_or_default()
    }

    /// The locations whose `location_asset_relations` list `asset`.
    pub fn locations_of_asset(&self, asset: &str) -> Vec<&str> {
        self.location_asset_relations
            .as_ref()
            .map(|m| {
                m.iter()
                    .filter(|(_, e)| {
                        e.valid().is_some_and(|l| {
                            l.iter().any(|a| a.valid().is_some_and(|a| a == asset))
                        })
                    })
                    .map(|(k, _)| k)
                    .collect()
            })
            .unwrap_or_default()
    }
}

impl Location {
    /// The location as JSON.
    pub fn to_value(&self) -> Value {
        write_object(
            vec![
                ("position", self.position.map(|p| json::numbers_value(&p))),
                (
                    "orientation",
                    self.orientation.map(|q| json::numbers_value(&q)),
                ),
            ],
            &self.extra,
        )
    }
}

impl Situation {
    /// The situation as JSON.
    pub fn to_value(&self) -> Value {
        let v3 = |p: &Option<[f64; 3]>| p.map(|p| json::numbers_value(&p));
        let s = |p: &Option<String>| p.clone().map(Value::String);
        write_object(
            vec![
                ("grasp_type", s(&self.grasp_type)),
                ("hand_laterality", s(&self.hand_laterality)),
                ("approach_direction", v3(&self.approach_direction)),
                ("depart_direction", v3(&self.depart_direction)),
                ("attach_direction", v3(&self.attach_direction)),
                ("detach_direction", v3(&self.detach_direction)),
                ("nav_position", v3(&self.nav_position)),
                ("bring_frame", s(&self.bring_frame)),
                ("bring_position", v3(&self.bring_position)),
                (
                    "bring_orientation",
                    self.bring_orientation.map(|q| json::numbers_value(&q)),
                ),
            ],
            &self.extra,
        )
    }
}

impl Metadata {
    /// The metadata as JSON: situations first, then the kept members.
    pub fn to_value(&self) -> Value {
        let mut m = Map::new();
        for (k, s) in self.situations.iter() {
            m.insert(k.to_string(), s.to_value());
        }
        for (k, v) in &self.extra {
            if !m.contains_key(k) {
                m.insert(k.clone(), v.clone());
            }
        }
        Value::Object(m)
    }
}

pub(crate) fn read_location(v: &Value) -> Result<Location, String> {
    let mut extra = json::object(v)?.clone();
    Ok(Location {
        position: json::take(&mut extra, "position", json::vec3),
        orientation: json::take(&mut extra, "orientation", json::quat),
        extra,
    })
}

pub(crate) fn read_situation(v: &Value) -> Result<Situation, String> {
    let mut e = json::object(v)?.clone();
    Ok(Situation {
        grasp_type: json::take(&mut e, "grasp_type", json::string),
        hand_laterality: json::take(&mut e, "hand_laterality", json::string),
        approach_direction: json::take(&mut e, "approach_direction", json::vec3),
        depart_direction: json::take(&mut e, "depart_direction", json::vec3),
        attach_direction: json::take(&mut e, "attach_direction", json::vec3),
        detach_direction: json::take(&mut e, "detach_direction", json::vec3),
        nav_position: json::take(&mut e, "nav_position", json::vec3),
        bring_frame: json::take(&mut e, "bring_frame", json::string),
        bring_position: json::take(&mut e, "bring_position", json::vec3),
        bring_orientation: json::take(&mut e, "bring_orientation", json::quat),
        extra: e,
    })
}

pub(crate) fn read_metadata(v: &Value) -> Result<Metadata, String> {
    let obj = json::object(v)?;
    let mut md = Metadata::default();
    for (k, v) in obj {
        match read_situation(v) {
            Ok(s) => {
                md.situations.insert(k.clone(), s);
            }
            Err(_) => {
                md.extra.insert(k.clone(), v.clone());
            }
        }
    }
    Ok(md)
}

fn read_catalog(v: &Value) -> Result<Catalog, String> {
    match v {
        Value::Object(m) => Ok(Catalog::Map(named(m, read_metadata))),
        Value::Array(_) => read_list(v, json::string).map(Catalog::List),
        other => Err(format!(
            "expected an object keyed by name or a list of names, found {}",
            json::type_name(other)
        )),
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

fn read_list<T>(
    v: &Value,
    read: impl Fn(&Value) -> Result<T, String>,
) -> Result<Vec<Entry<T>>, String> {
    let a = v
        .as_array()
        .ok_or_else(|| format!("expected a list, found {}", json::type_name(v)))?;
    Ok(a.iter()
        .map(|x| match read(x) {
            Ok(t) => Entry::Valid(t),
            Err(_) => Entry::Invalid(x.clone()),
        })
        .collect())
}

fn entry_value<T>(e: &Entry<T>, f: impl Fn(&T) -> Value) -> Value {
    match e {
        Entry::Valid(t) => f(t),
        Entry::Invalid(v) => v.clone(),
    }
}

fn write_named<T>(m: &NamedMap<T>, f: impl Fn(&T) -> Value) -> Value {
    Value::Object(m.iter().map(|(k, v)| (k.to_string(), f(v))).collect())
}

fn write_list<T>(l: &[Entry<T>], f: impl Fn(&T) -> Value) -> Value {
    Value::Array(l.iter().map(|e| entry_value(e, &f)).collect())
}

fn catalog_value(c: &Catalog) -> Value {
    match c {
        Catalog::Map(m) => write_named(m, |e| entry_value(e, Metadata::to_value)),
        Catalog::List(l) => write_list(l, |s| Value::String(s.clone())),
    }
}
