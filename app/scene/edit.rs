//! Structured edits of an [`Environment`]: add, remove and rename locations, assets and object types,
//! relate them, and move or retune the simulation's instances, keeping every reference consistent.
//!
//! Every function returns `Err(message)` and leaves the environment exactly as it was (byte-identical
//! [`Environment::to_json_string`]) when it refuses; on success it changes only what it names plus the
//! references to it. File order is kept (a renamed entry stays where it was, a new one goes last), members
//! the model does not know are kept, and a catalog keeps its form (object or bare list).
//!
//! Names must be identifier-like (see [`check_name`]) and unique within their section. Assets and object
//! types share one namespace with the simulation's instances, because `asset_object_relations` entries may
//! name any of them.

use super::environment::{Catalog, Environment, Location, Metadata};
use super::json;
use super::names::{Entry, NamedMap};
use super::relation::{ObjectState, Relation};
use super::simulation::{Instance, RobotStart, Simulation};
use serde_json::Value;

/// The longest name the editor accepts.
pub const MAX_NAME_LEN: usize = 64;

/// Checks that `name` is usable as the name of a `what` ("location", "asset", ...): non-empty, at most
/// [`MAX_NAME_LEN`] characters, starting with a letter or `_`, and made of letters, digits, `_` and `-` only
/// (no spaces, which the paper's names never have, and no brackets, which relation entries use for states).
pub fn check_name(what: &str, name: &str) -> Result<(), String> {
    if name.trim().is_empty() {
        return Err(format!("a {what} name cannot be empty"));
    }
    if name.chars().count() > MAX_NAME_LEN {
        return Err(format!(
            "the {what} name '{name}' is too long (at most {MAX_NAME_LEN} characters)"
        ));
    }
    let first = name.chars().next().unwrap_or('_');
    if !(first.is_alphabetic() || first == '_') {
        return Err(format!(
            "'{name}' is not a valid {what} name: it must start with a letter or '_'"
        ));
    }
    if let Some(bad) = name
        .chars()
        .find(|&c| !(c.is_alphanumeric() || c == '_' || c == '-'))
    {
        return Err(format!(
            "'{name}' is not a valid {what} name: {} is not allowed (use letters, digits, '_' and '-')",
            describe_char(bad)
        ));
    }
    Ok(())
}

fn describe_char(c: char) -> String {
    if c == ' ' {
        "a space".into()
    } else if c.is_whitespace() {
        "whitespace".into()
    } else {
        format!("'{c}'")
    }
}

/// Runs `f` on a copy and keeps the result only when it succeeds, so a refusal changes nothing.
pub(super) fn transact(
    env: &mut Environment,
    f: impl FnOnce(&mut Environment) -> Result<(), String>,
) -> Result<(), String> {
    let mut work = env.clone();
    f(&mut work)?;
    *env = work;
    Ok(())
}

/// Renames key `old` of `m` to `new` in place (keeping its position). `new` must not be present.
pub(super) fn rename_key<T>(m: &mut NamedMap<T>, old: &str, new: &str) {
    if !m.contains_key(old) {
        return;
    }
    let keys: Vec<String> = m.keys().map(str::to_string).collect();
    let mut out = NamedMap::new();
    for k in keys {
        if let Some(v) = m.remove(&k) {
            let k = if k == old { new.to_string() } else { k };
            out.insert(k, v);
        }
    }
    *m = out;
}

pub(super) fn check_position(what: &str, p: [f64; 3]) -> Result<(), String> {
    if p.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(format!(
            "the position {p:?} of {what} must be three finite numbers"
        ))
    }
}

fn check_orientation(what: &str, q: [f64; 4]) -> Result<(), String> {
    if !q.iter().all(|x| x.is_finite()) {
        return Err(format!(
            "the orientation {q:?} of {what} must be four finite numbers"
        ));
    }
    if !json::is_unit(q) {
        let n = json::normalize(q);
        return Err(format!(
            "the orientation {q:?} of {what} is not a unit quaternion (length {:.6}); normalised it is [{:.6}, {:.6}, {:.6}, {:.6}]",
            json::quat_norm(q),
            n[0],
            n[1],
            n[2],
            n[3]
        ));
    }
    Ok(())
}

