//! Validation of an environment: every problem found, each with the JSON path where it is.

use super::environment::{Catalog, Environment, Metadata, Situation, SECTIONS};
use super::json::{self, JsonPath};
use super::names::Entry;
use super::relation::{ObjectState, Relation};
use super::simulation::{Body, Shape, Simulation};
use serde_json::{Map, Value};
use std::collections::{HashMap, HashSet};
use std::fmt;

/// How serious a finding is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Severity {
    /// Something is wrong: a reference to nothing, a wrong type, an unusable pose.
    Error,
    /// Something is suspicious but usable.
    Warning,
}

impl fmt::Display for Severity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Severity::Error => "error",
            Severity::Warning => "warning",
        })
    }
}

/// One problem in an environment file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SceneFinding {
    /// Error or warning.
    pub severity: Severity,
    /// Where: a JSON path such as `$.asset_object_relations.table[0]`.
    pub path: String,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for SceneFinding {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}: {}", self.path, self.severity, self.message)
    }
}

struct Out(Vec<SceneFinding>);

impl Out {
    fn error(&mut self, path: &JsonPath, message: impl Into<String>) {
        self.push(Severity::Error, path, message);
    }

    fn warn(&mut self, path: &JsonPath, message: impl Into<String>) {
        self.push(Severity::Warning, path, message);
    }

    fn push(&mut self, severity: Severity, path: &JsonPath, message: impl Into<String>) {
        self.0.push(SceneFinding {
            severity,
            path: path.to_string(),
            message: message.into(),
        });
    }
}

type Reader = fn(&Value) -> Option<String>;

fn vec3_err(v: &Value) -> Option<String> {
    json::vec3(v).err()
}
fn quat_err(v: &Value) -> Option<String> {
    json::quat(v).err()
}
fn string_err(v: &Value) -> Option<String> {
    json::string(v).err()
}
fn bool_err(v: &Value) -> Option<String> {
    json::boolean(v).err()
}
fn object_err(v: &Value) -> Option<String> {
    json::object(v).err()
}

/// Reports modelled members that stayed in `extra` because their value had the wrong type.
fn wrong_types(
    out: &mut Out,
    extra: &Map<String, Value>,
    path: &JsonPath,
    fields: &[(&str, Reader)],
) {
    for (key, read) in fields {
        if let Some(v) = extra.get(*key) {
            if v.is_null() {
                continue;
            }
            if let Some(msg) = read(v) {
                out.error(&path.key(key), msg);
            }
        }
    }
}

fn check_quat(out: &mut Out, path: &JsonPath, q: [f64; 4]) {
    if !json::is_unit(q) {
        let n = json::normalize(q);
        out.error(
            path,
            format!(
                "{q:?} is not a unit quaternion (length {:.6}); normalised it is [{:.6}, {:.6}, {:.6}, {:.6}]",
                json::quat_norm(q),
                n[0],
                n[1],
                n[2],
                n[3]
            ),
        );
    }
}

/// The names for a message: all of them when there are few, else the first ones and how many there are (a
/// scene with thousands of names would otherwise repeat them all in every finding about one).
fn list(names: &[&str]) -> String {
    const SHOWN: usize = 20;
    if names.is_empty() {
        "none".into()
    } else if names.len() <= SHOWN {
        names.join(", ")
    } else {
        format!(
            "{}, ... ({} in all)",
            names[..SHOWN].join(", "),
            names.len()
        )
    }
}

/// The scene's names, gathered once, so that checking each reference takes constant time.
struct Names<'a> {
    env: &'a Environment,
    assets: HashSet<&'a str>,
    object_types: HashSet<&'a str>,
    /// Assets that some location lists in `location_asset_relations`.
    located: HashSet<&'a str>,
    /// For each asset, the objects its `asset_object_relations` list names.
    related: HashMap<&'a str, HashSet<&'a str>>,
    asset_list: String,
    object_list: String,
    location_list: String,
}

