//! Building scenes rather than only editing them: the palette of things an author adds
//! (`assets/palette.json`), adding them where there is room, duplicating, removing and renaming
//! instances, and a new empty scene (`assets/scene_template/environment.json`).
//!
//! Like the edits of [`crate::scene`], every function refuses with a message and leaves the environment as
//! it was, or changes what it names plus the references to it. A scene whose world is derived (no
//! `simulation` block) gets the derived world written out first, since a palette item has a body.

use super::edit::{
    catalog_add, check_name, check_position, is_object_type, remove_from_relations,
    rename_in_relations, rename_key, sim_mut, thing_name_taken, transact, write_derived_simulation,
};
use super::environment::{Catalog, Environment, Location};
use super::names::{Entry, NamedMap};
use super::relation::ObjectState;
use super::simulation::{Body, Instance, Shape, Simulation};
use serde::Deserialize;
use serde_json::{Map, Value};
use std::sync::OnceLock;

const PALETTE_JSON: &str = include_str!("../../assets/palette.json");
const TEMPLATE_JSON: &str = include_str!("../../assets/scene_template/environment.json");

/// The first location of a new scene, where the robot starts.
pub const NEW_SCENE_LOCATION: &str = "start_area";

/// One thing of the palette: an asset or an object with its body and starting properties.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Template {
    /// Stable identifier (`table`, `cabinet`, `cup`).
    pub id: String,
    /// What the palette shows.
    pub label: String,
    /// The base name of what is added (`table`, then `table_2`, ...); an object's type.
    pub name: String,
    /// `box` or `cylinder`.
    pub shape: String,
    /// Extent `[x, y, z]` in metres.
    pub size: [f64; 3],
    /// An open container things can be put into.
    #[serde(default)]
    pub container: bool,
    /// Has a door or lid (starts closed).
    #[serde(default)]
    pub openable: bool,
    /// An asset's starting dirt (0 to 1).
    #[serde(default)]
    pub dirt: Option<f64>,
    /// An object's starting hidden properties.
    #[serde(default)]
    pub hidden: Map<String, Value>,
}

/// The palette: assets and objects an author can add.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Palette {
    /// Box, table, open container, cabinet with a door.
    pub assets: Vec<Template>,
    /// Cup, bottle, cloth, cookie.
    pub objects: Vec<Template>,
}

impl Palette {
    /// The asset template `id`.
    pub fn asset(&self, id: &str) -> Option<&Template> {
        self.assets.iter().find(|t| t.id == id)
    }

    /// The object template `id`.
    pub fn object(&self, id: &str) -> Option<&Template> {
        self.objects.iter().find(|t| t.id == id)
    }
}

/// The palette shipped in `assets/palette.json` (parsed once; a broken file is a build-time test failure,
/// and yields an empty palette rather than a panic).
pub fn palette() -> &'static Palette {
    static P: OnceLock<Palette> = OnceLock::new();
    P.get_or_init(|| {
        serde_json::from_str(PALETTE_JSON).unwrap_or(Palette {
            assets: Vec::new(),
            objects: Vec::new(),
        })
    })
}

/// The palette file's parse error, if any (for the test that keeps it readable).
pub fn palette_error() -> Option<String> {
    serde_json::from_str::<Palette>(PALETTE_JSON)
        .err()
        .map(|e| format!("assets/palette.json: {e}"))
}

/// A new empty scene: the floor, the robot at [`NEW_SCENE_LOCATION`], nothing else.
pub fn new_scene_environment() -> Result<Environment, String> {
    Environment::from_json_str(TEMPLATE_JSON)
        .map_err(|e| format!("assets/scene_template/environment.json: {e}"))
}

/// The first free name `base`, `base_2`, `base_3`, ... in the namespace of assets, object types and
/// instances (and locations, with `location`).
pub fn free_name(env: &Environment, base: &str, location: bool) -> String {
    let taken = |n: &str| {
        thing_name_taken(env, n).is_some()
            || (location && env.is_location(n))
            || env
                .asset_object_relations
                .as_ref()
                .is_some_and(|m| m.contains_key(n))
    };
    if !taken(base) {
        return base.to_string();
    }
    (2..)
        .map(|i| format!("{base}_{i}"))
        .find(|n| !taken(n))
        .unwrap_or_else(|| base.to_string())
}

