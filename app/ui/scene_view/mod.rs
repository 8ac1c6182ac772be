//! Scene authoring in the 3D viewport: picking by CPU ray casting from the pointer through the orbit
//! camera, 2D overlays drawn with egui's painter over the rendered view (the selection's outline, the
//! hovered thing's name and relations, locations as the robot's footprint with a heading arrow,
//! asset -> object relation lines, the arm's reach), and a translate / yaw gizmo whose completed drags
//! are one scene edit each ([`crate::appcore::Command::SetEnvironment`]).
//!
//! The selection is shared with the scene editor ([`SceneSelection`], kept in
//! [`crate::ui::scene_editor::SceneEditorState`]): picking here opens and scrolls to the item there,
//! selecting there outlines it here.

pub mod edits;
pub mod gizmo;
pub mod model;
pub mod pick;

use crate::appcore::{AppCore, Command};
use crate::render::{Group, RenderScene};
use crate::scene::Environment;
pub use edits::{apply_move, DropTarget, Move};
pub use gizmo::Handle;
use model::{RobotReach, Thing};
use nalgebra::{Isometry3, Point3, Vector3};
pub use pick::{Projector, Ray, Solid};

/// Something of the scene that can be selected: an asset, an object instance or a location.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum SceneItem {
    /// An asset (`simulation.assets.<name>`, `assets_metadata`).
    Asset(String),
    /// An object instance of the simulation (`simulation.instances.<name>`).
    Instance(String),
    /// A location of `semantic_map_locations`.
    Location(String),
}

impl SceneItem {
    /// Its name.
    pub fn name(&self) -> &str {
        match self {
            SceneItem::Asset(n) | SceneItem::Instance(n) | SceneItem::Location(n) => n,
        }
    }

    /// "asset", "object" or "location".
    pub fn kind(&self) -> &'static str {
        match self {
            SceneItem::Asset(_) => "asset",
            SceneItem::Instance(_) => "object",
            SceneItem::Location(_) => "location",
        }
    }
}

/// The selection shared by the scene editor and the viewport.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SceneSelection {
    /// What is selected.
    pub item: Option<SceneItem>,
    /// Set when the viewport picked it: the editor opens its section and scrolls to it once.
    pub reveal: bool,
}

impl SceneSelection {
    /// Whether `item` is the selection.
    pub fn is(&self, item: &SceneItem) -> bool {
        self.item.as_ref() == Some(item)
    }
}

/// The viewport's overlay toggles (its "Overlays" menu).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Overlays {
    /// Locations drawn on the floor as the robot's footprint with a heading arrow.
    pub locations: bool,
    /// Lines from each asset to the objects its `asset_object_relations` list names.
    pub relations: bool,
    /// A ring of the arm's reach from each location.
    pub reach: bool,
    /// Moves snap to a 5 cm grid (and turns to 15°).
    pub snap_grid: bool,
    /// Moved objects rest on what is under them: an asset's top, a container's floor, or the floor.
    pub snap_surfaces: bool,
}

impl Default for Overlays {
    fn default() -> Self {
        Overlays {
            locations: true,
            relations: true,
            reach: false,
            snap_grid: false,
            snap_surfaces: true,
        }
    }
}

/// The grid moves snap to, metres.
pub const GRID: f64 = 0.05;
/// The angle turns snap to with the grid on, degrees.
pub const YAW_STEP_DEG: f64 = 15.0;

#[derive(Debug, Clone)]
struct Drag {
    item: SceneItem,
    handle: Handle,
    start_pos: [f64; 3],
    start_yaw: f64,
    start_pointer: egui::Pos2,
    /// The floor-plane point under the press (x / y arrows, the square without surface snapping).
    start_hit: Option<Point3<f64>>,
    center: egui::Pos2,
    pos: [f64; 3],
    yaw: f64,
    drop: Option<DropTarget>,
}

/// The viewport's own state for scene authoring: the toggles, a drag in progress, numbers being typed,
/// the "also relate?" question, and what the last frame showed (for tests and the browser handle).
#[derive(Debug, Default)]
pub struct SceneView {
    /// The overlay and snapping toggles.
    pub overlays: Overlays,
    drag: Option<Drag>,
    /// `[x, y, z, yaw°]` being typed for the selection.
    numeric: Option<(SceneItem, [f64; 4])>,
    /// The asset just moved and the location nearest to it, waiting for "Also relate?".
    confirm: Option<(String, String)>,
    projector: Option<Projector>,
    /// The head camera's inset over the view in the last frame (no picking there).
    inset: Option<egui::Rect>,
    gizmo: Option<gizmo::Gizmo>,
    hover: Option<SceneItem>,
    /// The text shown for the hovered thing.
    hover_label: Option<String>,
    /// A scene edit was sent from here: a refusal (the core's scene error) is shown in the viewport.
    sent: Option<u64>,
    /// The last refusal and the scene revision it was about.
    refused: Option<String>,
    /// The items outlined by the scene checks in the last frame (out of reach, misplaced).
    flagged: Vec<SceneItem>,
    /// The selection's name being typed in the viewport's row.
    rename: Option<(SceneItem, String)>,
}

/// What the viewport did this frame that the app reacts to.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ViewResult {
    /// A click picked something (or nothing): the app shows the Scene tab.
    pub picked: bool,
}