impl<'a> Names<'a> {
    fn new(env: &'a Environment) -> Self {
        let assets = env.asset_names();
        let objects = env.object_names();
        let mut located = HashSet::new();
        for (_, e) in env.location_asset_relations.iter().flat_map(|m| m.iter()) {
            if let Some(l) = e.valid() {
                located.extend(l.iter().filter_map(|a| a.valid().map(String::as_str)));
            }
        }
        let mut related: HashMap<&str, HashSet<&str>> = HashMap::new();
        for (asset, e) in env.asset_object_relations.iter().flat_map(|m| m.iter()) {
            if let Some(l) = e.valid() {
                related.entry(asset).or_default().extend(
                    l.iter()
                        .filter_map(|r| r.valid().map(|r| r.object.as_str())),
                );
            }
        }
        Names {
            env,
            asset_list: list(&assets),
            object_list: list(&objects),
            location_list: list(&env.location_names()),
            assets: assets.into_iter().collect(),
            object_types: objects.into_iter().collect(),
            located,
            related,
        }
    }

    /// [`Environment::is_asset`].
    fn is_asset(&self, name: &str) -> bool {
        self.assets.contains(name)
    }

    /// [`Environment::is_object`].
    fn is_object(&self, name: &str) -> bool {
        self.object_types.contains(name)
            || self.env.sim().is_some_and(|s| s.instance(name).is_some())
    }
}

/// Checks an environment and returns every problem found, in file order.
///
/// References are only checked against sections the file has: without `objects_metadata` no object name is
/// reported unknown, since the paper allows leaving sections out.
pub fn validate(env: &Environment) -> Vec<SceneFinding> {
    let mut out = Out(Vec::new());
    let root = env.sections_path();
    if !env.wrapped {
        if let Some(v) = env.extra.get(super::environment::ENVIRONMENT_KEY) {
            out.error(
                &root.key(super::environment::ENVIRONMENT_KEY),
                format!("expected an object, found {}", json::type_name(v)),
            );
        }
    }
    for key in SECTIONS {
        if let Some(v) = env.extra.get(key) {
            if !v.is_null() {
                let expected = if key == "assets_metadata" || key == "objects_metadata" {
                    "an object keyed by name or a list of names"
                } else {
                    "an object keyed by name"
                };
                out.error(
                    &root.key(key),
                    format!("expected {expected}, found {}", json::type_name(v)),
                );
            }
        }
    }
    locations(env, &root, &mut out);
    if let Some(c) = &env.objects_metadata {
        catalog(c, &root.key(SECTIONS[1]), "object", &mut out);
    }
    if let Some(c) = &env.assets_metadata {
        catalog(c, &root.key(SECTIONS[2]), "asset", &mut out);
    }
    let names = Names::new(env);
    asset_object_relations(&names, &root, &mut out);
    location_asset_relations(&names, &root, &mut out);
    if let Some(sim) = &env.simulation {
        let path = env.simulation_path();
        match sim {
            Entry::Valid(s) => simulation(&names, s, &path, &mut out),
            Entry::Invalid(v) => out.error(
                &path,
                format!("expected an object, found {}", json::type_name(v)),
            ),
        }
    } else {
        // No simulation block: the simulator derives the world; report what is wrong with its layout.
        for (path, message) in super::derive::derive_world(env).notes {
            out.0.push(SceneFinding {
                severity: Severity::Warning,
                path,
                message,
            });
        }
    }
    out.0
}

fn locations(env: &Environment, root: &JsonPath, out: &mut Out) {
    let Some(locs) = &env.semantic_map_locations else {
        return;
    };
    let base = root.key(SECTIONS[0]);
    for (name, e) in locs.iter() {
        let path = base.key(name);
        let loc = match e {
            Entry::Valid(l) => l,
            Entry::Invalid(v) => {
                out.error(
                    &path,
                    format!(
                        "expected an object with position and orientation, found {}",
                        json::type_name(v)
                    ),
                );
                continue;
            }
        };
        wrong_types(
            out,
            &loc.extra,
            &path,
            &[("position", vec3_err), ("orientation", quat_err)],
        );
        let bad_pos = loc.extra.get("position").is_some_and(|v| !v.is_null());
        if loc.position.is_none() && !bad_pos {
            out.error(&path, format!("location '{name}' has no position"));
        }
        let bad_or = loc.extra.get("orientation").is_some_and(|v| !v.is_null());
        match loc.orientation {
            Some(q) => check_quat(out, &path.key("orientation"), q),
            None if !bad_or => out.warn(&path, format!("location '{name}' has no orientation")),
            None => {}
        }
    }
}

