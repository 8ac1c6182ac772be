//! The environment a completed move gives: built with the edit functions of [`crate::scene`] on a copy,
//! so a refused move changes nothing. One move is one [`crate::appcore::Command::SetEnvironment`].

use super::SceneItem;
use crate::scene::{self, Entry, Environment, ObjectState};

/// Where a moved object was let go: over an asset (it now rests on or in it) or elsewhere.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DropTarget {
    /// Over no asset: the floor (the relations are left as they are; the paper's relations have no floor).
    Floor,
    /// Over this asset; `container` when it is an open container (the object goes inside).
    Asset {
        /// The asset's name.
        name: String,
        /// Whether it is an open container.
        container: bool,
    },
}

/// A finished move: the item, its new position and yaw (radians), and where an object was dropped.
#[derive(Debug, Clone, PartialEq)]
pub struct Move {
    /// What moved.
    pub item: SceneItem,
    /// The new position (centre of the base, metres).
    pub position: [f64; 3],
    /// The new yaw in radians, or `None` to keep the orientation as written.
    pub yaw: Option<f64>,
    /// For objects: what is under it now (`None`: relations untouched).
    pub drop: Option<DropTarget>,
}

fn check_finite(what: &str, p: [f64; 3], yaw: Option<f64>) -> Result<(), String> {
    if p.iter().any(|v| !v.is_finite()) || yaw.is_some_and(|y| !y.is_finite()) {
        return Err(format!("{what}: the new pose is not a finite number"));
    }
    Ok(())
}

/// Makes the simulation block explicit when the file has none (the derived world is written first), so
/// poses can be edited; returns whether it did.
fn ensure_sim(env: &mut Environment) -> Result<bool, String> {
    if env.derives_world() {
        scene::write_derived_simulation(env)?;
        return Ok(true);
    }
    if env.sim().is_none() {
        return Err("the simulation block is not an object; fix it in the JSON".into());
    }
    Ok(false)
}

fn sim_mut(env: &mut Environment) -> Option<&mut scene::Simulation> {
    env.simulation.as_mut().and_then(Entry::valid_mut)
}

fn set_orientation(body: &mut scene::Body, yaw: f64) {
    body.orientation = Some(scene::quat_of_yaw(yaw));
    body.extra.shift_remove("orientation");
}

/// Sets the pose of asset `name`'s body in `simulation.assets` (position, and the yaw when given).
pub fn set_asset_pose(
    env: &mut Environment,
    name: &str,
    position: [f64; 3],
    yaw: Option<f64>,
) -> Result<(), String> {
    check_finite(&format!("asset '{name}'"), position, yaw)?;
    let body = sim_mut(env)
        .and_then(|s| s.assets.as_mut())
        .and_then(|m| m.get_mut(name))
        .and_then(Entry::valid_mut)
        .ok_or_else(|| format!("asset '{name}' has no body in simulation.assets"))?;
    body.position = Some(position);
    body.extra.shift_remove("position");
    if let Some(y) = yaw {
        set_orientation(body, y);
    }
    Ok(())
}

fn set_instance_yaw(env: &mut Environment, name: &str, yaw: f64) -> Result<(), String> {
    let inst = sim_mut(env)
        .and_then(|s| s.instances.as_mut())
        .and_then(|m| m.get_mut(name))
        .and_then(Entry::valid_mut)
        .ok_or_else(|| format!("'{name}' is not an instance of the simulation"))?;
    set_orientation(&mut inst.body, yaw);
    Ok(())
}

fn set_instance_state(env: &mut Environment, name: &str, state: ObjectState) {
    if let Some(inst) = sim_mut(env)
        .and_then(|s| s.instances.as_mut())
        .and_then(|m| m.get_mut(name))
        .and_then(Entry::valid_mut)
    {
        // `on_something` is the default: an instance without a state keeps none.
        if !(inst.state.is_none() && state == ObjectState::OnSomething) {
            inst.state = Some(state);
        }
        inst.body.extra.shift_remove("state");
    }
}