fn snap(v: f64, on: bool) -> f64 {
    if on {
        (v / GRID).round() * GRID
    } else {
        v
    }
}

impl SceneView {
    /// The items the scene checks outlined in the last frame (red: out of reach; orange: misplaced).
    pub fn flagged(&self) -> &[SceneItem] {
        &self.flagged
    }

    /// The camera and rectangle of the last frame, to turn world points into screen points.
    pub fn projector(&self) -> Option<Projector> {
        self.projector
    }

    /// The head camera's inset drawn over the view in the last frame, in points: clicks there do not
    /// pick.
    pub fn inset(&self) -> Option<egui::Rect> {
        self.inset
    }

    /// The screen point of world point `p` in the last frame.
    pub fn screen_of(&self, p: [f64; 3]) -> Option<egui::Pos2> {
        self.projector?.project(&pick::point(p))
    }

    /// Where to grab gizmo handle `h` in the last frame (none without a selection).
    pub fn handle_pos(&self, h: Handle) -> Option<egui::Pos2> {
        self.gizmo.as_ref()?.grab_point(h)
    }

    /// The gizmo as the last frame drew it: its world origin and arrow length, its handles' screen
    /// points (none without a selection).
    pub fn gizmo(&self) -> Option<&gizmo::Gizmo> {
        self.gizmo.as_ref()
    }

    /// What the pointer hovered in the last frame.
    pub fn hovered(&self) -> Option<&SceneItem> {
        self.hover.as_ref()
    }

    /// The text shown beside the pointer for the hovered thing in the last frame: its name and what it
    /// stands on or is inside (or what an asset holds, what a location has).
    pub fn hover_label(&self) -> Option<&str> {
        self.hover_label.as_deref()
    }

    /// The "Also relate <asset> to <location>?" question waiting for an answer.
    pub fn pending_relate(&self) -> Option<(&str, &str)> {
        self.confirm.as_ref().map(|(a, l)| (a.as_str(), l.as_str()))
    }

    /// Whether a gizmo drag is in progress.
    pub fn dragging(&self) -> bool {
        self.drag.is_some()
    }
}

/// The preview transform of a drag: from the pose written in the environment to the dragged one.
fn preview_delta(d: &Drag) -> Isometry3<f64> {
    model::yaw_pose(d.pos, d.yaw) * model::yaw_pose(d.start_pos, d.start_yaw).inverse()
}

/// Moves the primitives of the dragged thing (and, for an asset, the objects starting on it) by the
/// drag's preview transform.
fn apply_preview(scene: &mut RenderScene, things: &[Thing], env: &Environment, d: &Drag) {
    let delta: nalgebra::Matrix4<f32> = preview_delta(d).cast::<f32>().to_homogeneous();
    let mut objects: Vec<usize> = Vec::new();
    let mut assets: Vec<usize> = Vec::new();
    for t in things {
        match (&t.item, t.index) {
            (SceneItem::Instance(_), Some(i)) if d.item == t.item => objects.push(i),
            (SceneItem::Asset(_), Some(i)) if d.item == t.item => assets.push(i),
            (SceneItem::Instance(n), Some(i)) => {
                if let SceneItem::Asset(a) = &d.item {
                    let on = env
                        .effective_sim()
                        .and_then(|s| s.instance(n).and_then(|x| x.asset.clone()));
                    if on.as_deref() == Some(a.as_str()) {
                        objects.push(i);
                    }
                }
            }
            _ => {}
        }
    }
    for p in &mut scene.primitives {
        let moved = match p.id.split() {
            Some((Group::Object, i, _)) => objects.contains(&i),
            Some((Group::Asset, i, _)) => assets.contains(&i),
            _ => false,
        };
        if moved {
            p.transform = delta * p.transform;
        }
    }
}

const SELECT: egui::Color32 = egui::Color32::from_rgb(0xff, 0xc0, 0x20);
const HOVER: egui::Color32 = egui::Color32::from_rgb(0xf0, 0xf0, 0xf0);
/// Outline of an object the arm cannot reach from its asset's location.
const UNREACHABLE: egui::Color32 = egui::Color32::from_rgb(0xf0, 0x30, 0x30);
/// Outline of a body the layout check warns about (overlapping, floating).
const MISPLACED: egui::Color32 = egui::Color32::from_rgb(0xf0, 0x90, 0x20);
const LOCATION: egui::Color32 = egui::Color32::from_rgb(0x30, 0xc8, 0xc0);
const RELATION: egui::Color32 = egui::Color32::from_rgb(0xd0, 0x80, 0xf0);
const REACH: egui::Color32 = egui::Color32::from_rgb(0x80, 0xd0, 0x60);

fn polyline(painter: &egui::Painter, proj: &Projector, pts: &[Point3<f64>], stroke: egui::Stroke) {
    let screen: Vec<egui::Pos2> = pts.iter().filter_map(|p| proj.project(p)).collect();
    if screen.len() == pts.len() && screen.len() > 1 {
        painter.add(egui::Shape::line(screen, stroke));
    }
}

fn circle(pose: &Isometry3<f64>, r: f64, z: f64, n: usize) -> Vec<Point3<f64>> {
    (0..=n)
        .map(|k| {
            let a = k as f64 / n as f64 * std::f64::consts::TAU;
            pose * Point3::new(r * a.cos(), r * a.sin(), z)
        })
        .collect()
}

