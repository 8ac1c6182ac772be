//! Physical plausibility of a scene's simulated world, checked as an author edits: bodies that overlap,
//! things floating above (or sunk into) what they stand on, objects standing beside the asset they are
//! said to be on, and robot stands inside an asset. Pure geometry over the simulation block, so it runs
//! on every edit; the arm's reach (which needs the robot) is checked in [`crate::sim::reach_findings`].
//!
//! Every finding is a warning (the simulator still runs such a world; physics settles it, often not as
//! the author meant) with the JSON path of the body concerned. A derived world (no `simulation` block) is
//! laid out without overlaps by construction and is not checked here.

use super::environment::Environment;
use super::names::Entry;
use super::relation::ObjectState;
use super::simulation::{Body, Shape};
use super::validate::{SceneFinding, Severity};
use serde_json::Value;

/// Metres of slack before two bodies count as overlapping, or a body as not resting where it should.
const TOLERANCE: f64 = 0.01;
/// Radius of the robot's base footprint at a location (as the simulator's base).
const ROBOT_RADIUS: f64 = 0.28;
/// Above this many bodies, pairwise overlaps are only checked among objects on the same asset.
const PAIRWISE_LIMIT: usize = 2000;

/// A body's footprint in the plane (a convex polygon) and its height range.
struct Solid {
    name: String,
    path: String,
    polygon: Vec<[f64; 2]>,
    z: [f64; 2],
    container: bool,
}

fn polygon_of(b: &Body) -> Option<(Vec<[f64; 2]>, [f64; 2])> {
    let p = b.position?;
    let s = b.size?;
    let yaw = b.orientation.map(super::yaw_of).unwrap_or(0.0);
    let (c, sn) = (yaw.cos(), yaw.sin());
    let local: Vec<[f64; 2]> = match b.shape.as_ref().unwrap_or(&Shape::Box) {
        Shape::Cylinder | Shape::Sphere => (0..16)
            .map(|k| {
                let a = f64::from(k) * std::f64::consts::TAU / 16.0;
                [s[0] / 2.0 * a.cos(), s[1] / 2.0 * a.sin()]
            })
            .collect(),
        _ => vec![
            [s[0] / 2.0, s[1] / 2.0],
            [-s[0] / 2.0, s[1] / 2.0],
            [-s[0] / 2.0, -s[1] / 2.0],
            [s[0] / 2.0, -s[1] / 2.0],
        ],
    };
    let poly = local
        .into_iter()
        .map(|[x, y]| [p[0] + c * x - sn * y, p[1] + sn * x + c * y])
        .collect();
    Some((poly, [p[2], p[2] + s[2]]))
}

/// How deep two convex polygons overlap (the smallest penetration over the separating axes); `None` when
/// they are apart.
fn penetration(a: &[[f64; 2]], b: &[[f64; 2]]) -> Option<f64> {
    let mut best = f64::INFINITY;
    for poly in [a, b] {
        for i in 0..poly.len() {
            let p = poly[i];
            let q = poly[(i + 1) % poly.len()];
            let (nx, ny) = (q[1] - p[1], p[0] - q[0]);
            let len = (nx * nx + ny * ny).sqrt();
            if len < 1e-12 {
                continue;
            }
            let (nx, ny) = (nx / len, ny / len);
            let range = |pts: &[[f64; 2]]| {
                pts.iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                        let d = v[0] * nx + v[1] * ny;
                        (lo.min(d), hi.max(d))
                    })
            };
            let (alo, ahi) = range(a);
            let (blo, bhi) = range(b);
            let overlap = ahi.min(bhi) - alo.max(blo);
            if overlap <= 0.0 {
                return None;
            }
            best = best.min(overlap);
        }
    }
    Some(best)
}

fn contains(poly: &[[f64; 2]], p: [f64; 2]) -> bool {
    let n = poly.len();
    (0..n).all(|i| {
        let a = poly[i];
        let b = poly[(i + 1) % n];
        (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) >= -1e-9
    })
}

fn z_overlap(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[1].min(b[1]) - a[0].max(b[0])
}

