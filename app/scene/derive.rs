//! The default world of a scene whose environment has no `simulation` block, derived from the paper's five
//! sections alone, so that the paper's published files run as they are.
//!
//! The rule (also in the docs, "simulation and robot mapping"):
//!
//! - **Assets** are every name of `assets_metadata`, then names listed in `location_asset_relations` or used
//!   as keys of `asset_object_relations` that are not object types. Each gets a default shape and size from
//!   its name (see [`default_asset_body`]): `table`/`desk`/`counter` a 0.6 × 1.0 × 0.75 m box, `bucket` a
//!   0.3 m cylinder 0.3 m high, `trash_can`/`bin`/`trash`/`garbage` a 0.35 m cylinder 0.6 m high,
//!   `box`/`basket`/`crate` a 0.4 × 0.3 × 0.25 m box, anything else a 0.5 × 0.5 × 0.75 m box. Buckets, bins,
//!   boxes and assets holding an `(inside_something)` object are open containers (`"kind": "container"`).
//! - **Placement**: a location's pose is where the robot's base stands, facing its assets. The location's
//!   assets stand in front of it, side by side across the robot's view (left to right in list order,
//!   [`ASSET_GAP`] apart), their near side [`STAND_OFF`] m ahead of the base centre, turned like the
//!   location. An asset listed at two locations stands at the first; an asset at no location (or at one
//!   without a position) stands in a row 1 m beyond everything else on the -y side.
//! - **Objects**: each object name listed in `asset_object_relations` gets one instance, `<name>_1` (the
//!   first asset listing it wins; a name already taken gets `_2`, ...), of type `<name>`. Instances on one
//!   asset are spread on a grid without overlap ([`OBJECT_GAP`] apart): on a surface from
//!   [`EDGE_MARGIN`] behind its near edge, inside a container on its bottom. An asset grows to fit its
//!   objects. Sizes come from the name ([`default_object_body`]): `cup`/`mug`/`glass` 8 cm cylinders 10 cm
//!   high, `bottle` 7 × 22 cm, `can` 6.6 × 12 cm, `sponge`/`cloth`/`towel`/`rag` 12 × 8 × 3 cm boxes,
//!   `plate` 20 × 2 cm, `cookie` 6 × 1.5 cm, others 7 cm cylinders 10 cm high. An `(inside_hand)` object
//!   starts in the robot's hand.
//! - **Hidden properties are unset**: every instance is empty and clean, every asset clean and closed
//!   (unless a relation says `(open)`); `(open)`/`(closed)` entries make an asset openable.
//! - **The robot** starts at the location named `current_loc` when the map has one, else at the first
//!   location with a position, else at the origin.
//!
//! The derived world is a pure function of the environment: the simulator builds it whenever the file has no
//! `simulation` block, and [`crate::scene::write_derived_simulation`] writes it into the file to edit.

use super::environment::Environment;
use super::json;
use super::names::{Entry, NamedMap};
use super::relation::ObjectState;
use super::simulation::{Body, Instance, RobotStart, Shape, Simulation};
use serde_json::{Map, Value};
use std::borrow::Cow;
use std::collections::HashSet;

/// The location name the paper's prompts use for "where the robot already is".
pub const CURRENT_LOC: &str = "current_loc";
/// Metres from the robot base's centre at a location to the near side of the location's assets.
pub const STAND_OFF: f64 = 0.35;
/// Metres between two assets standing side by side at one location.
pub const ASSET_GAP: f64 = 0.1;
/// Metres between two objects on one asset.
pub const OBJECT_GAP: f64 = 0.15;
/// Metres from a surface's near edge to the centre of the first row of objects on it.
pub const EDGE_MARGIN: f64 = 0.15;
/// Thickness of a container's bottom in the simulated world; objects inside stand on it.
const BOTTOM: f64 = 0.016;
/// Radius kept free around the robot's base at every location, for the overlap notes.
const ROBOT_RADIUS: f64 = 0.3;
/// Above this many assets the pairwise overlap notes are not computed.
const OVERLAP_CHECK_LIMIT: usize = 1000;