fn situation(s: &Situation, path: &JsonPath, out: &mut Out) {
    wrong_types(
        out,
        &s.extra,
        path,
        &[
            ("grasp_type", string_err),
            ("hand_laterality", string_err),
            ("approach_direction", vec3_err),
            ("depart_direction", vec3_err),
            ("attach_direction", vec3_err),
            ("detach_direction", vec3_err),
            ("nav_position", vec3_err),
            ("bring_frame", string_err),
            ("bring_position", vec3_err),
            ("bring_orientation", quat_err),
        ],
    );
    if let Some(q) = s.bring_orientation {
        check_quat(out, &path.key("bring_orientation"), q);
    }
    if let Some(h) = &s.hand_laterality {
        if h != "right" && h != "left" {
            out.warn(
                &path.key("hand_laterality"),
                format!("hand_laterality '{h}' is neither 'right' nor 'left'"),
            );
        }
    }
}

fn metadata(md: &Metadata, path: &JsonPath, out: &mut Out) {
    for (name, s) in md.situations.iter() {
        situation(s, &path.key(name), out);
    }
}

fn catalog(c: &Catalog, path: &JsonPath, what: &str, out: &mut Out) {
    match c {
        Catalog::Map(m) => {
            for (name, e) in m.iter() {
                match e {
                    Entry::Valid(md) => metadata(md, &path.key(name), out),
                    Entry::Invalid(v) => out.error(
                        &path.key(name),
                        format!(
                            "expected the {what}'s metadata as an object, found {}",
                            json::type_name(v)
                        ),
                    ),
                }
            }
        }
        Catalog::List(l) => {
            let mut seen: HashSet<&str> = HashSet::new();
            for (i, e) in l.iter().enumerate() {
                match e {
                    Entry::Valid(s) => {
                        if s.trim().is_empty() {
                            out.error(&path.index(i), format!("empty {what} name"));
                        } else if !seen.insert(s) {
                            out.warn(&path.index(i), format!("{what} '{s}' is listed twice"));
                        }
                    }
                    Entry::Invalid(v) => out.error(
                        &path.index(i),
                        format!(
                            "expected an {what} name (a string), found {}",
                            json::type_name(v)
                        ),
                    ),
                }
            }
        }
    }
}

fn asset_object_relations(names: &Names<'_>, root: &JsonPath, out: &mut Out) {
    let env = names.env;
    let Some(rels) = &env.asset_object_relations else {
        return;
    };
    let base = root.key(SECTIONS[3]);
    for (asset, e) in rels.iter() {
        let path = base.key(asset);
        if env.assets_metadata.is_some() && !names.is_asset(asset) {
            out.error(
                &path,
                format!(
                    "'{asset}' is not an asset (assets_metadata has: {})",
                    names.asset_list
                ),
            );
        }
        let items = match e {
            Entry::Valid(l) => l,
            Entry::Invalid(v) => {
                out.error(
                    &path,
                    format!(
                        "expected a list of object names, found {}",
                        json::type_name(v)
                    ),
                );
                continue;
            }
        };
        for (i, item) in items.iter().enumerate() {
            let p = path.index(i);
            match item {
                Entry::Valid(r) => relation(names, asset, r, &p, out),
                Entry::Invalid(Value::String(s)) => {
                    let msg = Relation::parse(s)
                        .err()
                        .unwrap_or_else(|| "unreadable entry".into());
                    out.error(&p, msg);
                }
                Entry::Invalid(v) => out.error(
                    &p,
                    format!(
                        "expected an object name such as \"(on_something)cup\", found {}",
                        json::type_name(v)
                    ),
                ),
            }
        }
    }
}

