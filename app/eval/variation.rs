//! Variations drawn per trial from its seed: edits of the scene's `simulation` block before the world is
//! built (where objects stand, which one holds liquid, how many there are, the stain), plus render
//! parameters of the camera image a VLM sees (sun direction, camera jitter). Same seed: the same draw.
//!
//! ```toml
//! [variations]
//! object = "cup"                 # the object type the instance variations apply to
//! count = [1, 4]                 # how many instances of it (uniform); new ones copy the last one
//! positions = 0.04               # each instance moves up to this far (m) on the top of its asset
//! liquid = "shuffle"             # "shuffle": permute what the instances hold; "random": each holds
//! liquid_probability = 0.5       #   liquid with this probability ("random" only)
//! stain_strength = [0.2, 1.0]    # empty instances get a stain of this strength (0: no stain)
//! stain_colors = ["#5c3a1e", "#8a6a3a"]
//! light = true                   # sun from a random direction (yaw 0-360 deg, elevation 25-75 deg)
//! camera_jitter = { position = 0.02, degrees = 2.0 }
//! ```

use crate::exec::SplitMix64;
use crate::render::{Camera, Lighting};
use crate::scene::{
    remove_instance_hidden, set_instance_hidden, set_instance_pose, Entry, Environment,
};
use nalgebra::{Point3, Rotation3, Vector3};
use serde::{Deserialize, Serialize};
use serde_json::{json, Map, Value};

/// Camera jitter of the VLM's image.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Jitter {
    /// Largest shift of the eye along each axis, metres.
    #[serde(default)]
    pub position: f64,
    /// Largest turn of the view direction (yaw and pitch each), degrees.
    #[serde(default)]
    pub degrees: f64,
}

/// What to vary; every field is optional (nothing varies by default).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Variations {
    /// The object type the instance variations apply to (default: the type of the first instance).
    pub object: Option<String>,
    /// Inclusive range of the number of instances of `object`.
    pub count: Option<[usize; 2]>,
    /// Largest move of an instance on its asset, metres.
    pub positions: Option<f64>,
    /// `shuffle` or `random`.
    pub liquid: Option<String>,
    /// With `liquid = "random"`: the chance an instance holds liquid.
    pub liquid_probability: Option<f64>,
    /// Inclusive range of the stain strength of empty instances, 0 to 1.
    pub stain_strength: Option<[f64; 2]>,
    /// Stain colours, `#rrggbb`, one drawn per trial.
    pub stain_colors: Option<Vec<String>>,
    /// Whether the sun's direction is drawn.
    pub light: Option<bool>,
    /// Camera jitter of the VLM's image.
    pub camera_jitter: Option<Jitter>,
}

impl Variations {
    /// `self` with every field `over` sets replaced by `over`'s.
    pub fn overlaid(&self, over: &Variations) -> Variations {
        Variations {
            object: over.object.clone().or_else(|| self.object.clone()),
            count: over.count.or(self.count),
            positions: over.positions.or(self.positions),
            liquid: over.liquid.clone().or_else(|| self.liquid.clone()),
            liquid_probability: over.liquid_probability.or(self.liquid_probability),
            stain_strength: over.stain_strength.or(self.stain_strength),
            stain_colors: over
                .stain_colors
                .clone()
                .or_else(|| self.stain_colors.clone()),
            light: over.light.or(self.light),
            camera_jitter: over.camera_jitter.or(self.camera_jitter),
        }
    }

    /// Whether nothing varies.
    pub fn is_empty(&self) -> bool {
        *self
            == Variations {
                object: self.object.clone(),
                ..Variations::default()
            }
    }