/// Moves object `name` to `to` in `asset_object_relations` (from its start asset `from`): the entry
/// names the instance when the scene lists it by name, else its type; the type's entry stays at `from`
/// while another instance of the type starts there. The `(on_something)` / `(inside_something)` prefix
/// is written when the old entry had one (or, without an old entry, when the scene uses prefixes).
fn move_relation(
    env: &mut Environment,
    name: &str,
    from: Option<&str>,
    to: &str,
    container: bool,
) -> Result<Vec<String>, String> {
    let mut notes = Vec::new();
    let ty = env.instance_type(name).map(str::to_string);
    let by_name = env
        .asset_names()
        .iter()
        .any(|a| env.relations_of(a).iter().any(|r| r.object == name));
    let key = if by_name {
        name.to_string()
    } else {
        match &ty {
            Some(t) => t.clone(),
            None => name.to_string(),
        }
    };
    let old = from.and_then(|f| {
        env.relations_of(f)
            .iter()
            .find(|r| r.object == key)
            .map(|r| r.state.is_some())
    });
    let prefixed = old.unwrap_or_else(|| scene::scene_uses_prefixes(env));
    if let (Some(f), Some(_)) = (from, old) {
        let others = env.effective_sim().is_some_and(|s| {
            s.instances.iter().any(|m| {
                m.iter().any(|(n, e)| {
                    n != name
                        && e.valid().is_some_and(|i| {
                            i.asset.as_deref() == Some(f) && i.type_name.as_deref() == Some(&key)
                        })
                })
            })
        });
        if by_name || !others {
            scene::unrelate_object_from_asset(env, f, &key)?;
            notes.push(format!("'{key}' no longer listed on {f}"));
        }
    }
    if !env.relations_of(to).iter().any(|r| r.object == key) {
        let state = prefixed.then_some({
            if container {
                ObjectState::InsideSomething
            } else {
                ObjectState::OnSomething
            }
        });
        let shown = scene::Relation {
            state: state.clone(),
            state_arg: None,
            object: key.clone(),
        };
        scene::relate_object_to_asset(env, to, &key, state)?;
        notes.push(format!("{to} now lists \"{shown}\""));
    }
    Ok(notes)
}

/// The environment after `m`, and what changed (for the status line). Moving an asset carries the
/// objects that start on or in it along. Refuses (with the reason) what the edit functions refuse.
pub fn apply_move(env: &Environment, m: &Move) -> Result<(Environment, String), String> {
    let mut e = env.clone();
    let mut notes = Vec::new();
    match &m.item {
        SceneItem::Location(n) => {
            check_finite(&format!("location '{n}'"), m.position, m.yaw)?;
            let q = match m.yaw {
                Some(y) => scene::quat_of_yaw(y),
                None => e
                    .location(n)
                    .and_then(|l| l.orientation)
                    .unwrap_or([0.0, 0.0, 0.0, 1.0]),
            };
            scene::set_location_pose(&mut e, n, m.position, q)?;
            notes.push(format!("Moved location '{n}'"));
        }
        SceneItem::Asset(n) => {
            let (old_p, old_yaw, _) = super::model::env_pose(env, &m.item)
                .ok_or_else(|| format!("asset '{n}' has no pose to move"))?;
            if ensure_sim(&mut e)? {
                notes.push("wrote the derived world as a simulation block".into());
            }
            set_asset_pose(&mut e, n, m.position, m.yaw)?;
            notes.insert(0, format!("Moved asset '{n}'"));
            // The objects starting on or in it come along.
            let old = super::model::yaw_pose(old_p, old_yaw);
            let new = super::model::yaw_pose(m.position, m.yaw.unwrap_or(old_yaw));
            let delta = new * old.inverse();
            let riders: Vec<(String, [f64; 3], f64)> = e
                .sim()
                .and_then(|s| s.instances.as_ref())
                .map(|map| {
                    map.iter()
                        .filter_map(|(k, en)| {
                            let i = en.valid()?;
                            if i.asset.as_deref() != Some(n.as_str())
                                || i.state == Some(ObjectState::InsideHand)
                            {
                                return None;
                            }
                            let p = i.body.position?;
                            let q = i.body.orientation.unwrap_or([0.0, 0.0, 0.0, 1.0]);
                            Some((k.to_string(), p, scene::yaw_of(q)))
                        })
                        .collect()
                })
                .unwrap_or_default();
            let turned = m.yaw.is_some_and(|y| (y - old_yaw).abs() > 1e-12);
            for (k, p, yaw) in &riders {
                let q = delta * nalgebra::Point3::new(p[0], p[1], p[2]);
                scene::set_instance_pose(&mut e, k, [q.x, q.y, q.z])?;
                if turned {
                    set_instance_yaw(&mut e, k, yaw + (m.yaw.unwrap_or(old_yaw) - old_yaw))?;
                }
            }
            if !riders.is_empty() {
                let names: Vec<&str> = riders.iter().map(|r| r.0.as_str()).collect();
                notes.push(format!("with {} on it", names.join(", ")));
            }
        }
        SceneItem::Instance(n) => {
            check_finite(&format!("instance '{n}'"), m.position, m.yaw)?;
            if ensure_sim(&mut e)? {
                notes.push("wrote the derived world as a simulation block".into());
            }
            scene::set_instance_pose(&mut e, n, m.position)?;
            if let Some(y) = m.yaw {
                set_instance_yaw(&mut e, n, y)?;
            }
            notes.insert(0, format!("Moved instance '{n}'"));
            if let Some(DropTarget::Asset { name, container }) = &m.drop {
                let from = e
                    .sim()
                    .and_then(|s| s.instance(n))
                    .and_then(|i| i.asset.clone());
                if from.as_deref() != Some(name.as_str()) {
                    scene::set_instance_asset(&mut e, n, name)?;
                    set_instance_state(
                        &mut e,
                        n,
                        if *container {
                            ObjectState::InsideSomething
                        } else {
                            ObjectState::OnSomething
                        },
                    );
                    notes.push(format!(
                        "it now starts {} {name}",
                        if *container { "in" } else { "on" }
                    ));
                    notes.extend(move_relation(&mut e, n, from.as_deref(), name, *container)?);
                }
            }
        }
    }
    Ok((e, notes.join("; ")))
}