/// Draws the outline of `t`: a box's edges, a cylinder's rims and silhouette, a disc's rim.
fn outline(
    painter: &egui::Painter,
    proj: &Projector,
    eye: &Point3<f64>,
    t: &Thing,
    stroke: egui::Stroke,
) {
    let shadow = egui::Stroke::new(stroke.width + 2.5, egui::Color32::from_black_alpha(120));
    for s in [shadow, stroke] {
        match t.solid {
            Solid::Box(size) => {
                let (x, y, z) = (size[0] / 2.0, size[1] / 2.0, size[2]);
                let c = |i: usize| {
                    t.pose
                        * Point3::new(
                            if i & 1 == 0 { -x } else { x },
                            if i & 2 == 0 { -y } else { y },
                            if i & 4 == 0 { 0.0 } else { z },
                        )
                };
                for (a, b) in [
                    (0, 1),
                    (1, 3),
                    (3, 2),
                    (2, 0),
                    (4, 5),
                    (5, 7),
                    (7, 6),
                    (6, 4),
                    (0, 4),
                    (1, 5),
                    (2, 6),
                    (3, 7),
                ] {
                    polyline(painter, proj, &[c(a), c(b)], s);
                }
            }
            Solid::Cylinder { radius, height } => {
                polyline(painter, proj, &circle(&t.pose, radius, 0.0, 32), s);
                polyline(painter, proj, &circle(&t.pose, radius, height, 32), s);
                // The silhouette: the sides seen from the eye.
                let c = t.pose.translation.vector;
                let v = Vector3::new(eye.x - c.x, eye.y - c.y, 0.0);
                if v.norm() > 1e-6 {
                    let side = Vector3::new(-v.y, v.x, 0.0).normalize() * radius;
                    for sgn in [1.0, -1.0] {
                        let a = Point3::from(c + side * sgn);
                        polyline(painter, proj, &[a, a + Vector3::z() * height], s);
                    }
                }
            }
            Solid::Sphere(r) => {
                polyline(painter, proj, &circle(&t.pose, r, r, 32), s);
                if let Some(c) = proj.project(&t.center()) {
                    let ppm = proj.points_per_metre(&t.center(), &Vector3::z());
                    painter.circle_stroke(c, r as f32 * ppm, s);
                }
            }
            Solid::Disc(r) => {
                polyline(painter, proj, &circle(&t.pose, r, 0.004, 40), s);
            }
        }
    }
}

/// A label with a dark background at `pos`.
fn label(painter: &egui::Painter, pos: egui::Pos2, text: &str, color: egui::Color32) -> egui::Rect {
    let galley = painter.layout(
        text.to_string(),
        egui::FontId::proportional(13.0),
        color,
        420.0,
    );
    let rect = egui::Rect::from_min_size(pos, galley.size()).expand(3.0);
    painter.rect_filled(rect, 3.0, egui::Color32::from_black_alpha(190));
    painter.galley(pos, galley, color);
    rect
}

/// The items the scene checks flag, with their outline colour and the reason: objects out of the arm's
/// reach (red), then bodies of layout warnings (orange), found by the last key of the finding's path.
fn flagged_items(checks: &crate::appcore::SceneChecks) -> Vec<(SceneItem, egui::Color32, String)> {
    let mut out: Vec<(SceneItem, egui::Color32, String)> = checks
        .unreachable
        .iter()
        .map(|(n, why)| (SceneItem::Instance(n.clone()), UNREACHABLE, why.clone()))
        .collect();
    for f in &checks.layout {
        let mut keys = f.path.rsplitn(3, '.');
        let (Some(name), Some(kind)) = (keys.next(), keys.next()) else {
            continue;
        };
        let item = match kind {
            "instances" => SceneItem::Instance(name.to_string()),
            "assets" => SceneItem::Asset(name.to_string()),
            "semantic_map_locations" => SceneItem::Location(name.to_string()),
            _ => continue,
        };
        out.push((item, MISPLACED, f.message.clone()));
    }
    out
}

fn hover_text(env: &Environment, item: &SceneItem) -> String {
    match item {
        SceneItem::Instance(n) => {
            let ty = env
                .instance_type(n)
                .map(|t| format!(" ({t})"))
                .unwrap_or_default();
            format!("{n}{ty}: {}", model::relation_text(env, n))
        }
        SceneItem::Asset(a) => {
            let holds: Vec<String> = env.relations_of(a).iter().map(|r| r.to_string()).collect();
            let at = env.locations_of_asset(a);
            format!(
                "{a}: holds {}{}",
                if holds.is_empty() {
                    "nothing".to_string()
                } else {
                    holds.join(", ")
                },
                if at.is_empty() {
                    String::new()
                } else {
                    format!("; at {}", at.join(", "))
                }
            )
        }
        SceneItem::Location(l) => {
            let here = env.assets_at(l);
            format!(
                "{l} (location): {}",
                if here.is_empty() {
                    "no assets".to_string()
                } else {
                    format!("assets {}", here.join(", "))
                }
            )
        }
    }
}

/// Per instance of the world: its type and start asset from the environment.
type Facts = std::collections::HashMap<String, (Option<String>, Option<String>)>;

fn instance_facts(env: &Environment) -> Facts {
    let mut out = Facts::new();
    if let Some(sim) = env.effective_sim() {
        for (n, e) in sim.instances.iter().flat_map(|m| m.iter()) {
            if let Some(i) = e.valid() {
                out.insert(n.to_string(), (i.type_name.clone(), i.asset.clone()));
            }
        }
    }
    out
}