pub(super) fn join_quoted(names: &[String]) -> String {
    names
        .iter()
        .map(|n| format!("'{n}'"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The valid simulation extension, mutably.
pub(super) fn sim_mut(env: &mut Environment) -> Option<&mut Simulation> {
    env.simulation.as_mut().and_then(Entry::valid_mut)
}

/// Every understood instance, mutably, with its name.
fn instances_mut(env: &mut Environment) -> Vec<(&str, &mut Instance)> {
    sim_mut(env)
        .and_then(|s| s.instances.as_mut())
        .map(|m| {
            m.iter_mut()
                .filter_map(|(k, e)| e.valid_mut().map(|i| (k, i)))
                .collect()
        })
        .unwrap_or_default()
}

/// The names of the instances whose field (picked by `field`) equals `value`.
fn instances_where(
    env: &Environment,
    value: &str,
    field: impl Fn(&Instance) -> Option<&str>,
) -> Vec<String> {
    env.sim()
        .and_then(|s| s.instances.as_ref())
        .map(|m| {
            m.iter()
                .filter(|(_, e)| e.valid().and_then(&field) == Some(value))
                .map(|(k, _)| k.to_string())
                .collect()
        })
        .unwrap_or_default()
}

/// Every understood relation entry of `asset_object_relations`, mutably.
fn relations_mut(env: &mut Environment) -> Vec<&mut Relation> {
    env.asset_object_relations
        .as_mut()
        .map(|m| {
            m.iter_mut()
                .filter_map(|(_, e)| e.valid_mut())
                .flat_map(|l| l.iter_mut().filter_map(Entry::valid_mut))
                .collect()
        })
        .unwrap_or_default()
}

/// Whether `name` is already taken in the namespace shared by assets, object types and instances; the
/// message says by what.
pub(super) fn thing_name_taken(env: &Environment, name: &str) -> Option<String> {
    if env.is_asset(name) {
        return Some(format!("'{name}' is already an asset"));
    }
    if env
        .objects_metadata
        .as_ref()
        .is_some_and(|c| c.contains(name))
    {
        return Some(format!("'{name}' is already an object type"));
    }
    if env
        .sim()
        .is_some_and(|s| s.instances.as_ref().is_some_and(|m| m.contains_key(name)))
    {
        return Some(format!("'{name}' is already an instance of the simulation"));
    }
    None
}

fn catalog_rename(c: &mut Catalog, old: &str, new: &str) {
    match c {
        Catalog::Map(m) => rename_key(m, old, new),
        Catalog::List(l) => {
            for e in l.iter_mut() {
                if let Entry::Valid(s) = e {
                    if s == old {
                        *s = new.to_string();
                    }
                }
            }
        }
    }
}

fn catalog_remove(c: &mut Catalog, name: &str) {
    match c {
        Catalog::Map(m) => {
            m.remove(name);
        }
        Catalog::List(l) => l.retain(|e| e.valid().is_none_or(|s| s != name)),
    }
}

pub(super) fn catalog_add(c: &mut Catalog, name: &str) {
    match c {
        Catalog::Map(m) => {
            m.insert(name, Entry::Valid(Metadata::default()));
        }
        Catalog::List(l) => l.push(Entry::Valid(name.to_string())),
    }
}

/// Renames every relation entry (and state argument) naming `old` to `new`, keeping their states.
pub(super) fn rename_in_relations(env: &mut Environment, old: &str, new: &str) {
    for r in relations_mut(env) {
        if r.object == old {
            r.object = new.to_string();
        }
        if r.state_arg.as_deref() == Some(old) {
            r.state_arg = Some(new.to_string());
        }
    }
}

/// Removes every relation entry naming `name` and drops `name` as a state argument.
pub(super) fn remove_from_relations(env: &mut Environment, name: &str) {
    if let Some(m) = env.asset_object_relations.as_mut() {
        for (_, e) in m.iter_mut() {
            if let Some(l) = e.valid_mut() {
                l.retain(|r| r.valid().is_none_or(|r| r.object != name));
            }
        }
    }
    for r in relations_mut(env) {
        if r.state_arg.as_deref() == Some(name) {
            r.state_arg = None;
        }
    }
}

// ---------------------------------------------------------------------------------------------------
// Locations

/// Adds location `name` at the end of `semantic_map_locations` (creating the section if the file has none)
/// with the given pose. Refuses a bad or taken name, a non-finite position and a non-unit quaternion.
pub fn add_location(
    env: &mut Environment,
    name: &str,
    position: [f64; 3],
    orientation: [f64; 4],
) -> Result<(), String> {
    check_name("location", name)?;
    if env.is_location(name) {
        return Err(format!("'{name}' is already a location"));
    }
    if env
        .location_asset_relations
        .as_ref()
        .is_some_and(|m| m.contains_key(name))
    {
        return Err(format!(
            "location_asset_relations already has an entry '{name}'; remove it in the JSON first"
        ));
    }
    let what = format!("location '{name}'");
    check_position(&what, position)?;
    check_orientation(&what, orientation)?;
    transact(env, |env| {
        env.semantic_map_locations
            .get_or_insert_with(NamedMap::new)
            .insert(
                name,
                Entry::Valid(Location {
                    position: Some(position),
                    orientation: Some(orientation),
                    ..Default::default()
                }),
            );
        Ok(())
    })
}

/// Removes location `name` and its entry in `location_asset_relations`. Refuses when the robot starts there
/// (`simulation.robot.location`); change that first with [`set_robot_location`].
pub fn remove_location(env: &mut Environment, name: &str) -> Result<(), String> {
    if !env.is_location(name) {
        return Err(format!("'{name}' is not a location"));
    }
    if robot_location(env) == Some(name) {
        return Err(format!(
            "the robot starts at '{name}' (simulation.robot.location); choose another start first"
        ));
    }
    transact(env, |env| {
        if let Some(m) = env.semantic_map_locations.as_mut() {
            m.remove(name);
        }
        if let Some(m) = env.location_asset_relations.as_mut() {
            m.remove(name);
        }
        Ok(())
    })
}

/// Renames location `old` to `new` everywhere: its key in `semantic_map_locations` and
/// `location_asset_relations` (both keep their place) and `simulation.robot.location`.
pub fn rename_location(env: &mut Environment, old: &str, new: &str) -> Result<(), String> {
    if !env.is_location(old) {
        return Err(format!("'{old}' is not a location"));
    }
    if old == new {
        return Ok(());
    }
    check_name("location", new)?;
    if env.is_location(new) {
        return Err(format!("'{new}' is already a location"));
    }
    if env
        .location_asset_relations
        .as_ref()
        .is_some_and(|m| m.contains_key(new))
    {
        return Err(format!(
            "location_asset_relations already has an entry '{new}'; remove it in the JSON first"
        ));
    }
    transact(env, |env| {
        if let Some(m) = env.semantic_map_locations.as_mut() {
            rename_key(m, old, new);
        }
        if let Some(m) = env.location_asset_relations.as_mut() {
            rename_key(m, old, new);
        }
        if let Some(r) = robot_mut(env) {
            if r.location.as_deref() == Some(old) {
                r.location = Some(new.to_string());
            }
        }
        Ok(())
    })
}

/// Sets the pose of location `name` (other members of the location are kept).
pub fn set_location_pose(
    env: &mut Environment,
    name: &str,
    position: [f64; 3],
    orientation: [f64; 4],
) -> Result<(), String> {
    let what = format!("location '{name}'");
    check_position(&what, position)?;
    check_orientation(&what, orientation)?;
    transact(env, |env| {
        let entry = env
            .semantic_map_locations
            .as_mut()
            .and_then(|m| m.get_mut(name))
            .ok_or_else(|| format!("'{name}' is not a location"))?;
        let loc = entry.valid_mut().ok_or_else(|| {
            format!("location '{name}' is not an object in the file; fix it in the JSON")
        })?;
        loc.position = Some(position);
        loc.orientation = Some(orientation);
        loc.extra.shift_remove("position");
        loc.extra.shift_remove("orientation");
        Ok(())
    })
}

fn robot_location(env: &Environment) -> Option<&str> {
    env.sim()?.robot_start()?.location.as_deref()
}

fn robot_mut(env: &mut Environment) -> Option<&mut RobotStart> {
    sim_mut(env)?.robot.as_mut()?.valid_mut()
}

/// Sets where the robot starts (`simulation.robot.location`), or clears it with `None` (the robot then
/// starts at its `position`). Creates `simulation.robot` when the extension has none; refuses when the file
/// has no understood simulation extension or `location` is not a location.
pub fn set_robot_location(env: &mut Environment, location: Option<&str>) -> Result<(), String> {
    if let Some(l) = location {
        if !env.is_location(l) {
            return Err(format!("'{l}' is not a location"));
        }
    }
    transact(env, |env| {
        let sim = sim_mut(env).ok_or_else(|| {
            "the scene has no simulation extension to start the robot in".to_string()
        })?;
        if location.is_none() && sim.robot.is_none() {
            return Ok(());
        }
        let robot = sim
            .robot
            .get_or_insert_with(|| Entry::Valid(RobotStart::default()))
            .valid_mut()
            .ok_or_else(|| {
                "simulation.robot is not an object in the file; fix it in the JSON".to_string()
            })?;
        robot.location = location.map(str::to_string);
        robot.extra.shift_remove("location");
        Ok(())
    })
}

// ---------------------------------------------------------------------------------------------------
// Assets

/// Adds asset `name` at the end of `assets_metadata` (an empty metadata object, or a name in the list
/// form; the section is created as an object when the file has none).
pub fn add_asset(env: &mut Environment, name: &str) -> Result<(), String> {
    check_name("asset", name)?;
    if let Some(why) = thing_name_taken(env, name) {
        return Err(why);
    }
    stale_asset_entries(env, name)?;
    transact(env, |env| {
        catalog_add(
            env.assets_metadata.get_or_insert_with(Catalog::default),
            name,
        );
        Ok(())
    })
}

/// Refuses a new asset name that sections keyed by asset already hold (stale entries that would merge).
fn stale_asset_entries(env: &Environment, name: &str) -> Result<(), String> {
    if env
        .asset_object_relations
        .as_ref()
        .is_some_and(|m| m.contains_key(name))
    {
        return Err(format!(
            "asset_object_relations already has an entry '{name}'; remove it in the JSON first"
        ));
    }
    if env
        .sim()
        .and_then(|s| s.assets.as_ref())
        .is_some_and(|m| m.contains_key(name))
    {
        return Err(format!(
            "simulation.assets already has an entry '{name}'; remove it in the JSON first"
        ));
    }
    Ok(())
}

/// Removes asset `name` from `assets_metadata`, `asset_object_relations` (its own list, and entries of
/// other lists naming it), every list of `location_asset_relations` and `simulation.assets`.
///
/// Refuses while simulation instances start on or in it (the message names them): move them first.
pub fn remove_asset(env: &mut Environment, name: &str) -> Result<(), String> {
    if !env.is_asset(name) {
        return Err(format!("'{name}' is not an asset"));
    }
    let on_it = instances_where(env, name, |i| i.asset.as_deref());
    if !on_it.is_empty() {
        return Err(format!(
            "cannot remove asset '{name}': the instance{} {} start{} on it; move {} to another asset first",
            if on_it.len() == 1 { "" } else { "s" },
            join_quoted(&on_it),
            if on_it.len() == 1 { "s" } else { "" },
            if on_it.len() == 1 { "it" } else { "them" },
        ));
    }
    transact(env, |env| {
        if let Some(c) = env.assets_metadata.as_mut() {
            catalog_remove(c, name);
        }
        if let Some(m) = env.asset_object_relations.as_mut() {
            m.remove(name);
        }
        remove_from_relations(env, name);
        if let Some(m) = env.location_asset_relations.as_mut() {
            for (_, e) in m.iter_mut() {
                if let Some(l) = e.valid_mut() {
                    l.retain(|a| a.valid().is_none_or(|a| a != name));
                }
            }
        }
        if let Some(m) = sim_mut(env).and_then(|s| s.assets.as_mut()) {
            m.remove(name);
        }
        Ok(())
    })
}

/// Renames asset `old` to `new` everywhere: `assets_metadata`, the key and the entries of
/// `asset_object_relations` (states kept), the lists of `location_asset_relations`, the key of
/// `simulation.assets` and every instance's `asset`. Every renamed entry keeps its place.
pub fn rename_asset(env: &mut Environment, old: &str, new: &str) -> Result<(), String> {
    if !env.is_asset(old) {
        return Err(format!("'{old}' is not an asset"));
    }
    if old == new {
        return Ok(());
    }
    check_name("asset", new)?;
    if let Some(why) = thing_name_taken(env, new) {
        return Err(why);
    }
    stale_asset_entries(env, new)?;
    transact(env, |env| {
        if let Some(c) = env.assets_metadata.as_mut() {
            catalog_rename(c, old, new);
        }
        if let Some(m) = env.asset_object_relations.as_mut() {
            rename_key(m, old, new);
        }
        rename_in_relations(env, old, new);
        if let Some(m) = env.location_asset_relations.as_mut() {
            for (_, e) in m.iter_mut() {
                for a in e.valid_mut().into_iter().flatten() {
                    if let Entry::Valid(a) = a {
                        if a == old {
                            *a = new.to_string();
                        }
                    }
                }
            }
        }
        if let Some(m) = sim_mut(env).and_then(|s| s.assets.as_mut()) {
            rename_key(m, old, new);
        }
        for (_, i) in instances_mut(env) {
            if i.asset.as_deref() == Some(old) {
                i.asset = Some(new.to_string());
            }
        }
        Ok(())
    })
}

// ---------------------------------------------------------------------------------------------------
// Object types

/// Adds object type `name` at the end of `objects_metadata` (an empty metadata object, or a name in the
/// list form; the section is created when the file has none).
pub fn add_object_type(env: &mut Environment, name: &str) -> Result<(), String> {
    check_name("object type", name)?;
    if let Some(why) = thing_name_taken(env, name) {
        return Err(why);
    }
    transact(env, |env| {
        catalog_add(
            env.objects_metadata.get_or_insert_with(Catalog::default),
            name,
        );
        Ok(())
    })
}

pub(super) fn is_object_type(env: &Environment, name: &str) -> bool {
    env.objects_metadata
        .as_ref()
        .is_some_and(|c| c.contains(name))
}

/// Removes object type `name` from `objects_metadata` and every `asset_object_relations` entry naming it.
///
/// Refuses while simulation instances have this type (the message names them).
pub fn remove_object_type(env: &mut Environment, name: &str) -> Result<(), String> {
    if !is_object_type(env, name) {
        return Err(format!("'{name}' is not an object type"));
    }
    let of_type = instances_where(env, name, |i| i.type_name.as_deref());
    if !of_type.is_empty() {
        return Err(format!(
            "cannot remove object type '{name}': the instance{} {} {} of this type; change {} type first",
            if of_type.len() == 1 { "" } else { "s" },
            join_quoted(&of_type),
            if of_type.len() == 1 { "is" } else { "are" },
            if of_type.len() == 1 { "its" } else { "their" },
        ));
    }
    transact(env, |env| {
        if let Some(c) = env.objects_metadata.as_mut() {
            catalog_remove(c, name);
        }
        remove_from_relations(env, name);
        Ok(())
    })
}

/// Renames object type `old` to `new` everywhere: the key of `objects_metadata`, every relation entry
/// naming it (`"(on_something)cup"` becomes `"(on_something)mug"`) and every instance's `type`.
pub fn rename_object_type(env: &mut Environment, old: &str, new: &str) -> Result<(), String> {
    if !is_object_type(env, old) {
        return Err(format!("'{old}' is not an object type"));
    }
    if old == new {
        return Ok(());
    }
    check_name("object type", new)?;
    if let Some(why) = thing_name_taken(env, new) {
        return Err(why);
    }
    transact(env, |env| {
        if let Some(c) = env.objects_metadata.as_mut() {
            catalog_rename(c, old, new);
        }
        rename_in_relations(env, old, new);
        for (_, i) in instances_mut(env) {
            if i.type_name.as_deref() == Some(old) {
                i.type_name = Some(new.to_string());
            }
        }
        Ok(())
    })
}

// ---------------------------------------------------------------------------------------------------
// Relations

/// Lists `asset` at location `loc` in `location_asset_relations` (appended; the section and the location's
/// list are created when missing). Refuses unknown names and an asset already listed there.
pub fn relate_asset_to_location(
    env: &mut Environment,
    loc: &str,
    asset: &str,
) -> Result<(), String> {
    if !env.is_location(loc) {
        return Err(format!("'{loc}' is not a location"));
    }
    if !env.is_asset(asset) {
        return Err(format!("'{asset}' is not an asset"));
    }
    if env.assets_at(loc).contains(&asset) {
        return Err(format!("'{asset}' is already at '{loc}'"));
    }
    transact(env, |env| {
        let list = env
            .location_asset_relations
            .get_or_insert_with(NamedMap::new);
        if !list.contains_key(loc) {
            list.insert(loc, Entry::Valid(Vec::new()));
        }
        list.get_mut(loc)
            .and_then(Entry::valid_mut)
            .ok_or_else(|| {
                format!(
                    "location_asset_relations.{loc} is not a list in the file; fix it in the JSON"
                )
            })?
            .push(Entry::Valid(asset.to_string()));
        Ok(())
    })
}

/// Removes `asset` from the list of location `loc` in `location_asset_relations` (the list stays, maybe
/// empty). Refuses when it is not listed there.
pub fn unrelate_asset_from_location(
    env: &mut Environment,
    loc: &str,
    asset: &str,
) -> Result<(), String> {
    if !env.assets_at(loc).contains(&asset) {
        return Err(format!("'{asset}' is not listed at '{loc}'"));
    }
    transact(env, |env| {
        if let Some(l) = env
            .location_asset_relations
            .as_mut()
            .and_then(|m| m.get_mut(loc))
            .and_then(Entry::valid_mut)
        {
            l.retain(|a| a.valid().is_none_or(|a| a != asset));
        }
        Ok(())
    })
}

/// Lists `object` (an object type, an instance, or an asset, such as `"(closed)oven"` under `oven`) under
/// `asset` in `asset_object_relations`, with an optional state: `(on_something)cup`. Appended; the section
/// and the asset's list are created when missing. Refuses unknown names, a state outside the paper's list
/// and an object the asset already lists (with any state).
pub fn relate_object_to_asset(
    env: &mut Environment,
    asset: &str,
    object: &str,
    state: Option<ObjectState>,
) -> Result<(), String> {
    if !env.is_asset(asset) {
        return Err(format!("'{asset}' is not an asset"));
    }
    if !(env.is_object(object) || env.is_asset(object)) {
        return Err(format!(
            "'{object}' is not an object type, instance or asset of the scene"
        ));
    }
    if let Some(s @ ObjectState::Other(_)) = &state {
        return Err(format!(
            "unknown state '{s}'; the paper's states are on_something, inside_something, inside_hand, closed, open"
        ));
    }
    if let Some(r) = env.relations_of(asset).iter().find(|r| r.object == object) {
        return Err(format!("'{asset}' already lists '{object}' (as \"{r}\")"));
    }
    transact(env, |env| {
        let m = env.asset_object_relations.get_or_insert_with(NamedMap::new);
        if !m.contains_key(asset) {
            m.insert(asset, Entry::Valid(Vec::new()));
        }
        let relation = Relation {
            state,
            state_arg: None,
            object: object.to_string(),
        };
        m.get_mut(asset)
            .and_then(Entry::valid_mut)
            .ok_or_else(|| {
                format!(
                    "asset_object_relations.{asset} is not a list in the file; fix it in the JSON"
                )
            })?
            .push(Entry::Valid(relation));
        Ok(())
    })
}

/// Removes every entry naming `object` (whatever its state) from the list of `asset` in
/// `asset_object_relations` (the list stays, maybe empty). Refuses when it is not listed there.
pub fn unrelate_object_from_asset(
    env: &mut Environment,
    asset: &str,
    object: &str,
) -> Result<(), String> {
    if !env.relations_of(asset).iter().any(|r| r.object == object) {
        return Err(format!("'{asset}' does not list '{object}'"));
    }
    transact(env, |env| {
        if let Some(l) = env
            .asset_object_relations
            .as_mut()
            .and_then(|m| m.get_mut(asset))
            .and_then(Entry::valid_mut)
        {
            l.retain(|r| r.valid().is_none_or(|r| r.object != object));
        }
        Ok(())
    })
}

// ---------------------------------------------------------------------------------------------------
// Instances

fn with_instance(
    env: &mut Environment,
    name: &str,
    f: impl FnOnce(&mut Instance) -> Result<(), String>,
) -> Result<(), String> {
    transact(env, |env| {
        let entry = sim_mut(env)
            .and_then(|s| s.instances.as_mut())
            .and_then(|m| m.get_mut(name))
            .ok_or_else(|| format!("'{name}' is not an instance of the simulation"))?;
        let inst = entry.valid_mut().ok_or_else(|| {
            format!("instance '{name}' is not an object in the file; fix it in the JSON")
        })?;
        f(inst)
    })
}

/// Moves instance `name` to `position` (the centre of its base, metres, map frame).
pub fn set_instance_pose(
    env: &mut Environment,
    name: &str,
    position: [f64; 3],
) -> Result<(), String> {
    check_position(&format!("instance '{name}'"), position)?;
    with_instance(env, name, |i| {
        i.body.position = Some(position);
        i.body.extra.shift_remove("position");
        Ok(())
    })
}

/// Sets hidden property `key` of instance `name` to `value` (in place when present, last otherwise;
/// `hidden` is created when the instance has none). Refuses an empty key and a `null` value (use
/// [`remove_instance_hidden`]).
pub fn set_instance_hidden(
    env: &mut Environment,
    name: &str,
    key: &str,
    value: Value,
) -> Result<(), String> {
    if key.trim().is_empty() {
        return Err("a hidden property needs a name".into());
    }
    if key.trim() != key {
        return Err(format!(
            "the hidden property name '{key}' has spaces at its ends"
        ));
    }
    if value.is_null() {
        return Err(format!(
            "hidden property '{key}' cannot be null; remove it instead"
        ));
    }
    with_instance(env, name, |i| {
        i.hidden
            .get_or_insert_with(Default::default)
            .insert(key.to_string(), value);
        i.body.extra.shift_remove("hidden");
        Ok(())
    })
}

/// Removes hidden property `key` of instance `name`. Refuses when the instance has no such property.
pub fn remove_instance_hidden(env: &mut Environment, name: &str, key: &str) -> Result<(), String> {
    with_instance(env, name, |i| {
        i.hidden
            .as_mut()
            .and_then(|h| h.shift_remove(key))
            .map(|_| ())
            .ok_or_else(|| format!("instance '{name}' has no hidden property '{key}'"))
    })
}

/// Sets the `type` of instance `name`; `type_name` must be an object type of `objects_metadata`.
pub fn set_instance_type(env: &mut Environment, name: &str, type_name: &str) -> Result<(), String> {
    if !is_object_type(env, type_name) {
        return Err(format!("'{type_name}' is not an object type"));
    }
    with_instance(env, name, |i| {
        i.type_name = Some(type_name.to_string());
        i.body.extra.shift_remove("type");
        Ok(())
    })
}

/// Sets the `asset` instance `name` starts on or in; `asset` must be an asset. The position is not
/// changed (set it with [`set_instance_pose`]).
pub fn set_instance_asset(env: &mut Environment, name: &str, asset: &str) -> Result<(), String> {
    if !env.is_asset(asset) {
        return Err(format!("'{asset}' is not an asset"));
    }
    with_instance(env, name, |i| {
        i.asset = Some(asset.to_string());
        i.body.extra.shift_remove("asset");
        Ok(())
    })
}

// ---------------------------------------------------------------------------------------------------
// Poses

/// The yaw (rotation about z, radians) of a unit quaternion `[x, y, z, w]`.
pub fn yaw_of(q: [f64; 4]) -> f64 {
    let [x, y, z, w] = json::normalize(q);
    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
}

/// The unit quaternion `[x, y, z, w]` of a rotation by `yaw` radians about z.
pub fn quat_of_yaw(yaw: f64) -> [f64; 4] {
    let h = yaw / 2.0;
    [0.0, 0.0, h.sin(), h.cos()]
}

/// The value a hidden property gets from what was typed for it: `true` and `false` are booleans, a finite
/// number is a number (`0.2`), anything else is text as typed.
pub fn hidden_value_from_text(text: &str) -> Value {
    match text.trim() {
        "true" => Value::Bool(true),
        "false" => Value::Bool(false),
        t => match t.parse::<f64>() {
            Ok(x) if x.is_finite() && !t.is_empty() => json::number_value(x),
            _ => Value::String(text.to_string()),
        },
    }
}

/// How a hidden property's value is shown for editing: text as is, anything else as JSON.
pub fn hidden_value_text(value: &Value) -> String {
    match value {
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

// ---------------------------------------------------------------------------------------------------
// The derived world

/// Writes the derived default world ([`crate::scene::derive_simulation`]) into the environment as an
/// explicit `simulation` block, to edit from there (poses, hidden properties such as liquid in a cup).
/// The simulator runs the same world before and after. Refuses when the file already has a block.
pub fn write_derived_simulation(env: &mut Environment) -> Result<(), String> {
    if env.simulation.is_some() {
        return Err(
            "the environment already has a simulation block; the derived world is only used without one"
                .into(),
        );
    }
    transact(env, |env| {
        let sim = super::derive::derive_simulation(env);
        env.simulation = Some(Entry::Valid(sim));
        env.simulation_nested = false;
        Ok(())
    })
}