/// The first free instance name of type `ty`: `cup_1`, `cup_2`, ...
fn free_instance_name(env: &Environment, ty: &str) -> String {
    (1..)
        .map(|i| format!("{ty}_{i}"))
        .find(|n| thing_name_taken(env, n).is_none())
        .unwrap_or_else(|| format!("{ty}_x"))
}

/// Makes the simulation block explicit (writing the derived world) so bodies can be added.
fn explicit_sim(env: &mut Environment) -> Result<&mut Simulation, String> {
    if env.derives_world() {
        write_derived_simulation(env)?;
    }
    sim_mut(env).ok_or_else(|| "the simulation block is not an object; fix it in the JSON".into())
}

fn shape_of(t: &Template) -> Result<Shape, String> {
    match t.shape.as_str() {
        "box" => Ok(Shape::Box),
        "cylinder" => Ok(Shape::Cylinder),
        other => Err(format!(
            "palette item '{}': unknown shape '{other}' (box or cylinder)",
            t.id
        )),
    }
}

fn check_size(what: &str, size: [f64; 3]) -> Result<(), String> {
    if size.iter().all(|v| v.is_finite() && *v > 0.0 && *v <= 20.0) {
        Ok(())
    } else {
        Err(format!(
            "the size {size:?} of {what} must be three positive numbers of at most 20 m"
        ))
    }
}

fn round3(p: [f64; 3]) -> [f64; 3] {
    p.map(|v| (v * 1000.0).round() / 1000.0)
}

/// Whether any entry of `asset_object_relations` has a state prefix (`(on_something)cup`): new entries
/// follow the scene's habit.
pub fn scene_uses_prefixes(env: &Environment) -> bool {
    env.asset_object_relations.iter().any(|m| {
        m.iter().any(|(_, l)| {
            l.valid().is_some_and(|l| {
                l.iter()
                    .any(|r| r.valid().is_some_and(|r| r.state.is_some()))
            })
        })
    })
}

/// Adds asset `t` (a palette template, with `size`) as `name` (or the first free name from the
/// template's) with its base centre at `position` (z is where its bottom stands) and heading `yaw`:
/// listed in `assets_metadata`, an empty list in `asset_object_relations` when the scene keeps one per
/// asset, and a body in `simulation.assets`. Returns the name.
pub fn add_asset_from(
    env: &mut Environment,
    t: &Template,
    name: Option<&str>,
    position: [f64; 3],
    yaw: f64,
    size: [f64; 3],
) -> Result<String, String> {
    let name = match name {
        Some(n) => n.to_string(),
        None => free_name(env, &t.name, false),
    };
    check_name("asset", &name)?;
    if let Some(why) = thing_name_taken(env, &name) {
        return Err(why);
    }
    check_position(&format!("asset '{name}'"), position)?;
    check_size(&format!("asset '{name}'"), size)?;
    let shape = shape_of(t)?;
    let n = name.clone();
    transact(env, move |env| {
        catalog_add(env.assets_metadata.get_or_insert_with(Catalog::default), &n);
        env.asset_object_relations
            .get_or_insert_with(NamedMap::new)
            .insert(n.as_str(), Entry::Valid(Vec::new()));
        let mut extra = Map::new();
        if t.container {
            extra.insert("kind".into(), Value::String("container".into()));
        }
        if t.openable {
            extra.insert("openable".into(), Value::Bool(true));
        }
        if let Some(d) = t.dirt.filter(|d| *d > 0.0) {
            extra.insert("dirt".into(), super::json::number_value(d.clamp(0.0, 1.0)));
        }
        let body = Body {
            position: Some(round3(position)),
            orientation: Some(super::quat_of_yaw(yaw)),
            shape: Some(shape),
            size: Some(round3(size)),
            open: t.openable.then_some(false),
            extra,
        };
        let sim = explicit_sim(env)?;
        sim.assets
            .get_or_insert_with(NamedMap::new)
            .insert(n.as_str(), Entry::Valid(body));
        Ok(())
    })?;
    Ok(name)
}