/// The objects of the world a relation entry of `asset` names: the instance itself, or the instances of
/// that type starting at the asset (all of that type when none starts there).
fn related_objects<'a>(
    facts: &Facts,
    things: &'a [Thing],
    asset: &str,
    object: &str,
) -> Vec<&'a Thing> {
    let named: Vec<&Thing> = things
        .iter()
        .filter(|t| matches!(&t.item, SceneItem::Instance(n) if n == object))
        .collect();
    if !named.is_empty() {
        return named;
    }
    let of_type: Vec<(&Thing, Option<&str>)> = things
        .iter()
        .filter_map(|t| match &t.item {
            SceneItem::Instance(n) => {
                let (ty, at) = facts.get(n)?;
                (ty.as_deref() == Some(object)).then_some((t, at.as_deref()))
            }
            _ => None,
        })
        .collect();
    let here: Vec<&Thing> = of_type
        .iter()
        .filter(|(_, a)| *a == Some(asset))
        .map(|(t, _)| *t)
        .collect();
    if here.is_empty() {
        of_type.into_iter().map(|(t, _)| t).collect()
    } else {
        here
    }
}

fn draw_overlays(
    painter: &egui::Painter,
    proj: &Projector,
    env: &Environment,
    things: &[Thing],
    reach: &RobotReach,
    o: &Overlays,
    drag: Option<&Drag>,
) {
    let moved = |t: &Thing| -> Isometry3<f64> {
        match drag {
            Some(d) if d.item == t.item => preview_delta(d) * t.pose,
            _ => t.pose,
        }
    };
    if o.relations {
        let facts = instance_facts(env);
        let stroke = egui::Stroke::new(1.5, RELATION);
        for t in things {
            let SceneItem::Asset(a) = &t.item else {
                continue;
            };
            let top = moved(t) * Point3::new(0.0, 0.0, t.solid.height());
            for r in env.relations_of(a) {
                let objs = related_objects(&facts, things, a, &r.object);
                // Dashed while few; many lines are drawn solid and fainter (cheaper to tessellate).
                let many = objs.len() > 24;
                for obj in objs {
                    let c = moved(obj) * Point3::new(0.0, 0.0, obj.solid.height() / 2.0);
                    if let (Some(p), Some(q)) = (proj.project(&top), proj.project(&c)) {
                        if many {
                            painter.line_segment(
                                [p, q],
                                egui::Stroke::new(1.0, RELATION.gamma_multiply(0.6)),
                            );
                        } else {
                            painter.add(egui::Shape::dashed_line(&[p, q], stroke, 5.0, 4.0));
                            painter.circle_filled(q, 3.0, RELATION);
                        }
                    }
                }
            }
            if let Some(p) = proj.project(&top) {
                painter.circle_filled(p, 3.5, RELATION);
            }
        }
    }
    for t in things {
        let SceneItem::Location(name) = &t.item else {
            continue;
        };
        let pose = moved(t);
        if o.locations {
            let stroke = egui::Stroke::new(2.0, LOCATION);
            polyline(
                painter,
                proj,
                &circle(&pose, reach.footprint, 0.004, 40),
                stroke,
            );
            let c = pose * Point3::new(0.0, 0.0, 0.004);
            let tip = pose * Point3::new(reach.footprint + 0.25, 0.0, 0.004);
            let l = pose * Point3::new(reach.footprint + 0.13, 0.07, 0.004);
            let r = pose * Point3::new(reach.footprint + 0.13, -0.07, 0.004);
            polyline(painter, proj, &[c, tip], egui::Stroke::new(2.5, LOCATION));
            polyline(
                painter,
                proj,
                &[l, tip, r],
                egui::Stroke::new(2.5, LOCATION),
            );
            if let Some(p) = proj.project(&c) {
                painter.text(
                    p + egui::vec2(0.0, 6.0),
                    egui::Align2::CENTER_TOP,
                    name,
                    egui::FontId::proportional(12.0),
                    LOCATION,
                );
            }
            // Thin lines to the assets of the location.
            for a in env.assets_at(name) {
                if let Some(at) = things
                    .iter()
                    .find(|x| matches!(&x.item, SceneItem::Asset(n) if n == a))
                {
                    let q = moved(at) * Point3::new(0.0, 0.0, 0.004);
                    if let (Some(p), Some(q)) = (proj.project(&c), proj.project(&q)) {
                        painter.add(egui::Shape::dashed_line(
                            &[p, q],
                            egui::Stroke::new(1.0, LOCATION.gamma_multiply(0.7)),
                            3.0,
                            5.0,
                        ));
                    }
                }
            }
        }
        if o.reach && reach.arm > 0.0 {
            // At the height of the location's assets' tops (the floor without assets).
            let z = env
                .assets_at(name)
                .iter()
                .filter_map(|a| {
                    things
                        .iter()
                        .find(|x| matches!(&x.item, SceneItem::Asset(n) if n == a))
                })
                .map(|x| x.top().z)
                .fold(0.0f64, f64::max);
            let s = pose * Point3::new(reach.shoulder[0], reach.shoulder[1], 0.0);
            let ring = model::yaw_pose([s.x, s.y, z + 0.005], 0.0);
            polyline(
                painter,
                proj,
                &circle(&ring, reach.arm, 0.0, 48),
                egui::Stroke::new(1.5, REACH),
            );
            if let Some(p) = proj.project(&(ring * Point3::new(0.0, -reach.arm, 0.0))) {
                painter.text(
                    p,
                    egui::Align2::CENTER_TOP,
                    format!("reach {:.2} m", reach.arm),
                    egui::FontId::proportional(11.0),
                    REACH,
                );
            }
        }
    }
}

