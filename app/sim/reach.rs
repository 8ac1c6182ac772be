//! The arm's reach, checked as an author edits a scene: for every object instance, whether the robot
//! standing at the location of the asset it starts on (the location's pose, as NAVIGATION puts the base)
//! can grasp it as PickUp's steps would, stepping closer as a run does
//! ([`crate::sim::ActionRun::grasp_reach`], the same inverse kinematics). An object it cannot reach is a
//! warning with the reason, at the instance's JSON path: the scene is valid, but a PickUp of it fails.
//!
//! [`ReachChecker`] does the work a few objects at a time and remembers answers by what they depend on,
//! so the app checks as the author edits without blocking a frame; [`reach_findings`] checks a whole
//! scene at once (`bt-builder check`).

use super::perception::GroundTruth;
use super::run::Setup;
use super::steps::{ActionRun, Context};
use super::world::World;
use crate::scene::{Environment, SceneFinding, Severity, ENVIRONMENT_KEY};
use std::collections::hash_map::DefaultHasher;
use std::collections::HashMap;
use std::hash::{Hash, Hasher};

/// One object to check: its instance name, JSON path and what its answer depends on.
#[derive(Debug, Clone)]
struct Item {
    name: String,
    path: String,
    key: u64,
}

/// The reach findings of a whole scene, computed at once (see the module docs).
pub fn reach_findings(setup: &Setup) -> Vec<SceneFinding> {
    let mut c = ReachChecker::default();
    c.start(setup);
    while !c.done() {
        c.work(setup, usize::MAX);
    }
    c.findings()
}

/// Checks the reach of a scene's objects incrementally, remembering answers across edits.
#[derive(Default)]
pub struct ReachChecker {
    world: Option<World>,
    items: Vec<Item>,
    next: usize,
    /// Answers by dependency key: `None` reachable, `Some(finding)` not.
    known: HashMap<u64, Option<SceneFinding>>,
    /// Why the check could not run at all (the world does not build).
    error: Option<String>,
}

impl ReachChecker {
    /// Starts checking `setup`'s scene (the previous scene's answers are kept where they still apply).
    pub fn start(&mut self, setup: &Setup) {
        self.items = items(&setup.env);
        self.next = 0;
        self.error = None;
        self.world = match World::build(&setup.env, setup.robot.clone(), &setup.skills) {
            Ok(w) => Some(w),
            Err(e) => {
                self.error = Some(e.0);
                self.items.clear();
                None
            }
        };
        // Forget answers no current object can use, so the memory stays the size of the scene.
        let live: std::collections::HashSet<u64> = self.items.iter().map(|i| i.key).collect();
        self.known.retain(|k, _| live.contains(k));
    }

    /// Checks up to `budget` objects not answered before (answers already known cost nothing).
    pub fn work(&mut self, setup: &Setup, budget: usize) {
        let mut fresh = 0;
        while self.next < self.items.len() {
            let item = &self.items[self.next];
            if !self.known.contains_key(&item.key) {
                if fresh >= budget {
                    return;
                }
                fresh += 1;
                let found = match self.world.as_mut() {
                    Some(w) => check_one(setup, w, item),
                    None => None,
                };
                self.known.insert(item.key, found);
            }
            self.next += 1;
        }
    }

    /// Whether every object of the current scene has its answer.
    pub fn done(&self) -> bool {
        self.next >= self.items.len()
    }

    /// Objects checked so far and in all, for a progress line.
    pub fn progress(&self) -> (usize, usize) {
        (self.next, self.items.len())
    }

    /// Why the check could not run, if it could not.
    pub fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }

    /// The findings of the objects checked so far, in file order.
    pub fn findings(&self) -> Vec<SceneFinding> {
        self.items[..self.next]
            .iter()
            .filter_map(|i| self.known.get(&i.key).cloned().flatten())
            .collect()
    }

    /// The instances found out of reach so far, with the reason.
    pub fn unreachable(&self) -> Vec<(String, String)> {
        self.items[..self.next]
            .iter()
            .filter_map(|i| {
                let f = self.known.get(&i.key)?.as_ref()?;
                Some((i.name.clone(), f.message.clone()))
            })
            .collect()
    }
}