/// A default shape for an asset or object: shape, extent `[x, y, z]` and whether it is an open container.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DefaultBody {
    /// Box or upright cylinder.
    pub cylinder: bool,
    /// Extent in metres: x along the robot's view, y across it, z up.
    pub size: [f64; 3],
    /// An open-topped container things can be dropped into.
    pub container: bool,
}

fn has_word(name: &str, words: &[&str]) -> bool {
    let n = name.to_ascii_lowercase();
    words.iter().any(|w| n.contains(w))
}

/// The default body of an asset named `name` (by the words in its name; see the module docs).
pub fn default_asset_body(name: &str) -> DefaultBody {
    let (cylinder, size, container) = if has_word(name, &["table", "desk", "counter"]) {
        (false, [0.6, 1.0, 0.75], false)
    } else if has_word(name, &["bucket"]) {
        (true, [0.3, 0.3, 0.3], true)
    } else if has_word(name, &["trash", "bin", "garbage", "waste"]) {
        (true, [0.35, 0.35, 0.6], true)
    } else if has_word(name, &["box", "basket", "crate"]) {
        (false, [0.4, 0.3, 0.25], true)
    } else {
        (false, [0.5, 0.5, 0.75], false)
    };
    DefaultBody {
        cylinder,
        size,
        container,
    }
}

/// The default body of an object named `name` (by the words in its name; see the module docs).
pub fn default_object_body(name: &str) -> DefaultBody {
    let (cylinder, size) = if has_word(name, &["cup", "mug", "glass"]) {
        (true, [0.08, 0.08, 0.1])
    } else if has_word(name, &["bottle"]) {
        (true, [0.07, 0.07, 0.22])
    } else if has_word(name, &["sponge", "cloth", "towel", "rag"]) {
        (false, [0.12, 0.08, 0.03])
    } else if has_word(name, &["plate"]) {
        (true, [0.2, 0.2, 0.02])
    } else if has_word(name, &["cookie"]) {
        (true, [0.06, 0.06, 0.015])
    } else if has_word(name, &["can"]) {
        (true, [0.066, 0.066, 0.12])
    } else {
        (true, [0.07, 0.07, 0.1])
    };
    DefaultBody {
        cylinder,
        size,
        container: false,
    }
}

/// The derived world and what looks wrong with it (assets overlapping each other or a robot's stand).
#[derive(Debug, Clone, PartialEq)]
pub struct DerivedWorld {
    /// The simulation block the simulator runs.
    pub simulation: Simulation,
    /// Problems of the layout, each with the JSON path of the location (or section) it comes from.
    pub notes: Vec<(String, String)>,
}

/// One asset being laid out.
struct Placed {
    name: String,
    body: DefaultBody,
    /// Centre of the base, map frame.
    position: [f64; 3],
    yaw: f64,
    /// Objects on or in it: name, state, body.
    objects: Vec<(String, Option<ObjectState>, DefaultBody)>,
    /// Where it came from, for notes.
    origin: String,
    open: Option<bool>,
    openable: bool,
}

/// Grid of `n` objects of footprint `pitch` across `width`: (columns, rows).
fn grid(n: usize, pitch: f64, width: f64) -> (usize, usize) {
    if n == 0 {
        return (0, 0);
    }
    let fit = ((width - 0.1) / pitch).floor().max(1.0) as usize;
    let cols = n.min(fit);
    (cols, n.div_ceil(cols))
}

fn pitch_of(objects: &[(String, Option<ObjectState>, DefaultBody)]) -> f64 {
    objects
        .iter()
        .map(|(_, _, b)| b.size[0].max(b.size[1]))
        .fold(0.0, f64::max)
        + OBJECT_GAP
}

fn round(x: f64) -> f64 {
    (x * 1e4).round() / 1e4
}