/// The gizmo at the selection's pose (the dragged pose during a drag), as `proj` shows it.
fn gizmo_for(
    item: Option<&SceneItem>,
    pose: Option<([f64; 3], f64, [f64; 4])>,
    d: Option<&Drag>,
    proj: &Projector,
    eye: Point3<f64>,
) -> Option<gizmo::Gizmo> {
    let it = item?;
    let p = match d {
        Some(d) => d.pos,
        None => pose?.0,
    };
    gizmo::Gizmo::new(
        proj,
        eye,
        pick::point(p),
        !matches!(it, SceneItem::Location(_)),
    )
}

/// Where an object with its base at `(x, y)` comes to rest with surface snapping: on the highest asset
/// under it, else the floor.
fn rest_at(things: &[Thing], x: f64, y: f64) -> (f64, DropTarget) {
    match model::asset_under(things, x, y) {
        Some(a) => (
            model::rest_height(a),
            DropTarget::Asset {
                name: a.item.name().to_string(),
                container: a.container,
            },
        ),
        None => (0.0, DropTarget::Floor),
    }
}

/// What an object at `p` stands on: the asset under it when its base is at that asset's resting height
/// (within 3 cm), the floor near z = 0, nothing (relations untouched) otherwise.
fn drop_of(things: &[Thing], p: [f64; 3]) -> Option<DropTarget> {
    let (z, target) = rest_at(things, p[0], p[1]);
    ((p[2] - z).abs() < 0.03).then_some(target)
}

