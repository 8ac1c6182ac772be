//! What the world looks like at a frame of the run, in words a person checks a run by: what stands on
//! or in each asset, what the robot holds, liquid levels, stains, dirt and doors. Computed from the
//! frame's snapshot (so scrubbing back shows that moment), for the world-state panel.

use crate::sim::{AssetKind, Snapshot, World};
use nalgebra::Point3;

/// One asset at a frame.
#[derive(Debug, Clone, PartialEq)]
pub struct AssetView {
    /// The asset's name.
    pub name: String,
    /// Objects resting on its top.
    pub on: Vec<String>,
    /// Objects inside it.
    pub inside: Vec<String>,
    /// Litres of liquid in it.
    pub liquid: f64,
    /// Dirt left on it (0 clean .. 1).
    pub dirt: f64,
    /// Open or closed, for assets with a door or lid.
    pub open: Option<bool>,
}

/// One object at a frame.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectView {
    /// The object's name.
    pub name: String,
    /// Where it is: `on table`, `in trash_can`, `held`, or `elsewhere (x, y, z)`.
    pub place: String,
    /// Litres of liquid in it.
    pub liquid: f64,
    /// The liquid's kind, when there is some.
    pub liquid_kind: String,
    /// Whether it is stained (and how strongly, when the scene says).
    pub stain: Option<f64>,
}

/// The world at a frame.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldView {
    /// Simulated seconds.
    pub time: f64,
    /// What the robot holds.
    pub held: Option<String>,
    /// Every asset.
    pub assets: Vec<AssetView>,
    /// Every object.
    pub objects: Vec<ObjectView>,
}

/// Within this of an asset's top face an object's base counts as resting on it (as the simulator's
/// own test, `World::is_on`).
const ON_TOLERANCE: f64 = 0.03;
/// Walls of containers, as the simulator's `World::is_inside` allows.
const WALL: f64 = 0.015;

/// The world of `world`'s run at the moment `snap` was taken.
pub fn world_view(world: &World, snap: &Snapshot) -> WorldView {
    let mut assets: Vec<AssetView> = world
        .assets
        .iter()
        .enumerate()
        .map(|(k, a)| {
            let (liquid, dirt, open) = snap
                .assets
                .get(k)
                .copied()
                .unwrap_or((a.liquid, a.dirt, a.open));
            AssetView {
                name: a.name.clone(),
                on: Vec::new(),
                inside: Vec::new(),
                liquid,
                dirt,
                open: a.openable.then_some(open),
            }
        })
        .collect();
    let mut objects = Vec::new();
    for (i, o) in world.objects.iter().enumerate() {
        let Some((pose, liquid, kind)) = snap.objects.get(i) else {
            continue;
        };
        let base = pose * Point3::origin();
        let center = pose * Point3::new(0.0, 0.0, o.shape.height() / 2.0);
        let mut place = None;
        if snap.held == Some(i) {
            place = Some("held".to_string());
        } else {
            for (k, a) in world.assets.iter().enumerate() {
                let top = a.top_center().z;
                if a.kind == AssetKind::Surface
                    && a.footprint_contains(&base, 0.0)
                    && (base.z - top).abs() < ON_TOLERANCE
                {
                    assets[k].on.push(o.name.clone());
                    place = Some(format!("on {}", a.name));
                    break;
                }
                let floor = a.pose.translation.z;
                if a.kind != AssetKind::Surface
                    && a.footprint_contains(&center, WALL)
                    && center.z > floor
                    && center.z < floor + a.shape.height()
                {
                    assets[k].inside.push(o.name.clone());
                    place = Some(format!("in {}", a.name));
                    break;
                }
            }
        }
        objects.push(ObjectView {
            name: o.name.clone(),
            place: place.unwrap_or_else(|| {
                format!("elsewhere ({:.2}, {:.2}, {:.2})", base.x, base.y, base.z)
            }),
            liquid: *liquid,
            liquid_kind: kind.clone(),
            stain: o.stained.then(|| o.stain_strength.unwrap_or(1.0)),
        });
    }
    WorldView {
        time: snap.time,
        held: snap
            .held
            .and_then(|i| world.objects.get(i))
            .map(|o| o.name.clone()),
        assets,
        objects,
    }
}