/// The height objects rest at on asset body `b`: its top, or a container's inside bottom.
fn rest_height(b: &Body, container: bool) -> f64 {
    let z = b.position.map(|p| p[2]).unwrap_or(0.0);
    let h = b.size.map(|s| s[2]).unwrap_or(0.0);
    if container {
        z + 0.016
    } else {
        z + h
    }
}

/// A free spot for a body of footprint `size` on (or in) asset `asset`: the first cell of a grid over
/// the asset's top, from its centre outwards, clear of the instances already there. `None` when the asset
/// has no usable body or no room.
pub fn free_spot_on(env: &Environment, asset: &str, size: [f64; 3]) -> Option<[f64; 3]> {
    let sim = env.effective_sim()?;
    let b = sim.asset(asset)?;
    let container = b.is_container();
    let [px, py, _] = b.position?;
    let s = b.size?;
    let yaw = b.orientation.map(super::yaw_of).unwrap_or(0.0);
    let (c, sn) = (yaw.cos(), yaw.sin());
    let z = rest_height(b, container);
    let half = [s[0] / 2.0 - size[0] / 2.0, s[1] / 2.0 - size[1] / 2.0];
    if half[0] < 0.0 || half[1] < 0.0 {
        return None;
    }
    let others: Vec<([f64; 3], [f64; 3])> = sim
        .instances
        .iter()
        .flat_map(|m| m.iter())
        .filter_map(|(_, e)| e.valid())
        .filter(|i| i.asset.as_deref() == Some(asset))
        .filter_map(|i| Some((i.body.position?, i.body.size.unwrap_or([0.08; 3]))))
        .collect();
    let step = 0.05;
    let mut cells: Vec<(f64, f64, f64)> = Vec::new();
    let nx = (half[0] / step).floor() as i32;
    let ny = (half[1] / step).floor() as i32;
    for ix in -nx..=nx {
        for iy in -ny..=ny {
            let (lx, ly) = (f64::from(ix) * step, f64::from(iy) * step);
            cells.push((lx * lx + ly * ly, lx, ly));
        }
    }
    cells.sort_by(|a, b| {
        a.0.total_cmp(&b.0)
            .then(a.1.total_cmp(&b.1))
            .then(a.2.total_cmp(&b.2))
    });
    cells.into_iter().find_map(|(_, lx, ly)| {
        let p = [px + c * lx - sn * ly, py + sn * lx + c * ly, z];
        let clear = others.iter().all(|(q, qs)| {
            let gap = 0.01;
            (p[0] - q[0]).abs() >= (size[0] + qs[0]) / 2.0 + gap
                || (p[1] - q[1]).abs() >= (size[1] + qs[1]) / 2.0 + gap
        });
        clear.then_some(round3(p))
    })
}