fn hash_of(parts: &[String]) -> u64 {
    let mut h = DefaultHasher::new();
    parts.hash(&mut h);
    h.finish()
}

/// The objects of `env` to check, each keyed by what its answer depends on: the instance, the assets'
/// bodies (the base must stand clear of them), the locations, which assets stand where, and the object
/// metadata (situations such as `hand_laterality`).
fn items(env: &Environment) -> Vec<Item> {
    let Some(sim) = env.effective_sim() else {
        return Vec::new();
    };
    let value = env.to_value();
    let section = |k: &str| {
        value
            .get(ENVIRONMENT_KEY)
            .unwrap_or(&value)
            .get(k)
            .map(|v| v.to_string())
            .unwrap_or_default()
    };
    let assets = sim
        .to_value()
        .get("assets")
        .map(|v| v.to_string())
        .unwrap_or_default();
    let common = [
        assets,
        section("semantic_map_locations"),
        section("location_asset_relations"),
        section("objects_metadata"),
        section("assets_metadata"),
    ];
    let sim_path = env.simulation_path();
    let sim_value = sim.to_value();
    sim.instances
        .iter()
        .flat_map(|m| m.iter())
        .filter(|(_, e)| e.valid().is_some())
        .map(|(name, _)| {
            let inst = sim_value
                .get("instances")
                .and_then(|m| m.get(name))
                .map(|v| v.to_string())
                .unwrap_or_default();
            let mut parts = vec![name.to_string(), inst];
            parts.extend(common.iter().cloned());
            Item {
                name: name.to_string(),
                path: sim_path.key("instances").key(name).as_str().to_string(),
                key: hash_of(&parts),
            }
        })
        .collect()
}

fn finding(item: &Item, message: String) -> Option<SceneFinding> {
    Some(SceneFinding {
        severity: Severity::Warning,
        path: item.path.clone(),
        message,
    })
}

/// The finding for one object, `None` when the robot reaches it (or it starts in the hand).
fn check_one(setup: &Setup, world: &mut World, item: &Item) -> Option<SceneFinding> {
    let env = &setup.env;
    let inst = env.effective_sim()?.instance(&item.name).cloned()?;
    if inst.state == Some(crate::scene::ObjectState::InsideHand) {
        return None;
    }
    let i = world.object_index(&item.name)?;
    let Some(asset) = inst.asset.as_deref() else {
        return finding(
            item,
            format!(
                "'{}' starts on no asset, so no location leads the robot to it",
                item.name
            ),
        );
    };
    let locs = env.locations_of_asset(asset);
    let Some((loc, l)) = locs
        .iter()
        .find_map(|n| Some((*n, env.location(n)?.clone())).filter(|(_, l)| l.position.is_some()))
    else {
        return finding(
            item,
            if locs.is_empty() {
                format!(
                    "the robot has nowhere to stand to reach '{}': asset '{asset}' is at no location (location_asset_relations)",
                    item.name
                )
            } else {
                format!(
                    "the robot has nowhere to stand to reach '{}': location '{}' has no position",
                    item.name, locs[0]
                )
            },
        );
    };
    let p = l.position.unwrap_or([0.0; 3]);
    let yaw = l.orientation.map(crate::scene::yaw_of).unwrap_or(0.0);
    let mut perception = GroundTruth::default();
    let ctx = Context {
        env,
        skills: &setup.skills,
        perception: &mut perception,
        motion: &setup.motion,
    };
    match ActionRun::grasp_reach(world, &ctx, i, [p[0], p[1], yaw]) {
        Ok(_) => None,
        Err(why) => finding(
            item,
            format!(
                "'{}' is out of the arm's reach from '{loc}' ({why}); a PickUp of it fails there",
                item.name
            ),
        ),
    }
}