fn update_drag(
    d: &mut Drag,
    proj: &Projector,
    things: &[Thing],
    o: &Overlays,
    pointer: egui::Pos2,
) {
    let ray = proj.ray(pointer);
    let grid = o.snap_grid;
    let object = matches!(d.item, SceneItem::Instance(_));
    let mut p = d.start_pos;
    match d.handle {
        Handle::X | Handle::Y => {
            if let (Some(start), Some(ray)) = (d.start_hit, ray) {
                if let Some(m) = gizmo::along_axis(d.handle, &start, &ray) {
                    let k = if d.handle == Handle::X { 0 } else { 1 };
                    p[k] = snap(d.start_pos[k] + m, grid);
                }
            }
            if object && o.snap_surfaces {
                let (z, t) = rest_at(things, p[0], p[1]);
                p[2] = z;
                d.drop = Some(t);
            }
        }
        Handle::Plane => {
            let ray = match ray {
                Some(r) => r,
                None => return,
            };
            if object && o.snap_surfaces {
                // Follow what is under the pointer: an asset's top (or inside a container), else the floor.
                let assets: Vec<Thing> = things
                    .iter()
                    .filter(|t| matches!(t.item, SceneItem::Asset(_)))
                    .cloned()
                    .collect();
                let hit = model::pick(&assets, &ray).map(|(_, t)| ray.at(t));
                let at = hit.or_else(|| ray.hit_plane_z(0.0));
                if let Some(h) = at {
                    p[0] = snap(h.x, grid);
                    p[1] = snap(h.y, grid);
                    let (z, t) = rest_at(things, p[0], p[1]);
                    p[2] = z;
                    d.drop = Some(t);
                }
            } else if let (Some(start), Some(h)) = (d.start_hit, ray.hit_plane_z(d.start_pos[2])) {
                p[0] = snap(d.start_pos[0] + h.x - start.x, grid);
                p[1] = snap(d.start_pos[1] + h.y - start.y, grid);
                if object {
                    d.drop = drop_of(things, p);
                }
            }
        }
        Handle::Z => {
            let origin = pick::point(d.start_pos);
            if let Some(dz) = gizmo::along_z(proj, &origin, d.start_pointer, pointer) {
                p[2] = snap(d.start_pos[2] + dz, grid);
            }
            if object {
                d.drop = drop_of(things, p);
            }
        }
        Handle::Yaw => {
            let a0 = gizmo::screen_angle(d.center, d.start_pointer);
            let a1 = gizmo::screen_angle(d.center, pointer);
            let mut yaw = d.start_yaw + (a1 - a0);
            yaw = (yaw + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            if grid {
                let step = YAW_STEP_DEG.to_radians();
                yaw = (yaw / step).round() * step;
            }
            d.yaw = yaw;
        }
    }
    d.pos = p;
}

/// The move a finished drag makes, `None` when nothing changed.
fn finished(d: &Drag) -> Option<Move> {
    let moved = d
        .pos
        .iter()
        .zip(d.start_pos)
        .any(|(a, b)| (a - b).abs() > 1e-9);
    let turned = (d.yaw - d.start_yaw).abs() > 1e-9;
    (moved || turned).then(|| Move {
        item: d.item.clone(),
        position: d.pos,
        yaw: turned.then_some(d.yaw),
        drop: if moved { d.drop.clone() } else { None },
    })
}

/// Sends the environment `m` gives as one scene edit, or says why not.
fn send_move(view: &mut SceneView, core: &AppCore, m: &Move, out: &mut Vec<Command>) {
    let env = &core.document().scene.environment;
    match apply_move(env, m) {
        Ok((environment, change)) => {
            out.push(Command::SetEnvironment {
                environment: Box::new(environment.clone()),
                change,
            });
            view.sent = Some(core.scene_revision());
            view.refused = None;
            if let SceneItem::Asset(a) = &m.item {
                if let Some(l) = edits::nearest_location(&environment, m.position) {
                    if !environment.locations_of_asset(a).contains(&l.as_str()) {
                        view.confirm = Some((a.clone(), l));
                    }
                }
            }
        }
        Err(e) => {
            view.refused = Some(e.clone());
            out.push(Command::SetStatus(format!("Move refused: {e}")));
        }
    }
}

/// Draws the scene-authoring layer of the viewport over `rect` (the main view, not `inset`): handles
/// picking, hovering, the gizmo and its drags, and returns the render scene to draw (with the drag's
/// preview applied). `paint` draws the 3D view under the overlays.
#[allow(clippy::too_many_arguments)]
pub fn show(
    ui: &mut egui::Ui,
    rect: egui::Rect,
    inset: egui::Rect,
    response: &egui::Response,
    core: &AppCore,
    orbit: &mut crate::ui::Orbit,
    view: &mut SceneView,
    sel: &mut SceneSelection,
    out: &mut Vec<Command>,
    paint: impl FnOnce(&mut egui::Ui, RenderScene, crate::render::Camera),
) -> ViewResult {
    let mut result = ViewResult::default();
    let Some(r) = core.run() else {
        return result;
    };
    let env = &core.document().scene.environment;
    let frame = r.shown();
    let world = r.run.world();
    let reach = RobotReach::of(world);
    let things = model::things(world, &frame.snapshot, env, &reach);
    // A refusal of the edit sent from here (the core says why in its scene error).
    if let Some(rev) = view.sent {
        if core.scene_revision() == rev {
            if let Some(e) = core.scene_error() {
                view.refused = Some(e.to_string());
            }
        }
        view.sent = None;
    }
    let pointer = ui.input(|i| i.pointer.interact_pos().or(i.pointer.hover_pos()));
    let in_view = |p: egui::Pos2| rect.contains(p) && !inset.contains(p);
    // The gizmo at the selection's pose (the dragged pose during a drag), as the camera shows it now.
    let camera = orbit.camera();
    let proj0 = Projector::new(&camera, rect);
    let eye = camera.eye.cast::<f64>();
    let selected_pose = sel.item.as_ref().and_then(|it| model::env_pose(env, it));
    let g0 = gizmo_for(
        sel.item.as_ref(),
        selected_pose,
        view.drag.as_ref(),
        &proj0,
        eye,
    );
    // Start a drag on a handle; otherwise the pointer orbits the camera.
    if response.drag_started_by(egui::PointerButton::Primary) && view.drag.is_none() {
        let press = ui.input(|i| i.pointer.press_origin());
        if let (Some(g), Some(press), Some(item), Some((p, yaw, _))) =
            (&g0, press, sel.item.clone(), selected_pose)
        {
            if let Some(h) = g.handle_at(press) {
                let start_hit = proj0.ray(press).and_then(|r| r.hit_plane_z(p[2]));
                view.drag = Some(Drag {
                    item,
                    handle: h,
                    start_pos: p,
                    start_yaw: yaw,
                    start_pointer: press,
                    start_hit,
                    center: g.center,
                    pos: p,
                    yaw,
                    drop: None,
                });
                view.confirm = None;
            }
        }
    }
    if view.drag.is_some() {
        if ui.input(|i| i.key_pressed(egui::Key::Escape)) {
            view.drag = None;
        } else if response.dragged() {
            if let (Some(d), Some(p)) = (view.drag.as_mut(), pointer) {
                update_drag(d, &proj0, &things, &view.overlays, p);
            }
        } else {
            // Released (or the drag ended some other way): one edit for the whole drag.
            if let Some(d) = view.drag.take() {
                if let Some(m) = finished(&d) {
                    send_move(view, core, &m, out);
                }
            }
        }
    } else {
        let pan =
            response.dragged_by(egui::PointerButton::Secondary) || ui.input(|i| i.modifiers.shift);
        let scroll = if response.hovered() {
            ui.input(|i| i.smooth_scroll_delta.y)
        } else {
            0.0
        };
        if response.dragged() || scroll != 0.0 {
            orbit.interact(response.drag_delta(), pan, scroll);
        }
    }
    let camera = orbit.camera();
    let proj = Projector::new(&camera, rect);
    let eye = camera.eye.cast::<f64>();
    // Click: pick (or clear the selection on empty space).
    if response.clicked() {
        if let Some(p) = response.interact_pointer_pos().filter(|p| in_view(*p)) {
            let hit = proj
                .ray(p)
                .and_then(|ray| model::pick(&things, &ray))
                .map(|(t, _)| t.item.clone());
            if hit.is_some() || sel.item.is_some() {
                sel.reveal = hit.is_some();
                sel.item = hit;
                view.numeric = None;
                result.picked = true;
            }
        }
    }
    // Hover: the name and relations of what is under the pointer.
    view.hover = if view.drag.is_none() {
        response
            .hover_pos()
            .filter(|p| in_view(*p))
            .and_then(|p| proj.ray(p))
            .and_then(|ray| model::pick(&things, &ray))
            .map(|(t, _)| t.item.clone())
    } else {
        None
    };
    // The 3D view, with the drag's preview.
    let mut scene = crate::sim::scene_of_snapshot(world, &frame.snapshot, frame.focus.as_deref());
    if let Some(d) = &view.drag {
        apply_preview(&mut scene, &things, env, d);
    }
    paint(ui, scene, camera);
    let painter = ui.painter_at(rect);
    draw_overlays(
        &painter,
        &proj,
        env,
        &things,
        &reach,
        &view.overlays,
        view.drag.as_ref(),
    );
    // What the scene checks found: red for objects out of reach, orange for misplaced bodies.
    let checks = core.scene_checks();
    let flagged = flagged_items(&checks);
    for (item, color, _) in &flagged {
        if let Some(t) = things.iter().find(|t| t.item == *item) {
            outline(&painter, &proj, &eye, t, egui::Stroke::new(2.0, *color));
        }
    }
    view.flagged = flagged.iter().map(|(i, _, _)| i.clone()).collect();
    // The selection's and the hovered thing's outlines.
    for (item, stroke) in [
        (view.hover.clone(), egui::Stroke::new(1.5, HOVER)),
        (sel.item.clone(), egui::Stroke::new(2.5, SELECT)),
    ] {
        let Some(item) = item else { continue };
        if let Some(t) = things.iter().find(|t| t.item == item) {
            let mut t = t.clone();
            if let Some(d) = view.drag.as_ref().filter(|d| d.item == item) {
                t.pose = preview_delta(d) * t.pose;
            }
            outline(&painter, &proj, &eye, &t, stroke);
        }
    }
    let g = gizmo_for(
        sel.item.as_ref(),
        selected_pose,
        view.drag.as_ref(),
        &proj,
        eye,
    );
    let hot = view.drag.as_ref().map(|d| d.handle).or_else(|| {
        let p = response.hover_pos()?;
        g.as_ref()?.handle_at(p)
    });
    if let Some(g) = &g {
        g.paint(&painter, hot);
    }
    view.gizmo = g;
    view.projector = Some(proj);
    view.inset = Some(inset);
    view.hover_label = view.hover.as_ref().map(|item| {
        let mut text = hover_text(env, item);
        for (_, _, why) in flagged.iter().filter(|(i, _, _)| i == item) {
            text.push_str(&format!("\n⚠ {why}"));
        }
        text
    });
    if let (Some(text), Some(p)) = (&view.hover_label, response.hover_pos()) {
        label(
            &painter,
            p + egui::vec2(14.0, 14.0),
            text,
            egui::Color32::WHITE,
        );
    }
    if let Some(d) = &view.drag {
        let what = match &d.drop {
            Some(DropTarget::Asset {
                name,
                container: true,
            }) => format!(", into {name}"),
            Some(DropTarget::Asset { name, .. }) => format!(", onto {name}"),
            Some(DropTarget::Floor) => ", on the floor".into(),
            None => String::new(),
        };
        label(
            &painter,
            rect.left_bottom() + egui::vec2(8.0, -26.0),
            &format!(
                "{} to ({:.3}, {:.3}, {:.3}) m, yaw {:.1}°{what}; release to apply, Esc cancels",
                d.item.name(),
                d.pos[0],
                d.pos[1],
                d.pos[2],
                d.yaw.to_degrees()
            ),
            SELECT,
        );
    }
    controls(ui, rect, core, view, sel, out);
    result
}

/// The overlay menu (top right), the numeric pose of the selection (top left), the "also relate?"
/// question and a refusal.
fn controls(
    ui: &mut egui::Ui,
    rect: egui::Rect,
    core: &AppCore,
    view: &mut SceneView,
    sel: &mut SceneSelection,
    out: &mut Vec<Command>,
) {
    let env = &core.document().scene.environment;
    let menu = egui::Rect::from_min_size(
        rect.right_top() + egui::vec2(-118.0, 6.0),
        egui::vec2(110.0, 22.0),
    );
    ui.put(menu, |ui: &mut egui::Ui| {
        ui.menu_button("Overlays ⏷", |ui| {
            let o = &mut view.overlays;
            ui.checkbox(&mut o.locations, "Locations")
                .on_hover_text("Each location as the robot's footprint on the floor, with an arrow for its heading");
            ui.checkbox(&mut o.relations, "Relations")
                .on_hover_text("Lines from each asset to what asset_object_relations says it holds");
            ui.checkbox(&mut o.reach, "Reach")
                .on_hover_text("From each location, a ring of the stretched arm's length around the shoulder, at the height of the location's assets (an upper bound; IK decides)");
            ui.separator();
            ui.checkbox(&mut o.snap_surfaces, "Snap to surfaces")
                .on_hover_text("A moved object rests on the asset under it (its top, or a container's floor), else on the floor");
            ui.checkbox(&mut o.snap_grid, "Snap to grid (5 cm, 15°)");
        })
        .response
    });
    let mut y = rect.top() + 28.0;
    if let Some(item) = sel.item.clone() {
        if let Some((p, yaw, _)) = model::env_pose(env, &item) {
            let cur = [p[0], p[1], p[2], yaw.to_degrees()];
            let mut v = match &view.numeric {
                Some((it, v)) if *it == item => *v,
                _ => cur,
            };
            let area = egui::Rect::from_min_size(
                egui::pos2(rect.left() + 8.0, y),
                egui::vec2(rect.width().min(780.0) - 16.0, 24.0),
            );
            let mut busy = false;
            let mut touched = false;
            let mut asked_selection: Option<Option<SceneItem>> = None;
            ui.put(area, |ui: &mut egui::Ui| {
                egui::Frame::popup(ui.style())
                    .inner_margin(egui::Margin::symmetric(4, 1))
                    .show(ui, |ui| {
                        ui.horizontal(|ui| {
                            ui.label(egui::RichText::new(item.kind()).color(SELECT));
                            match crate::ui::scene_palette::item_actions(
                                ui,
                                env,
                                &mut view.rename,
                                &item,
                                "viewport",
                            ) {
                                Some(Ok((environment, change, new))) => {
                                    out.push(Command::SetEnvironment {
                                        environment: Box::new(environment),
                                        change,
                                    });
                                    view.sent = Some(core.scene_revision());
                                    asked_selection = Some(new);
                                }
                                Some(Err(e)) => view.refused = Some(e),
                                None => {}
                            }
                            for (i, a) in ["x ", "y ", "z "].into_iter().enumerate() {
                                let r = ui.add(
                                    egui::DragValue::new(&mut v[i])
                                        .speed(0.01)
                                        .max_decimals(3)
                                        .prefix(a)
                                        .suffix(" m"),
                                );
                                busy |= r.dragged() || r.has_focus();
                                touched |= r.changed();
                            }
                            let r = ui.add(
                                egui::DragValue::new(&mut v[3])
                                    .speed(1.0)
                                    .range(-180.0..=180.0)
                                    .max_decimals(1)
                                    .prefix("yaw ")
                                    .suffix("°"),
                            );
                            busy |= r.dragged() || r.has_focus();
                            touched |= r.changed();
                        })
                    })
                    .response
            });
            if let Some(new) = asked_selection {
                sel.item = new;
                view.numeric = None;
            }
            if touched || view.numeric.is_some() {
                if busy {
                    view.numeric = Some((item.clone(), v));
                } else {
                    view.numeric = None;
                    if v != cur {
                        let position = [v[0], v[1], v[2]];
                        let turned = (v[3] - cur[3]).abs() > 1e-9;
                        let things_drop = core.run().map(|r| {
                            let world = r.run.world();
                            let reach = RobotReach::of(world);
                            let things = model::things(world, &r.shown().snapshot, env, &reach);
                            drop_of(&things, position)
                        });
                        let m = Move {
                            item: item.clone(),
                            position,
                            yaw: turned.then(|| v[3].to_radians()),
                            drop: if matches!(item, SceneItem::Instance(_)) {
                                things_drop.flatten()
                            } else {
                                None
                            },
                        };
                        send_move(view, core, &m, out);
                    }
                }
            }
            y += 30.0;
        }
    }
    if let Some((asset, loc)) = view.confirm.clone() {
        let area = egui::Rect::from_min_size(
            egui::pos2(rect.left() + 8.0, y),
            egui::vec2(rect.width().min(520.0) - 16.0, 24.0),
        );
        ui.put(area, |ui: &mut egui::Ui| {
            egui::Frame::popup(ui.style())
                .inner_margin(egui::Margin::symmetric(4, 1))
                .show(ui, |ui| {
                    ui.horizontal(|ui| {
                        let at = env.locations_of_asset(&asset);
                        ui.label(format!("Also relate {asset} to {loc}?"))
                            .on_hover_text(if at.is_empty() {
                                format!("Lists {asset} under {loc} in location_asset_relations")
                            } else {
                                format!("Lists {asset} under {loc} in location_asset_relations, instead of {}", at.join(", "))
                            });
                        if ui.button("Yes").clicked() {
                            view.confirm = None;
                            match edits::relate_to_location(env, &asset, &loc) {
                                Ok((environment, change)) => {
                                    out.push(Command::SetEnvironment { environment: Box::new(environment), change });
                                    view.sent = Some(core.scene_revision());
                                }
                                Err(e) => view.refused = Some(e),
                            }
                        }
                        if ui.button("No").clicked() {
                            view.confirm = None;
                        }
                    })
                })
                .response
        });
        y += 30.0;
    }
    if let Some(e) = view.refused.clone() {
        let area = egui::Rect::from_min_size(
            egui::pos2(rect.left() + 8.0, y),
            egui::vec2(rect.width().min(620.0) - 16.0, 40.0),
        );
        ui.put(area, |ui: &mut egui::Ui| {
            egui::Frame::popup(ui.style())
                .show(ui, |ui| {
                    ui.horizontal_wrapped(|ui| {
                        ui.colored_label(
                            egui::Color32::from_rgb(0xe5, 0x48, 0x48),
                            format!("Refused: {e}"),
                        );
                        if ui.small_button("✖").clicked() {
                            view.refused = None;
                        }
                    })
                })
                .response
        });
    }
    if ui.input(|i| i.key_pressed(egui::Key::Escape))
        && view.drag.is_none()
        && view.numeric.is_none()
    {
        // Escape outside a drag or a typed number drops the question.
        view.confirm = None;
    }
}