/// Adds an object of template `t` (with `size` and `hidden` properties) on (or, for an open container,
/// in) asset `asset`, at the first free spot there: its type is listed in `objects_metadata` when new,
/// an instance `<type>_<n>` goes into `simulation.instances`, and the asset lists the type in
/// `asset_object_relations` (with the `(on_something)` / `(inside_something)` prefix when the scene
/// uses prefixes or has no entries yet) unless it already does. Returns the instance's name.
pub fn add_object_from(
    env: &mut Environment,
    t: &Template,
    asset: &str,
    size: [f64; 3],
    hidden: Map<String, Value>,
) -> Result<String, String> {
    if !env.is_asset(asset) {
        return Err(format!("'{asset}' is not an asset"));
    }
    check_size(&format!("a new {}", t.name), size)?;
    let shape = shape_of(t)?;
    let ty = t.name.clone();
    check_name("object type", &ty)?;
    if !is_object_type(env, &ty) {
        if let Some(why) = thing_name_taken(env, &ty) {
            return Err(format!("cannot add the object type '{ty}': {why}"));
        }
    }
    let container = env
        .effective_sim()
        .and_then(|s| s.asset(asset).map(Body::is_container))
        .ok_or_else(|| format!("asset '{asset}' has no body in the simulation"))?;
    let spot = free_spot_on(env, asset, size).ok_or_else(|| {
        format!("no room for a {size:?} m {ty} on '{asset}': move or remove something first")
    })?;
    let mut name = String::new();
    let out = &mut name;
    transact(env, move |env| {
        if !is_object_type(env, &ty) {
            catalog_add(
                env.objects_metadata.get_or_insert_with(Catalog::default),
                &ty,
            );
        }
        // The scene's habit; a scene with no entries yet (a new one) follows the paper's examples,
        // which write `(on_something)cup`.
        let no_entries = env.asset_object_relations.as_ref().is_none_or(|m| {
            m.iter()
                .all(|(_, l)| l.valid().is_some_and(|l| l.is_empty()))
        });
        let prefixed = scene_uses_prefixes(env) || no_entries;
        let state = if container {
            ObjectState::InsideSomething
        } else {
            ObjectState::OnSomething
        };
        if !env.relations_of(asset).iter().any(|r| r.object == ty) {
            super::relate_object_to_asset(env, asset, &ty, prefixed.then(|| state.clone()))?;
        }
        let n = free_instance_name(env, &ty);
        let inst = Instance {
            type_name: Some(ty.clone()),
            asset: Some(asset.to_string()),
            state: Some(state),
            hidden: Some(hidden),
            body: Body {
                position: Some(spot),
                orientation: Some([0.0, 0.0, 0.0, 1.0]),
                shape: Some(shape),
                size: Some(round3(size)),
                open: None,
                extra: Map::new(),
            },
        };
        let sim = explicit_sim(env)?;
        sim.instances
            .get_or_insert_with(NamedMap::new)
            .insert(n.as_str(), Entry::Valid(inst));
        *out = n;
        Ok(())
    })?;
    Ok(name)
}

/// Removes instance `name` from the simulation, and relation entries naming the instance itself.
/// Refuses while the robot starts holding it. The type's entries stay (other instances, or the planner's
/// view of the scene, may still need them).
pub fn remove_instance(env: &mut Environment, name: &str) -> Result<(), String> {
    if env.sim().and_then(|s| s.instance(name)).is_none() {
        return Err(format!("'{name}' is not an instance of the simulation"));
    }
    let held = env
        .sim()
        .and_then(|s| s.robot.as_ref())
        .and_then(Entry::valid)
        .and_then(|r| r.holding.as_deref())
        == Some(name);
    if held {
        return Err(format!(
            "cannot remove '{name}': the robot starts holding it (simulation.robot.holding); clear that first"
        ));
    }
    transact(env, |env| {
        if let Some(m) = sim_mut(env).and_then(|s| s.instances.as_mut()) {
            m.remove(name);
        }
        remove_from_relations(env, name);
        Ok(())
    })
}

/// Renames instance `old` to `new`: its key in `simulation.instances` (keeping its place), the robot's
/// `holding` and relation entries naming it.
pub fn rename_instance(env: &mut Environment, old: &str, new: &str) -> Result<(), String> {
    if env.sim().and_then(|s| s.instance(old)).is_none() {
        return Err(format!("'{old}' is not an instance of the simulation"));
    }
    if old == new {
        return Ok(());
    }
    check_name("instance", new)?;
    if let Some(why) = thing_name_taken(env, new) {
        return Err(why);
    }
    transact(env, |env| {
        if let Some(s) = sim_mut(env) {
            if let Some(m) = s.instances.as_mut() {
                rename_key(m, old, new);
            }
            if let Some(r) = s.robot.as_mut().and_then(Entry::valid_mut) {
                if r.holding.as_deref() == Some(old) {
                    r.holding = Some(new.to_string());
                }
            }
        }
        rename_in_relations(env, old, new);
        Ok(())
    })
}