fn relation(names: &Names<'_>, asset: &str, r: &Relation, path: &JsonPath, out: &mut Out) {
    let env = names.env;
    let known_sections = env.objects_metadata.is_some() || env.assets_metadata.is_some();
    let known = names.is_object(&r.object) || names.is_asset(&r.object);
    if known_sections && !known {
        out.error(
            path,
            format!(
                "'{}' (listed under '{asset}') is not an object or asset of the scene (objects: {})",
                r.object, names.object_list
            ),
        );
    }
    if let Some(s @ ObjectState::Other(_)) = &r.state {
        out.warn(
            path,
            format!(
                "unknown state '{s}'; the paper's states are on_something, inside_something, inside_hand, closed, open"
            ),
        );
    }
    if let Some(arg) = &r.state_arg {
        if arg != asset && known_sections && !names.is_asset(arg) && !names.is_object(arg) {
            out.error(
                path,
                format!("state argument '{arg}' is not an asset or object"),
            );
        }
    }
}

fn location_asset_relations(names: &Names<'_>, root: &JsonPath, out: &mut Out) {
    let env = names.env;
    let Some(rels) = &env.location_asset_relations else {
        return;
    };
    let base = root.key(SECTIONS[4]);
    for (loc, e) in rels.iter() {
        let path = base.key(loc);
        if env.semantic_map_locations.is_some() && !env.is_location(loc) {
            out.error(
                &path,
                format!(
                    "'{loc}' is not a location (semantic_map_locations has: {})",
                    names.location_list
                ),
            );
        }
        let items = match e {
            Entry::Valid(l) => l,
            Entry::Invalid(v) => {
                out.error(
                    &path,
                    format!(
                        "expected a list of asset names, found {}",
                        json::type_name(v)
                    ),
                );
                continue;
            }
        };
        for (i, item) in items.iter().enumerate() {
            let p = path.index(i);
            match item {
                Entry::Valid(a) => {
                    if env.assets_metadata.is_some() && !names.is_asset(a) {
                        out.error(
                            &p,
                            format!(
                                "'{a}' is not an asset (assets_metadata has: {})",
                                names.asset_list
                            ),
                        );
                    }
                }
                Entry::Invalid(v) => out.error(
                    &p,
                    format!(
                        "expected an asset name (a string), found {}",
                        json::type_name(v)
                    ),
                ),
            }
        }
    }
    if let Some(c) = &env.assets_metadata {
        let cpath = root.key(SECTIONS[2]);
        let list_form = matches!(c, Catalog::List(_));
        for (i, a) in c.names().into_iter().enumerate() {
            if !names.located.contains(a) {
                let p = if list_form {
                    cpath.index(i)
                } else {
                    cpath.key(a)
                };
                out.warn(
                    &p,
                    format!(
                        "asset '{a}' is at no location (location_asset_relations does not list it)"
                    ),
                );
            }
        }
    }
}

fn body(b: &Body, path: &JsonPath, out: &mut Out) {
    wrong_types(
        out,
        &b.extra,
        path,
        &[
            ("position", vec3_err),
            ("orientation", quat_err),
            ("shape", string_err),
            ("size", vec3_err),
            ("open", bool_err),
        ],
    );
    if let Some(q) = b.orientation {
        check_quat(out, &path.key("orientation"), q);
    }
    if let Some(s) = b.size {
        if s.iter().any(|&x| x <= 0.0) {
            out.error(
                &path.key("size"),
                format!("size {s:?} must be positive in x, y and z"),
            );
        }
    }
    if let Some(Shape::Other(s)) = &b.shape {
        out.warn(
            &path.key("shape"),
            format!("unknown shape '{s}' (known: box, cylinder, sphere)"),
        );
    }
}