fn round3(p: [f64; 3]) -> [f64; 3] {
    [round(p[0]), round(p[1]), round(p[2])]
}

/// Grows `body` so its objects fit (see the module docs).
fn fit_objects(p: &mut Placed) {
    let n = p.objects.len();
    if n == 0 {
        return;
    }
    let pitch = pitch_of(&p.objects);
    let s = &mut p.body.size;
    if p.body.container {
        let cols = (n as f64).sqrt().ceil() as usize;
        let rows = n.div_ceil(cols);
        let (w, d) = (cols as f64 * pitch + 0.04, rows as f64 * pitch + 0.04);
        if p.body.cylinder {
            let need = w.hypot(d);
            s[0] = s[0].max(need);
            s[1] = s[1].max(need);
        } else {
            s[0] = s[0].max(d);
            s[1] = s[1].max(w);
        }
    } else {
        s[1] = s[1].max(pitch + 0.1);
        let (_, rows) = grid(n, pitch, s[1]);
        let need = EDGE_MARGIN + (rows - 1) as f64 * pitch + pitch / 2.0 + 0.05;
        s[0] = s[0].max(need);
        if p.body.cylinder {
            let d = s[0].max(s[1]);
            s[0] = d;
            s[1] = d;
        }
    }
}

/// The local `(x, y)` of each object on or in `p` (x along the robot's view, from the asset's centre).
fn object_spots(p: &Placed) -> Vec<(f64, f64)> {
    let n = p.objects.len();
    if n == 0 {
        return Vec::new();
    }
    let pitch = pitch_of(&p.objects);
    let s = p.body.size;
    let (cols, rows) = if p.body.container {
        let cols = (n as f64).sqrt().ceil() as usize;
        (cols, n.div_ceil(cols))
    } else {
        grid(n, pitch, s[1])
    };
    (0..n)
        .map(|i| {
            let (r, c) = (i / cols, i % cols);
            let in_row = if r + 1 == rows { n - r * cols } else { cols };
            let y = (c as f64 - (in_row as f64 - 1.0) / 2.0) * pitch;
            let x = if p.body.container {
                (r as f64 - (rows as f64 - 1.0) / 2.0) * pitch
            } else {
                -s[0] / 2.0 + EDGE_MARGIN + r as f64 * pitch
            };
            // Across the robot's view the first object is on its left (+y), like reading order.
            (x, -y)
        })
        .collect()
}

fn rotate(yaw: f64, x: f64, y: f64) -> (f64, f64) {
    let (s, c) = yaw.sin_cos();
    (c * x - s * y, s * x + c * y)
}

/// The corners of an asset's footprint, map frame.
fn footprint(p: &Placed) -> Vec<(f64, f64)> {
    let (hx, hy) = (p.body.size[0] / 2.0, p.body.size[1] / 2.0);
    [(hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy)]
        .iter()
        .map(|&(x, y)| {
            let (a, b) = rotate(p.yaw, x, y);
            (p.position[0] + a, p.position[1] + b)
        })
        .collect()
}

/// Whether the footprints of two assets overlap (separating axis test on the two rectangles; cylinders are
/// tested as their bounding squares, which errs on the side of reporting).
fn overlap(a: &Placed, b: &Placed) -> bool {
    let (pa, pb) = (footprint(a), footprint(b));
    for yaw in [a.yaw, b.yaw] {
        for axis in [(yaw.cos(), yaw.sin()), (-yaw.sin(), yaw.cos())] {
            let proj = |ps: &[(f64, f64)]| {
                ps.iter()
                    .map(|p| p.0 * axis.0 + p.1 * axis.1)
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                        (lo.min(v), hi.max(v))
                    })
            };
            let ((alo, ahi), (blo, bhi)) = (proj(&pa), proj(&pb));
            if ahi <= blo + 1e-6 || bhi <= alo + 1e-6 {
                return false;
            }
        }
    }
    true
}