    /// Checks ranges and names; the message says which field is wrong.
    pub fn check(&self) -> Result<(), String> {
        if let Some([lo, hi]) = self.count {
            if lo == 0 || hi < lo || hi > 16 {
                return Err("count is [min, max] with 1 <= min <= max <= 16".into());
            }
        }
        if let Some(r) = self.positions {
            if !(0.0..=1.0).contains(&r) {
                return Err("positions is a distance from 0 to 1 m".into());
            }
        }
        match self.liquid.as_deref() {
            None | Some("shuffle") | Some("random") => {}
            Some(other) => return Err(format!("liquid '{other}': use \"shuffle\" or \"random\"")),
        }
        if let Some(p) = self.liquid_probability {
            if !(0.0..=1.0).contains(&p) {
                return Err("liquid_probability is from 0 to 1".into());
            }
        }
        if let Some([lo, hi]) = self.stain_strength {
            if !(0.0..=1.0).contains(&lo) || !(lo..=1.0).contains(&hi) {
                return Err("stain_strength is [min, max] within 0 to 1".into());
            }
        }
        for c in self.stain_colors.iter().flatten() {
            if parse_colour(c).is_none() {
                return Err(format!("stain colour '{c}' is not #rrggbb"));
            }
        }
        if self.stain_colors.as_ref().is_some_and(Vec::is_empty) {
            return Err("stain_colors is empty".into());
        }
        if let Some(j) = self.camera_jitter {
            if !(0.0..=0.5).contains(&j.position) || !(0.0..=30.0).contains(&j.degrees) {
                return Err("camera_jitter is position 0 to 0.5 m, degrees 0 to 30".into());
            }
        }
        Ok(())
    }
}

fn parse_colour(c: &str) -> Option<[f64; 3]> {
    let h = c.strip_prefix('#')?;
    if h.len() != 6 || !h.chars().all(|c| c.is_ascii_hexdigit()) {
        return None;
    }
    let v = |i: usize| {
        u8::from_str_radix(&h[i..i + 2], 16)
            .ok()
            .map(|b| b as f64 / 255.0)
    };
    Some([v(0)?, v(2)?, v(4)?])
}

/// Render parameters drawn for a trial: applied to the camera image a VLM is shown.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RenderVariation {
    /// The sun's direction (towards the scene), when drawn.
    pub sun_direction: Option<[f32; 3]>,
    /// Eye shift, metres.
    pub eye_shift: [f32; 3],
    /// View turn (yaw, pitch), radians.
    pub turn: [f32; 2],
}

impl RenderVariation {
    /// Applies the drawn light and camera jitter to what a visual check renders.
    pub fn apply(&self, lighting: &mut Lighting, camera: &mut Camera) {
        if let Some(d) = self.sun_direction {
            lighting.sun_direction = d;
        }
        if self.eye_shift == [0.0; 3] && self.turn == [0.0; 2] {
            return;
        }
        let shift = Vector3::new(self.eye_shift[0], self.eye_shift[1], self.eye_shift[2]);
        let dir = camera.target - camera.eye;
        let rot = Rotation3::from_axis_angle(&Vector3::z_axis(), self.turn[0]);
        let mut d = rot * dir;
        // Pitch about the horizontal axis perpendicular to the view.
        let side = d.cross(&Vector3::z());
        if let Some(axis) = nalgebra::Unit::try_new(side, 1e-6) {
            d = Rotation3::from_axis_angle(&axis, self.turn[1]) * d;
        }
        camera.eye += shift;
        camera.target = Point3::from(camera.eye.coords + d);
    }
}

/// One trial's draw: the edited environment, what was drawn (for the results), the render parameters.
#[derive(Debug, Clone)]
pub struct Drawn {
    /// The environment with the simulation block edited.
    pub environment: Environment,
    /// What was drawn, as JSON for the trial's record.
    pub summary: Value,
    /// Light and camera parameters for the VLM's image.
    pub render: RenderVariation,
}

fn uniform(rng: &mut SplitMix64, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.next_f64()
}

/// A body's yaw and its top footprint: centre position, yaw, half extents, top height.
struct Top {
    centre: [f64; 3],
    yaw: f64,
    half: [f64; 2],
    top: f64,
}