/// What [`duplicate`] copies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DuplicateKind {
    /// A simulation instance (copied onto a free spot of the same asset).
    Instance,
    /// An asset (its metadata and body, placed beside it; nothing on it is copied, and it stands at no
    /// location until the author relates it).
    Asset,
    /// A semantic-map location (0.5 m to its side, with no assets).
    Location,
}

/// Duplicates `name` (of `kind`) under the first free name; returns the new name.
pub fn duplicate(env: &mut Environment, kind: DuplicateKind, name: &str) -> Result<String, String> {
    match kind {
        DuplicateKind::Instance => {
            let inst = env
                .sim()
                .and_then(|s| s.instance(name))
                .cloned()
                .ok_or_else(|| format!("'{name}' is not an instance of the simulation"))?;
            let ty = inst.type_name.clone().unwrap_or_else(|| name.to_string());
            let asset = inst
                .asset
                .clone()
                .ok_or_else(|| format!("instance '{name}' starts on no asset"))?;
            let size = inst.body.size.unwrap_or([0.08, 0.08, 0.1]);
            let spot = free_spot_on(env, &asset, size)
                .ok_or_else(|| format!("no room on '{asset}' for a copy of '{name}'"))?;
            let new = free_instance_name(env, &ty);
            let mut copy = inst;
            copy.body.position = Some(spot);
            if copy.state == Some(ObjectState::InsideHand) {
                copy.state = Some(ObjectState::OnSomething);
            }
            let n = new.clone();
            transact(env, move |env| {
                sim_mut(env)
                    .and_then(|s| s.instances.as_mut())
                    .ok_or("the simulation has no instances")?
                    .insert(n.as_str(), Entry::Valid(copy));
                Ok(())
            })?;
            Ok(new)
        }
        DuplicateKind::Asset => {
            if !env.is_asset(name) {
                return Err(format!("'{name}' is not an asset"));
            }
            let body = env
                .effective_sim()
                .and_then(|s| s.asset(name).cloned())
                .ok_or_else(|| format!("asset '{name}' has no body in the simulation"))?;
            let base = name
                .rsplit_once('_')
                .filter(|(_, d)| d.chars().all(|c| c.is_ascii_digit()) && !d.is_empty())
                .map(|(b, _)| b)
                .unwrap_or(name);
            let new = free_name(env, base, false);
            let meta = match &env.assets_metadata {
                Some(Catalog::Map(m)) => m.get(name).cloned(),
                _ => None,
            };
            let s = body.size.unwrap_or([0.5; 3]);
            let yaw = body.orientation.map(super::yaw_of).unwrap_or(0.0);
            let off = s[1] + 0.1;
            let p = body.position.unwrap_or([0.0; 3]);
            let mut copy = body;
            copy.position = Some(round3([
                p[0] - yaw.sin() * off,
                p[1] + yaw.cos() * off,
                p[2],
            ]));
            let n = new.clone();
            transact(env, move |env| {
                let c = env.assets_metadata.get_or_insert_with(Catalog::default);
                match (c, meta) {
                    (Catalog::Map(m), Some(meta)) => {
                        m.insert(n.as_str(), meta);
                    }
                    (c, _) => catalog_add(c, &n),
                }
                if let Some(m) = env.asset_object_relations.as_mut() {
                    m.insert(n.as_str(), Entry::Valid(Vec::new()));
                }
                explicit_sim(env)?
                    .assets
                    .get_or_insert_with(NamedMap::new)
                    .insert(n.as_str(), Entry::Valid(copy));
                Ok(())
            })?;
            Ok(new)
        }
        DuplicateKind::Location => {
            let loc = env
                .location(name)
                .cloned()
                .ok_or_else(|| format!("'{name}' is not a location"))?;
            let new = free_name(env, name, true);
            let p = loc.position.unwrap_or([0.0; 3]);
            let yaw = loc.orientation.map(super::yaw_of).unwrap_or(0.0);
            let copy = Location {
                position: Some(round3([
                    p[0] - yaw.sin() * 0.5,
                    p[1] + yaw.cos() * 0.5,
                    p[2],
                ])),
                ..loc
            };
            let n = new.clone();
            transact(env, move |env| {
                env.semantic_map_locations
                    .get_or_insert_with(NamedMap::new)
                    .insert(n.as_str(), Entry::Valid(copy));
                if let Some(m) = env.location_asset_relations.as_mut() {
                    m.insert(n.as_str(), Entry::Valid(Vec::new()));
                }
                Ok(())
            })?;
            Ok(new)
        }
    }
}