/// Distance from a point to an asset's footprint (0 inside).
fn distance_to(p: &Placed, x: f64, y: f64) -> f64 {
    let (lx, ly) = rotate(-p.yaw, x - p.position[0], y - p.position[1]);
    let dx = (lx.abs() - p.body.size[0] / 2.0).max(0.0);
    let dy = (ly.abs() - p.body.size[1] / 2.0).max(0.0);
    dx.hypot(dy)
}

fn location_pose(env: &Environment, name: &str) -> Option<([f64; 3], [f64; 4])> {
    let l = env.location(name)?;
    let p = l.position?;
    if !p.iter().all(|x| x.is_finite()) {
        return None;
    }
    let q = l
        .orientation
        .filter(|q| q.iter().all(|x| x.is_finite()) && json::quat_norm(*q) > 1e-9)
        .map(json::normalize)
        .unwrap_or([0.0, 0.0, 0.0, 1.0]);
    Some((p, q))
}

fn yaw_of(q: [f64; 4]) -> f64 {
    let [x, y, z, w] = q;
    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
}

fn quat_of_yaw(yaw: f64) -> [f64; 4] {
    let h = yaw / 2.0;
    [0.0, 0.0, h.sin(), h.cos()]
}

/// Derives the default world of `env` (see the module docs), with notes on what looks wrong.
pub fn derive_world(env: &Environment) -> DerivedWorld {
    let mut notes = Vec::new();
    let object_types: HashSet<&str> = env.object_names().into_iter().collect();
    // Asset names in order.
    let mut asset_names: Vec<String> = Vec::new();
    let mut seen: HashSet<String> = HashSet::new();
    let mut add = |n: &str, names: &mut Vec<String>| {
        if !n.trim().is_empty() && seen.insert(n.to_string()) {
            names.push(n.to_string());
        }
    };
    for a in env.asset_names() {
        add(a, &mut asset_names);
    }
    if let Some(m) = &env.location_asset_relations {
        for (_, e) in m.iter() {
            for a in e.valid().into_iter().flatten().filter_map(Entry::valid) {
                if !object_types.contains(a.as_str()) {
                    add(a, &mut asset_names);
                }
            }
        }
    }
    if let Some(m) = &env.asset_object_relations {
        for (a, _) in m.iter() {
            if !object_types.contains(a) {
                add(a, &mut asset_names);
            }
        }
    }
    let is_asset: HashSet<&str> = asset_names.iter().map(String::as_str).collect();
    // Objects per asset, one instance per object name (the first asset listing it wins).
    let mut placed_objects: HashSet<String> = HashSet::new();
    let mut assets: Vec<Placed> = Vec::new();
    for name in &asset_names {
        let mut body = default_asset_body(name);
        let mut objects = Vec::new();
        let (mut open, mut openable) = (None, false);
        for r in env.relations_of(name) {
            if is_asset.contains(r.object.as_str()) {
                match r.state {
                    Some(ObjectState::Open) if r.object == *name => {
                        open = Some(true);
                        openable = true;
                    }
                    Some(ObjectState::Closed) if r.object == *name => {
                        open = Some(false);
                        openable = true;
                    }
                    _ => {}
                }
                continue;
            }
            match r.state {
                Some(ObjectState::Open) | Some(ObjectState::Closed) => {
                    // A state of the object itself, not a place: it still stands on the asset.
                }
                Some(ObjectState::InsideSomething) => body.container = true,
                _ => {}
            }
            if placed_objects.insert(r.object.clone()) {
                objects.push((
                    r.object.clone(),
                    r.state.clone(),
                    default_object_body(&r.object),
                ));
            }
        }
        let mut p = Placed {
            name: name.clone(),
            body,
            position: [0.0; 3],
            yaw: 0.0,
            objects,
            origin: "$".into(),
            open,
            openable,
        };
        fit_objects(&mut p);
        assets.push(p);
    }
    // Place the assets of each location in front of it.
    let index: std::collections::HashMap<String, usize> = assets
        .iter()
        .enumerate()
        .map(|(i, p)| (p.name.clone(), i))
        .collect();
    let mut done = vec![false; assets.len()];
    let mut stands: Vec<(String, f64, f64)> = Vec::new();
    let root = if env.wrapped {
        format!("$.{}", super::environment::ENVIRONMENT_KEY)
    } else {
        "$".to_string()
    };
    for loc in env.location_names() {
        let Some((pos, q)) = location_pose(env, loc) else {
            continue;
        };
        stands.push((loc.to_string(), pos[0], pos[1]));
        let here: Vec<usize> = env
            .assets_at(loc)
            .iter()
            .filter_map(|a| index.get(*a).copied())
            .filter(|&i| !done[i])
            .collect::<Vec<_>>();
        let mut unique = Vec::new();
        for i in here {
            if !unique.contains(&i) {
                unique.push(i);
            }
        }
        let width: f64 = unique.iter().map(|&i| assets[i].body.size[1]).sum::<f64>()
            + ASSET_GAP * unique.len().saturating_sub(1) as f64;
        let yaw = yaw_of(q);
        // Left to right as the robot sees them: the first asset is on its left (+y).
        let mut left = width / 2.0;
        for i in unique {
            let a = &mut assets[i];
            let lateral = left - a.body.size[1] / 2.0;
            left -= a.body.size[1] + ASSET_GAP;
            let ahead = STAND_OFF + a.body.size[0] / 2.0;
            let (dx, dy) = rotate(yaw, ahead, lateral);
            a.position = round3([pos[0] + dx, pos[1] + dy, pos[2]]);
            a.yaw = yaw;
            a.origin = format!("{root}.semantic_map_locations.{loc}");
            done[i] = true;
        }
    }
    // Assets at no usable location: a row beyond everything else on the -y side.
    let mut min_y = stands
        .iter()
        .map(|s| s.2 - ROBOT_RADIUS)
        .fold(f64::INFINITY, f64::min);
    for (i, a) in assets.iter().enumerate() {
        if done[i] {
            for (_, y) in footprint(a) {
                min_y = min_y.min(y);
            }
        }
    }
    if !min_y.is_finite() {
        min_y = 0.0;
    }
    let mut x = 0.0;
    for (i, a) in assets.iter_mut().enumerate() {
        if done[i] {
            continue;
        }
        let y = min_y - 1.0 - a.body.size[1] / 2.0;
        a.position = round3([x + a.body.size[0] / 2.0, y, 0.0]);
        x += a.body.size[0] + ASSET_GAP;
        a.origin = format!("{root}.assets_metadata");
        // Validation already warns that the asset is at no location (or that the location has no position).
    }
    if assets.len() <= OVERLAP_CHECK_LIMIT {
        for i in 0..assets.len() {
            for j in i + 1..assets.len() {
                if overlap(&assets[i], &assets[j]) {
                    notes.push((
                        assets[j].origin.clone(),
                        format!(
                            "derived world: assets '{}' and '{}' overlap; give the scene a simulation block to place them",
                            assets[i].name, assets[j].name
                        ),
                    ));
                }
            }
            for (loc, x, y) in &stands {
                if distance_to(&assets[i], *x, *y) < ROBOT_RADIUS {
                    notes.push((
                        format!("{root}.semantic_map_locations.{loc}"),
                        format!(
                            "derived world: asset '{}' is where the robot stands at '{loc}'",
                            assets[i].name
                        ),
                    ));
                }
            }
        }
    }
    // The robot's start.
    let start_loc = if location_pose(env, CURRENT_LOC).is_some() {
        Some(CURRENT_LOC.to_string())
    } else {
        env.location_names()
            .into_iter()
            .find(|l| location_pose(env, l).is_some())
            .map(str::to_string)
    };
    let start = start_loc
        .as_deref()
        .and_then(|l| location_pose(env, l))
        .unwrap_or(([0.0; 3], [0.0, 0.0, 0.0, 1.0]));
    // Instances.
    let mut taken: HashSet<String> = asset_names.iter().cloned().collect();
    taken.extend(object_types.iter().map(|s| s.to_string()));
    let mut instances = NamedMap::new();
    let mut holding = None;
    let mut asset_map = NamedMap::new();
    for a in &assets {
        let spots = object_spots(a);
        for ((object, state, body), (lx, ly)) in a.objects.iter().zip(spots) {
            let mut k = 1;
            let name = loop {
                let n = format!("{object}_{k}");
                if !taken.contains(&n) {
                    break n;
                }
                k += 1;
            };
            taken.insert(name.clone());
            let (position, state) = if matches!(state, Some(ObjectState::InsideHand)) {
                // About where a mobile manipulator carries things: ahead of and beside the base, hand high.
                let yaw = yaw_of(start.1);
                let (dx, dy) = rotate(yaw, 0.38, -0.22);
                holding = Some(name.clone());
                (
                    [start.0[0] + dx, start.0[1] + dy, start.0[2] + 0.95],
                    ObjectState::InsideHand,
                )
            } else {
                let (dx, dy) = rotate(a.yaw, lx, ly);
                let z = if a.body.container {
                    a.position[2] + BOTTOM
                } else {
                    a.position[2] + a.body.size[2]
                };
                let state = if a.body.container {
                    ObjectState::InsideSomething
                } else {
                    ObjectState::OnSomething
                };
                ([a.position[0] + dx, a.position[1] + dy, z], state)
            };
            instances.insert(
                name,
                Entry::Valid(Instance {
                    type_name: Some(object.clone()),
                    asset: Some(a.name.clone()),
                    state: Some(state),
                    hidden: None,
                    body: Body {
                        position: Some(round3(position)),
                        orientation: Some(quat_of_yaw(a.yaw)),
                        shape: Some(if body.cylinder {
                            Shape::Cylinder
                        } else {
                            Shape::Box
                        }),
                        size: Some(body.size),
                        open: None,
                        extra: Map::new(),
                    },
                }),
            );
        }
        let mut extra = Map::new();
        if a.body.container {
            extra.insert("kind".into(), Value::String("container".into()));
        }
        if a.openable {
            extra.insert("openable".into(), Value::Bool(true));
        }
        asset_map.insert(
            a.name.clone(),
            Entry::Valid(Body {
                position: Some(a.position),
                orientation: Some(quat_of_yaw(a.yaw)),
                shape: Some(if a.body.cylinder {
                    Shape::Cylinder
                } else {
                    Shape::Box
                }),
                size: Some(round3(a.body.size)),
                open: a.open,
                extra,
            }),
        );
    }
    let robot = RobotStart {
        location: start_loc,
        position: None,
        orientation: None,
        holding,
        extra: Map::new(),
    };
    DerivedWorld {
        simulation: Simulation {
            assets: Some(asset_map),
            instances: Some(instances),
            robot: Some(Entry::Valid(robot)),
            extra: Map::new(),
        },
        notes,
    }
}

/// The derived simulation block of `env` (see [`derive_world`]).
pub fn derive_simulation(env: &Environment) -> Simulation {
    derive_world(env).simulation
}

impl Environment {
    /// Whether the simulator derives this scene's world: the file has no `simulation` block.
    pub fn derives_world(&self) -> bool {
        self.simulation.is_none()
    }

    /// The simulation the simulator runs: the file's block, or the derived default world when the file has
    /// none ([`derive_simulation`]); `None` when the file's block is not an object.
    pub fn effective_sim(&self) -> Option<Cow<'_, Simulation>> {
        match &self.simulation {
            None => Some(Cow::Owned(derive_simulation(self))),
            Some(Entry::Valid(s)) => Some(Cow::Borrowed(s)),
            Some(Entry::Invalid(_)) => None,
        }
    }
}