fn simulation(names: &Names<'_>, sim: &Simulation, path: &JsonPath, out: &mut Out) {
    let env = names.env;
    wrong_types(
        out,
        &sim.extra,
        path,
        &[("assets", object_err), ("instances", object_err)],
    );
    if let Some(assets) = &sim.assets {
        let base = path.key("assets");
        for (name, e) in assets.iter() {
            let p = base.key(name);
            if env.assets_metadata.is_some() && !names.is_asset(name) {
                out.error(
                    &p,
                    format!(
                        "'{name}' is not an asset (assets_metadata has: {})",
                        names.asset_list
                    ),
                );
            }
            match e {
                Entry::Valid(b) => body(b, &p, out),
                Entry::Invalid(v) => out.error(
                    &p,
                    format!("expected an object, found {}", json::type_name(v)),
                ),
            }
        }
    }
    if let Some(instances) = &sim.instances {
        let base = path.key("instances");
        for (name, e) in instances.iter() {
            let p = base.key(name);
            let inst = match e {
                Entry::Valid(i) => i,
                Entry::Invalid(v) => {
                    out.error(
                        &p,
                        format!("expected an object, found {}", json::type_name(v)),
                    );
                    continue;
                }
            };
            wrong_types(
                out,
                &inst.body.extra,
                &p,
                &[
                    ("type", string_err),
                    ("asset", string_err),
                    ("state", string_err),
                    ("hidden", object_err),
                ],
            );
            body(&inst.body, &p, out);
            if names.object_types.contains(name) || names.is_asset(name) {
                out.warn(
                    &p,
                    format!("instance '{name}' has the same name as an object type or asset"),
                );
            }
            let types = env.objects_metadata.as_ref();
            match &inst.type_name {
                None if !inst.body.extra.contains_key("type") => {
                    out.error(&p, format!("instance '{name}' has no type"))
                }
                Some(t) if types.is_some() && !names.object_types.contains(t.as_str()) => out
                    .error(
                        &p.key("type"),
                        format!(
                            "instance '{name}' has unknown type '{t}' (objects_metadata has: {})",
                            names.object_list
                        ),
                    ),
                _ => {}
            }
            if let Some(s @ ObjectState::Other(_)) = &inst.state {
                out.warn(
                    &p.key("state"),
                    format!("unknown state '{s}'; expected on_something, inside_something or inside_hand"),
                );
            }
            if let Some(a) = &inst.asset {
                if env.assets_metadata.is_some() && !names.is_asset(a) {
                    out.error(
                        &p.key("asset"),
                        format!("instance '{name}' starts at unknown asset '{a}'"),
                    );
                } else if let (Some(t), Some(_)) = (&inst.type_name, &env.asset_object_relations) {
                    let listed = names
                        .related
                        .get(a.as_str())
                        .is_some_and(|r| r.contains(t.as_str()) || r.contains(name));
                    if !listed {
                        out.warn(
                            &p.key("asset"),
                            format!(
                                "instance '{name}' starts at '{a}' but asset_object_relations.{a} does not list '{t}'"
                            ),
                        );
                    }
                }
            }
        }
    }
    match &sim.robot {
        Some(Entry::Invalid(v)) => out.error(
            &path.key("robot"),
            format!("expected an object, found {}", json::type_name(v)),
        ),
        Some(Entry::Valid(r)) => {
            let p = path.key("robot");
            wrong_types(
                out,
                &r.extra,
                &p,
                &[
                    ("location", string_err),
                    ("position", vec3_err),
                    ("orientation", quat_err),
                    ("holding", string_err),
                ],
            );
            if let Some(q) = r.orientation {
                check_quat(out, &p.key("orientation"), q);
            }
            if let Some(l) = &r.location {
                if env.semantic_map_locations.is_some() && !env.is_location(l) {
                    out.error(&p.key("location"), format!("'{l}' is not a location"));
                }
            }
            if let Some(h) = &r.holding {
                if sim.instance(h).is_none() {
                    out.error(&p.key("holding"), format!("'{h}' is not an instance"));
                }
            }
        }
        None => {}
    }
}