fn warn(out: &mut Vec<SceneFinding>, path: &str, message: String) {
    out.push(SceneFinding {
        severity: Severity::Warning,
        path: path.to_string(),
        message,
    });
}

/// The layout findings of `env`'s simulation block (see the module docs), in file order of the bodies.
pub fn layout_findings(env: &Environment) -> Vec<SceneFinding> {
    let mut out = Vec::new();
    let Some(sim) = env.simulation.as_ref().and_then(Entry::valid) else {
        return out;
    };
    let root = env.sections_path();
    let sim_path = env.simulation_path();
    let mut assets: Vec<(Solid, &Body)> = Vec::new();
    for (name, e) in sim.assets.iter().flat_map(|m| m.iter()) {
        let Some(b) = e.valid() else { continue };
        let Some((polygon, z)) = polygon_of(b) else {
            continue;
        };
        let container = b.is_container();
        assets.push((
            Solid {
                name: name.to_string(),
                path: sim_path.key("assets").key(name).as_str().to_string(),
                polygon,
                z,
                container,
            },
            b,
        ));
    }
    // Assets: overlaps, and what each stands on.
    let many = assets.len() > PAIRWISE_LIMIT;
    for (i, (a, body)) in assets.iter().enumerate() {
        if !many {
            for (b, _) in &assets[i + 1..] {
                if z_overlap(a.z, b.z) > TOLERANCE {
                    if let Some(d) = penetration(&a.polygon, &b.polygon).filter(|d| *d > TOLERANCE)
                    {
                        warn(
                            &mut out,
                            &a.path,
                            format!(
                                "asset '{}' overlaps asset '{}' by {:.0} cm; move one of them",
                                a.name,
                                b.name,
                                d * 100.0
                            ),
                        );
                    }
                }
            }
        }
        let mounted = body.extra.get("mounted").and_then(Value::as_bool) == Some(true);
        if a.z[0] < -TOLERANCE {
            warn(
                &mut out,
                &a.path,
                format!(
                    "asset '{}' sinks {:.0} cm into the floor (its base is at z = {:.2} m)",
                    a.name,
                    -a.z[0] * 100.0,
                    a.z[0]
                ),
            );
        } else if a.z[0] > TOLERANCE && !mounted {
            let centre = centroid(&a.polygon);
            let under = assets.iter().any(|(o, _)| {
                o.name != a.name
                    && (o.z[1] - a.z[0]).abs() <= TOLERANCE
                    && contains(&o.polygon, centre)
            });
            if !under {
                warn(
                    &mut out,
                    &a.path,
                    format!(
                        "asset '{}' floats {:.2} m above the floor with nothing under it (set \"mounted\": true for a wall-mounted one)",
                        a.name, a.z[0]
                    ),
                );
            }
        }
    }
    // Robot stands.
    for (loc, e) in env.semantic_map_locations.iter().flat_map(|m| m.iter()) {
        let Some(p) = e.valid().and_then(|l| l.position) else {
            continue;
        };
        let circle: Vec<[f64; 2]> = (0..16)
            .map(|k| {
                let t = f64::from(k) * std::f64::consts::TAU / 16.0;
                [p[0] + ROBOT_RADIUS * t.cos(), p[1] + ROBOT_RADIUS * t.sin()]
            })
            .collect();
        for (a, _) in &assets {
            if a.z[0] > 1.2 {
                continue;
            }
            if let Some(d) = penetration(&circle, &a.polygon).filter(|d| *d > TOLERANCE) {
                warn(
                    &mut out,
                    root.key("semantic_map_locations").key(loc).as_str(),
                    format!(
                        "the robot's base at '{loc}' ({:.2} m across) overlaps asset '{}' by {:.0} cm; the robot cannot stand there",
                        ROBOT_RADIUS * 2.0,
                        a.name,
                        d * 100.0
                    ),
                );
            }
        }
    }
    // Objects: where they rest, and overlaps with each other and with assets.
    let mut objects: Vec<(Solid, Option<String>)> = Vec::new();
    for (name, e) in sim.instances.iter().flat_map(|m| m.iter()) {
        let Some(inst) = e.valid() else { continue };
        if inst.state == Some(ObjectState::InsideHand) {
            continue;
        }
        let Some((polygon, z)) = polygon_of(&inst.body) else {
            continue;
        };
        let path = sim_path.key("instances").key(name).as_str().to_string();
        let solid = Solid {
            name: name.to_string(),
            path,
            polygon,
            z,
            container: false,
        };
        let inside = inst.state == Some(ObjectState::InsideSomething);
        if let Some((asset, _)) = inst
            .asset
            .as_deref()
            .and_then(|n| assets.iter().find(|(a, _)| a.name == n))
        {
            rest_check(&mut out, &solid, asset, inside || asset.container);
        }
        objects.push((solid, inst.asset.clone()));
    }
    let many = objects.len() + assets.len() > PAIRWISE_LIMIT;
    for (i, (a, on)) in objects.iter().enumerate() {
        for (b, other_on) in &objects[i + 1..] {
            if many && on != other_on {
                continue;
            }
            if z_overlap(a.z, b.z) > TOLERANCE / 2.0 {
                if let Some(d) =
                    penetration(&a.polygon, &b.polygon).filter(|d| *d > TOLERANCE / 2.0)
                {
                    warn(
                        &mut out,
                        &a.path,
                        format!(
                            "'{}' overlaps '{}' by {:.0} mm; physics will push them apart",
                            a.name,
                            b.name,
                            d * 1000.0
                        ),
                    );
                }
            }
        }
        for (s, _) in &assets {
            if on.as_deref() == Some(s.name.as_str()) || s.container {
                continue;
            }
            if z_overlap(a.z, s.z) > TOLERANCE {
                if let Some(d) = penetration(&a.polygon, &s.polygon).filter(|d| *d > TOLERANCE) {
                    warn(
                        &mut out,
                        &a.path,
                        format!(
                            "'{}' is inside asset '{}' (by {:.0} mm) although it starts on {}",
                            a.name,
                            s.name,
                            d * 1000.0,
                            on.as_deref()
                                .map(|o| format!("'{o}'"))
                                .unwrap_or("nothing".into())
                        ),
                    );
                }
            }
        }
    }
    out
}