/// Where a new asset of footprint `size` stands at location `loc`: in front of the robot's stand there
/// (its near side [`super::STAND_OFF`] m ahead, turned like the location), sliding sideways until it
/// clears the assets already standing (footprints compared as circles around their centres, with
/// [`super::ASSET_GAP`] between). Returns the base centre and yaw.
pub fn spot_in_front_of(env: &Environment, loc: &str, size: [f64; 3]) -> Option<([f64; 3], f64)> {
    let l = env.location(loc)?;
    let p = l.position?;
    let yaw = l.orientation.map(super::yaw_of).unwrap_or(0.0);
    let (c, s) = (yaw.cos(), yaw.sin());
    let ahead = super::STAND_OFF + size[0] / 2.0;
    let sim = env.effective_sim()?;
    let bodies: Vec<([f64; 3], f64)> = sim
        .assets
        .iter()
        .flat_map(|m| m.iter())
        .filter_map(|(_, e)| e.valid())
        .filter_map(|b| {
            let q = b.position?;
            let sz = b.size.unwrap_or([0.5; 3]);
            Some((q, (sz[0] * sz[0] + sz[1] * sz[1]).sqrt() / 2.0))
        })
        .collect();
    let r = (size[0] * size[0] + size[1] * size[1]).sqrt() / 2.0;
    let step = 0.05;
    let lateral = (0..200).map(|k| {
        let m = f64::from((k + 1) / 2) * step;
        if k % 2 == 1 {
            -m
        } else {
            m
        }
    });
    for off in lateral {
        let q = [p[0] + c * ahead - s * off, p[1] + s * ahead + c * off, 0.0];
        let clear = bodies.iter().all(|(b, br)| {
            ((q[0] - b[0]).powi(2) + (q[1] - b[1]).powi(2)).sqrt() >= r + br + super::ASSET_GAP
        });
        if clear {
            return Some((round3(q), yaw));
        }
    }
    None
}

/// Adds asset template `t` with `size` at location `loc` ([`spot_in_front_of`]) and lists it there in
/// `location_asset_relations`; without a location, 1 m beyond everything on the -y side, at no location.
/// Returns the new asset's name.
pub fn add_asset_at(
    env: &mut Environment,
    t: &Template,
    loc: Option<&str>,
    size: [f64; 3],
) -> Result<String, String> {
    let (position, yaw) = match loc {
        Some(l) => {
            if !env.is_location(l) {
                return Err(format!("'{l}' is not a location"));
            }
            spot_in_front_of(env, l, size)
                .ok_or_else(|| format!("no room in front of '{l}' (it needs a position)"))?
        }
        None => {
            let sim = env.effective_sim();
            let min_y = sim
                .iter()
                .flat_map(|s| s.assets.iter().flat_map(|m| m.iter()))
                .filter_map(|(_, e)| e.valid())
                .filter_map(|b| Some(b.position?[1] - b.size.unwrap_or([0.5; 3])[1] / 2.0))
                .fold(0.0_f64, f64::min);
            (
                [1.0, round3([0.0, min_y - 1.0 - size[1] / 2.0, 0.0])[1], 0.0],
                0.0,
            )
        }
    };
    let mut work = env.clone();
    let name = add_asset_from(&mut work, t, None, position, yaw, size)?;
    if let Some(l) = loc {
        super::relate_asset_to_location(&mut work, l, &name)?;
    }
    *env = work;
    Ok(name)
}