fn top_of(env: &Environment, asset: &str) -> Option<Top> {
    let body = env.sim()?.asset(asset)?;
    if body.extra.get("kind").and_then(Value::as_str) == Some("container") {
        return None;
    }
    let p = body.position?;
    let s = body.size?;
    Some(Top {
        centre: p,
        yaw: crate::scene::yaw_of(body.orientation.unwrap_or([0.0, 0.0, 0.0, 1.0])),
        half: [s[0] / 2.0, s[1] / 2.0],
        top: p[2] + s[2],
    })
}

impl Top {
    fn to_local(&self, p: [f64; 3]) -> [f64; 2] {
        let (dx, dy) = (p[0] - self.centre[0], p[1] - self.centre[1]);
        let (s, c) = self.yaw.sin_cos();
        [c * dx + s * dy, -s * dx + c * dy]
    }
    fn to_world(&self, l: [f64; 2]) -> [f64; 3] {
        let (s, c) = self.yaw.sin_cos();
        [
            self.centre[0] + c * l[0] - s * l[1],
            self.centre[1] + s * l[0] + c * l[1],
            self.top,
        ]
    }
}

/// Draws a trial's variations from `seed` and applies them to a copy of `env`. Errors say why the draw
/// cannot be applied to this scene (no instance of the object type, no room on the asset).
pub fn draw(env: &Environment, v: &Variations, seed: u64) -> Result<Drawn, String> {
    let mut rng = SplitMix64::new(seed ^ 0x7a71_a710_5eed_0001);
    let mut env = env.clone();
    let mut summary = Map::new();
    let sim_instances = |env: &Environment| -> Vec<(String, String)> {
        env.sim()
            .and_then(|s| s.instances.as_ref())
            .map(|m| {
                m.iter()
                    .filter_map(|(n, e)| {
                        e.valid()
                            .and_then(|i| i.type_name.clone())
                            .map(|t| (n.to_string(), t))
                    })
                    .collect()
            })
            .unwrap_or_default()
    };
    let touches_instances = v.count.is_some()
        || v.positions.is_some()
        || v.liquid.is_some()
        || v.stain_strength.is_some()
        || v.stain_colors.is_some();
    if touches_instances {
        let all = sim_instances(&env);
        let object = match &v.object {
            Some(o) => o.clone(),
            None => all
                .first()
                .map(|(_, t)| t.clone())
                .ok_or("the scene's simulation has no instances to vary")?,
        };
        let mut names: Vec<String> = all
            .iter()
            .filter(|(_, t)| *t == object)
            .map(|(n, _)| n.clone())
            .collect();
        if names.is_empty() {
            return Err(format!("the scene has no instance of '{object}' to vary"));
        }
        // How many.
        if let Some([lo, hi]) = v.count {
            let n = lo + (rng.next_u64() % (hi - lo + 1) as u64) as usize;
            summary.insert("count".into(), json!(n));
            let instances = env
                .simulation
                .as_mut()
                .and_then(Entry::valid_mut)
                .and_then(|s| s.instances.as_mut())
                .ok_or("the scene's simulation has no instances")?;
            while names.len() > n {
                let gone = names.pop().expect("non-empty");
                instances.remove(&gone);
            }
            let template = names
                .last()
                .and_then(|n| instances.get(n))
                .cloned()
                .ok_or("no instance to copy")?;
            let mut k = 1;
            while names.len() < n {
                let name = format!("{object}_{k}");
                k += 1;
                if instances.contains_key(&name) {
                    continue;
                }
                instances.insert(name.clone(), template.clone());
                names.push(name);
            }
        }
        // Where: new and moved instances are placed apart on their asset's top.
        let radius = v.positions.unwrap_or(0.0);
        if v.positions.is_some() || v.count.is_some() {
            place(&mut env, &names, radius, v.count.is_some(), &mut rng)?;
        }
        // What they hold.
        let hidden_of = |env: &Environment, n: &str| -> Map<String, Value> {
            env.sim()
                .and_then(|s| s.instance(n))
                .and_then(|i| i.hidden.clone())
                .unwrap_or_default()
        };
        let mut holds: Vec<Map<String, Value>> = names.iter().map(|n| hidden_of(&env, n)).collect();
        match v.liquid.as_deref() {
            Some("shuffle") => {
                for i in (1..holds.len()).rev() {
                    let j = (rng.next_u64() % (i as u64 + 1)) as usize;
                    holds.swap(i, j);
                }
            }
            Some("random") => {
                let p = v.liquid_probability.unwrap_or(0.5);
                let kind = holds
                    .iter()
                    .find_map(|h| h.get("liquid").cloned())
                    .unwrap_or(json!("coffee"));
                for h in &mut holds {
                    let full = rng.next_f64() < p;
                    h.insert("contains_liquid".into(), json!(full));
                    if full {
                        h.insert("liquid".into(), kind.clone());
                        h.insert("stained".into(), json!(false));
                    } else {
                        h.shift_remove("liquid");
                        h.insert("stained".into(), json!(true));
                    }
                }
            }
            _ => {}
        }
        // The stain of empty instances.
        let strength = v.stain_strength.map(|[lo, hi]| uniform(&mut rng, lo, hi));
        let colour = v
            .stain_colors
            .as_ref()
            .map(|c| c[(rng.next_u64() % c.len() as u64) as usize].clone());
        for h in &mut holds {
            let full = h
                .get("contains_liquid")
                .and_then(Value::as_bool)
                .unwrap_or(false);
            if full {
                continue;
            }
            if let Some(s) = strength {
                h.insert("stained".into(), json!(s > 0.0));
                h.insert(
                    "stain_strength".into(),
                    json!((s * 1000.0).round() / 1000.0),
                );
            }
            if let Some(c) = &colour {
                h.insert("stain_color".into(), json!(c));
            }
        }
        let mut liquid_in = Vec::new();
        for (n, h) in names.iter().zip(&holds) {
            let before = hidden_of(&env, n);
            for k in before.keys() {
                if !h.contains_key(k) {
                    remove_instance_hidden(&mut env, n, k)?;
                }
            }
            for (k, val) in h {
                set_instance_hidden(&mut env, n, k, val.clone())?;
            }
            if h.get("contains_liquid").and_then(Value::as_bool) == Some(true) {
                liquid_in.push(n.clone());
            }
        }
        summary.insert("object".into(), json!(object));
        summary.insert("instances".into(), json!(names));
        summary.insert("liquid_in".into(), json!(liquid_in));
        if let Some(s) = strength {
            summary.insert(
                "stain_strength".into(),
                json!((s * 1000.0).round() / 1000.0),
            );
        }
        if let Some(c) = colour {
            summary.insert("stain_color".into(), json!(c));
        }
        if v.positions.is_some() || v.count.is_some() {
            let pos: Map<String, Value> = names
                .iter()
                .filter_map(|n| {
                    let p = env.sim()?.instance(n)?.body.position?;
                    let r = |x: f64| (x * 1e4).round() / 1e4;
                    Some((n.clone(), json!([r(p[0]), r(p[1]), r(p[2])])))
                })
                .collect();
            summary.insert("positions".into(), Value::Object(pos));
        }
    }
    let mut render = RenderVariation::default();
    if v.light == Some(true) {
        let yaw = uniform(&mut rng, 0.0, std::f64::consts::TAU);
        let elev = uniform(&mut rng, 25f64.to_radians(), 75f64.to_radians());
        let d = [
            -(elev.cos() * yaw.cos()) as f32,
            -(elev.cos() * yaw.sin()) as f32,
            -elev.sin() as f32,
        ];
        render.sun_direction = Some(d);
        summary.insert(
            "light".into(),
            json!({"yaw_deg": (yaw.to_degrees() * 10.0).round() / 10.0,
                   "elevation_deg": (elev.to_degrees() * 10.0).round() / 10.0}),
        );
    }
    if let Some(j) = v.camera_jitter {
        let p = j.position;
        render.eye_shift = [
            uniform(&mut rng, -p, p) as f32,
            uniform(&mut rng, -p, p) as f32,
            uniform(&mut rng, -p, p) as f32,
        ];
        let a = j.degrees.to_radians();
        render.turn = [
            uniform(&mut rng, -a, a) as f32,
            uniform(&mut rng, -a, a) as f32,
        ];
        summary.insert(
            "camera".into(),
            json!({"eye_shift": render.eye_shift, "turn_deg": [render.turn[0].to_degrees(), render.turn[1].to_degrees()]}),
        );
    }
    Ok(Drawn {
        environment: env,
        summary: Value::Object(summary),
        render,
    })
}