fn centroid(poly: &[[f64; 2]]) -> [f64; 2] {
    let n = poly.len().max(1) as f64;
    let (x, y) = poly
        .iter()
        .fold((0.0, 0.0), |(x, y), p| (x + p[0], y + p[1]));
    [x / n, y / n]
}

/// Whether object `o` rests where its `asset` entry says: on its top (a surface) or within it (a
/// container), with its centre over the asset.
fn rest_check(out: &mut Vec<SceneFinding>, o: &Solid, asset: &Solid, inside: bool) {
    let centre = centroid(&o.polygon);
    if !contains(&asset.polygon, centre) {
        warn(
            out,
            &o.path,
            format!(
                "'{}' starts {} '{}' but stands beside it; it will fall",
                o.name,
                if inside { "in" } else { "on" },
                asset.name
            ),
        );
        return;
    }
    if inside {
        if o.z[0] < asset.z[0] - TOLERANCE || o.z[0] > asset.z[1] {
            warn(
                out,
                &o.path,
                format!(
                    "'{}' starts in '{}' but its base (z = {:.2} m) is outside it ({:.2} to {:.2} m)",
                    o.name, asset.name, o.z[0], asset.z[0], asset.z[1]
                ),
            );
        }
        return;
    }
    let gap = o.z[0] - asset.z[1];
    if gap > TOLERANCE {
        warn(
            out,
            &o.path,
            format!(
                "'{}' floats {:.0} cm above the top of '{}' (z = {:.2} m, the top is at {:.2} m); it will drop",
                o.name,
                gap * 100.0,
                asset.name,
                o.z[0],
                asset.z[1]
            ),
        );
    } else if gap < -TOLERANCE {
        warn(
            out,
            &o.path,
            format!(
                "'{}' sinks {:.0} cm into the top of '{}' (z = {:.2} m, the top is at {:.2} m)",
                o.name,
                -gap * 100.0,
                asset.name,
                o.z[0],
                asset.z[1]
            ),
        );
    }
}