/// Lists `asset` at `location` only (removing it from the locations that list it now): the answer to
/// "Also relate <asset> to <location>?".
pub fn relate_to_location(
    env: &Environment,
    asset: &str,
    location: &str,
) -> Result<(Environment, String), String> {
    let mut e = env.clone();
    let old: Vec<String> = e
        .locations_of_asset(asset)
        .iter()
        .map(|s| s.to_string())
        .collect();
    for l in &old {
        if l != location {
            scene::unrelate_asset_from_location(&mut e, l, asset)?;
        }
    }
    if !old.iter().any(|l| l == location) {
        scene::relate_asset_to_location(&mut e, location, asset)?;
    }
    let from = if old.is_empty() {
        String::new()
    } else {
        format!(" (was {})", old.join(", "))
    };
    Ok((
        e,
        format!("Asset '{asset}' is now at location '{location}'{from}"),
    ))
}

/// The location nearest to `p` in the floor plane, if any has a position.
pub fn nearest_location(env: &Environment, p: [f64; 3]) -> Option<String> {
    env.location_names()
        .into_iter()
        .filter_map(|n| {
            let q = env.location(n)?.position?;
            let d = (q[0] - p[0]).hypot(q[1] - p[1]);
            d.is_finite().then(|| (n.to_string(), d))
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|x| x.0)
}

/// The environment with `item` duplicated (an instance onto a free spot of its asset, an asset beside
/// itself, a location to its side), what changed, and the copy (to select it).
pub fn duplicate_item(
    env: &Environment,
    item: &SceneItem,
) -> Result<(Environment, String, SceneItem), String> {
    let mut e = env.clone();
    let (kind, wrap): (scene::DuplicateKind, fn(String) -> SceneItem) = match item {
        SceneItem::Instance(_) => (scene::DuplicateKind::Instance, SceneItem::Instance),
        SceneItem::Asset(_) => (scene::DuplicateKind::Asset, SceneItem::Asset),
        SceneItem::Location(_) => (scene::DuplicateKind::Location, SceneItem::Location),
    };
    let new = scene::duplicate(&mut e, kind, item.name())?;
    let change = format!("Duplicated {} '{}' as '{new}'", item.kind(), item.name());
    Ok((e, change, wrap(new)))
}

/// The environment without `item`, with the reference checks of the edit functions: an asset with
/// instances on it, a location, an instance the robot starts holding are refused with the reason.
pub fn delete_item(env: &Environment, item: &SceneItem) -> Result<(Environment, String), String> {
    let mut e = env.clone();
    match item {
        SceneItem::Instance(n) => scene::remove_instance(&mut e, n)?,
        SceneItem::Asset(n) => scene::remove_asset(&mut e, n)?,
        SceneItem::Location(n) => scene::remove_location(&mut e, n)?,
    }
    Ok((e, format!("Removed {} '{}'", item.kind(), item.name())))
}

/// The environment with `item` renamed to `new` everywhere it is referred to, what changed, and the
/// renamed item (to keep it selected).
pub fn rename_item(
    env: &Environment,
    item: &SceneItem,
    new: &str,
) -> Result<(Environment, String, SceneItem), String> {
    let mut e = env.clone();
    let new = new.trim();
    let renamed = match item {
        SceneItem::Instance(n) => {
            scene::rename_instance(&mut e, n, new)?;
            SceneItem::Instance(new.to_string())
        }
        SceneItem::Asset(n) => {
            scene::rename_asset(&mut e, n, new)?;
            SceneItem::Asset(new.to_string())
        }
        SceneItem::Location(n) => {
            scene::rename_location(&mut e, n, new)?;
            SceneItem::Location(new.to_string())
        }
    };
    let change = format!("Renamed {} '{}' to '{new}'", item.kind(), item.name());
    Ok((e, change, renamed))
}