/// The smallest gap between two instances placed on the same asset, metres: room for a gripper's
/// finger (1.5 cm) between them with clearance on both sides, as cups stand on a cafe table. Tighter
/// draws left the fingers or the lifted cup touching a neighbour.
pub const MIN_GAP: f64 = 0.05;

/// Places `names` on their assets' tops: each moves up to `radius` from where it stood, new ones
/// (`spread`: the count varied) anywhere near the others; instances keep at least [`MIN_GAP`] between
/// their sides.
fn place(
    env: &mut Environment,
    names: &[String],
    radius: f64,
    spread: bool,
    rng: &mut SplitMix64,
) -> Result<(), String> {
    let mut placed: Vec<(String, [f64; 2], f64)> = Vec::new();
    let mut seen: std::collections::BTreeMap<String, usize> = Default::default();
    for n in names {
        let Some(inst) = env.sim().and_then(|s| s.instance(n)).cloned() else {
            continue;
        };
        let Some(asset) = inst.asset.clone() else {
            continue;
        };
        let Some(top) = top_of(env, &asset) else {
            continue;
        };
        let r_obj = inst.body.size.map(|s| s[0].max(s[1]) / 2.0).unwrap_or(0.04);
        let margin = r_obj + 0.02;
        let lim = [
            (top.half[0] - margin).max(0.0),
            (top.half[1] - margin).max(0.0),
        ];
        let orig = top.to_local(inst.body.position.unwrap_or(top.to_world([0.0, 0.0])));
        // A second copy of the same position (a new instance copied from a template) is spread out.
        let copies = seen
            .entry(format!("{:.4},{:.4}", orig[0], orig[1]))
            .or_insert(0);
        let fresh = *copies > 0;
        *copies += 1;
        let reach = if fresh && spread {
            radius.max(0.12)
        } else {
            radius
        };
        let others: Vec<&(String, [f64; 2], f64)> =
            placed.iter().filter(|p| p.0 == asset).collect();
        let free = |l: [f64; 2]| {
            others.iter().all(|(_, o, r)| {
                ((l[0] - o[0]).powi(2) + (l[1] - o[1]).powi(2)).sqrt() >= r + r_obj + MIN_GAP
            })
        };
        let mut spot = None;
        for attempt in 0..400 {
            let r = if attempt < 200 {
                reach
            } else {
                reach * 2.0 + 0.1
            };
            let l = [
                (orig[0] + uniform(rng, -r, r)).clamp(-lim[0], lim[0]),
                (orig[1] + uniform(rng, -r, r)).clamp(-lim[1], lim[1]),
            ];
            if (reach == 0.0 && attempt == 0 && free(orig)) || free(l) {
                spot = Some(if reach == 0.0 && free(orig) { orig } else { l });
                break;
            }
        }
        let Some(l) = spot else {
            return Err(format!(
                "no room for '{n}' on the {asset} (too many instances for its top)"
            ));
        };
        let w = top.to_world(l);
        let z = inst.body.position.map(|p| p[2]).unwrap_or(w[2]);
        set_instance_pose(env, n, [w[0], w[1], z])?;
        placed.push((asset, l, r_obj));
    }
    Ok(())
}
