//! Turns a [`RenderScene`] and [`Camera`] into GPU-ready data: per-instance records batched by unit mesh,
//! and the per-frame uniform block. Pure CPU work, no wgpu calls.

use bytemuck::{Pod, Zeroable};
use nalgebra::{Matrix3, Matrix4, Point3, Vector3};

use super::camera::Camera;
use super::mesh::MeshKind;
use super::scene::{world_bounds, Pattern, Primitive, RenderScene, Shape};
use super::shadow::SHADOW_MAP_SIZE;

/// How many objects the contact shading considers; further ones cast no contact shade.
pub const MAX_OCCLUDERS: usize = 64;

/// One drawn instance of a unit mesh, as the vertex shader reads it (per-instance vertex attributes).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub(crate) struct Instance {
    /// Unit mesh to world, column-major.
    pub model: [[f32; 4]; 4],
    /// Inverse transpose of the model matrix's upper 3x3, as three padded columns.
    pub normal: [[f32; 4]; 3],
    /// Linear RGBA colour.
    pub color: [f32; 4],
    /// x: highlight 0/1, y: gloss, z: checker tile size (0 = none), w: for cups only (0 otherwise), the
    /// exponent applied to the baked occlusion (deeper cups are darker inside); it also turns on the sun
    /// shadow of the cup's wall on its inside.
    pub params: [f32; 4],
    /// x: the packed [`super::ObjectId`] the id pass writes (exact in f32 below 2^24), y: the pattern
    /// (0 plain, 1 stain), zw: unused.
    pub extra: [f32; 4],
}

/// The per-frame uniform block; the layout matches `Globals` in shader.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct Globals {
    pub view_proj: [[f32; 4]; 4],
    pub inv_view_proj: [[f32; 4]; 4],
    /// World to the sun's shadow map clip space.
    pub light_view_proj: [[f32; 4]; 4],
    /// x: 1 when shadows are on, y: one shadow texel in metres, z: one texel in map UV, w: unused.
    pub shadow: [f32; 4],
    /// xyz: eye position; w: 1 to encode linear to sRGB in the shader, 0 when the target does it.
    pub eye: [f32; 4],
    /// xyz: unit direction towards the sun.
    pub sun_dir: [f32; 4],
    pub sun_color: [f32; 4],
    pub sky_ambient: [f32; 4],
    pub ground_ambient: [f32; 4],
    pub zenith: [f32; 4],
    pub horizon: [f32; 4],
    pub nadir: [f32; 4],
    pub highlight: [f32; 4],
    /// x: number of occluders, y: contact shading strength, zw: highlight outline width in NDC x and y.
    pub counts: [f32; 4],
    /// Two entries per occluder: (min xyz, roundness), (max xyz, 0).
    pub occluders: [[f32; 4]; 2 * MAX_OCCLUDERS],
}

/// A run of instances drawn with one mesh in one draw call.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Batch {
    pub mesh: MeshKind,
    /// Index of the first instance in [`FrameData::instances`].
    pub first: u32,
    pub count: u32,
}

/// Everything one frame uploads and draws.
pub(crate) struct FrameData {
    pub globals: Globals,
    pub instances: Vec<Instance>,
    /// Opaque batches, one per mesh kind in use.
    pub opaque: Vec<Batch>,
    /// Translucent instances back to front, one per batch.
    pub translucent: Vec<Batch>,
    /// Copies of the highlighted opaque instances, drawn again as an outline.
    pub outline: Vec<Batch>,
    /// Whether the shadow pass draws the opaque batches (something casts and shadows are on).
    pub shadows: bool,
}

/// Packs `scene` as seen by `camera` into an image `size` pixels; `encode_srgb` is false when the target
/// format is an sRGB one that encodes on write.
pub(crate) fn build(
    scene: &RenderScene,
    camera: &Camera,
    size: (u32, u32),
    encode_srgb: bool,
) -> FrameData {
    let view_proj = camera.view_projection(size.0, size.1);
    let view = camera.view_matrix();
    let mut by_mesh: Vec<Vec<Instance>> = vec![Vec::new(); MeshKind::ALL.len()];
    let mut outlined: Vec<Vec<Instance>> = vec![Vec::new(); MeshKind::ALL.len()];
    let mut translucent: Vec<(f32, MeshKind, Instance)> = Vec::new();
    for p in &scene.primitives {
        let depth = -(view * p.transform.column(3)).z;
        for (mesh, local) in pieces(&p.shape) {
            let inst = instance(p, &(p.transform * local));
            if p.color[3] < 0.999 || p.pattern != Pattern::Plain {
                translucent.push((depth, mesh, inst));
            } else {
                by_mesh[mesh_slot(mesh)].push(inst);
                if p.highlight {
                    outlined[mesh_slot(mesh)].push(inst);
                }
            }
        }
    }
    let mut instances = Vec::new();
    let opaque = append_batches(&mut instances, by_mesh);
    let outline = append_batches(&mut instances, outlined);
    translucent.sort_by(|a, b| b.0.total_cmp(&a.0));
    let translucent = translucent
        .into_iter()
        .map(|(_, mesh, inst)| {
            instances.push(inst);
            Batch {
                mesh,
                first: instances.len() as u32 - 1,
                count: 1,
            }
        })
        .collect();
    let mut globals = globals(scene, camera, view_proj, encode_srgb);
    // Outline width: about 3 pixels at 480 lines, in NDC units per axis.
    let outline_px = (size.1 as f32 * 0.0065).max(1.5);
    globals.counts[2] = 2.0 * outline_px / size.0.max(1) as f32;
    globals.counts[3] = 2.0 * outline_px / size.1.max(1) as f32;
    let [sx, sy, sz, _] = globals.sun_dir;
    let light = scene
        .lighting
        .shadows
        .then(|| sun_view_projection(scene, Vector3::new(sx, sy, sz)))
        .flatten();
    if let Some((light_view_proj, texel)) = light {
        globals.light_view_proj = light_view_proj.into();
        globals.shadow = [1.0, texel, 1.0 / SHADOW_MAP_SIZE as f32, 0.0];
    }
    FrameData {
        globals,
        instances,
        opaque,
        translucent,
        outline,
        shadows: light.is_some(),
    }
}

/// The unit meshes a shape is drawn with, each with its unit-to-shape-frame matrix.
fn pieces(shape: &Shape) -> Vec<(MeshKind, Matrix4<f32>)> {
    let scale = |x: f32, y: f32, z: f32| Matrix4::new_nonuniform_scaling(&Vector3::new(x, y, z));
    match *shape {
        Shape::Box { size } => vec![(MeshKind::Cube, scale(size[0], size[1], size[2]))],
        Shape::Cylinder { radius, length } => {
            vec![(MeshKind::Cylinder, scale(radius, radius, length))]
        }
        Shape::Sphere { radius } => vec![(MeshKind::Sphere, scale(radius, radius, radius))],
        Shape::Capsule { radius, length } => {
            let cap = |z: f32| {
                Matrix4::new_translation(&Vector3::new(0.0, 0.0, z)) * scale(radius, radius, radius)
            };
            vec![
                (MeshKind::Cylinder, scale(radius, radius, length)),
                (MeshKind::Sphere, cap(length / 2.0)),
                (MeshKind::Sphere, cap(-length / 2.0)),
            ]
        }
        Shape::Cup { radius, height } => vec![(MeshKind::Cup, scale(radius, radius, height))],
        Shape::Disc { radius } => vec![(MeshKind::Disc, scale(radius, radius, 1.0))],
        Shape::Plane { size, .. } => vec![(MeshKind::Plane, scale(size[0], size[1], 1.0))],
    }
}

/// Appends each mesh's instances to `instances` and returns one batch per non-empty mesh.
fn append_batches(instances: &mut Vec<Instance>, by_mesh: Vec<Vec<Instance>>) -> Vec<Batch> {
    let mut batches = Vec::new();
    for (slot, list) in by_mesh.into_iter().enumerate() {
        if !list.is_empty() {
            batches.push(Batch {
                mesh: MeshKind::ALL[slot],
                first: instances.len() as u32,
                count: list.len() as u32,
            });
            instances.extend(list);
        }
    }
    batches
}

/// The sun's orthographic view-projection around every opaque shadow caster (floors receive but do not
/// set the extent: a shadow's light-space footprint is its caster's), and one shadow texel in metres.
/// `None` when nothing casts.
fn sun_view_projection(scene: &RenderScene, sun: Vector3<f32>) -> Option<(Matrix4<f32>, f32)> {
    let mut lo = Vector3::repeat(f32::INFINITY);
    let mut hi = Vector3::repeat(f32::NEG_INFINITY);
    for p in &scene.primitives {
        if p.color[3] >= 0.999 && !matches!(p.shape, Shape::Plane { .. }) {
            let (a, b) = world_bounds(p);
            lo = lo.inf(&a);
            hi = hi.sup(&b);
        }
    }
    if lo.x > hi.x {
        return None;
    }
    let centre = Point3::from((lo + hi) / 2.0);
    let radius = ((hi - lo).norm() / 2.0).max(0.05);
    let eye = centre + sun * (2.0 * radius);
    let up = if sun.cross(&Vector3::z()).norm() < 1e-3 {
        Vector3::y()
    } else {
        Vector3::z()
    };
    let view = Matrix4::look_at_rh(&eye, &centre, &up);
    // Casters lie within `radius` of the centre; receivers (a floor far below) may lie much further along
    // the light, so the far plane is generous (depth is linear in an orthographic map).
    let (near, far) = (radius * 0.5, radius * 12.0 + 50.0);
    #[rustfmt::skip]
    let ortho = Matrix4::new(
        1.0 / radius, 0.0, 0.0, 0.0,
        0.0, 1.0 / radius, 0.0, 0.0,
        0.0, 0.0, 1.0 / (near - far), near / (near - far),
        0.0, 0.0, 0.0, 1.0,
    );
    Some((ortho * view, 2.0 * radius / SHADOW_MAP_SIZE as f32))
}

fn mesh_slot(mesh: MeshKind) -> usize {
    MeshKind::ALL.iter().position(|m| *m == mesh).unwrap_or(0)
}

fn instance(p: &Primitive, model: &Matrix4<f32>) -> Instance {
    let linear: Matrix3<f32> = model.fixed_view::<3, 3>(0, 0).into_owned();
    let normal = linear
        .try_inverse()
        .map(|m| m.transpose())
        .unwrap_or_else(Matrix3::identity);
    let col3 = |i: usize| [normal[(0, i)], normal[(1, i)], normal[(2, i)], 0.0];
    let tile = match p.shape {
        Shape::Plane { tile, .. } => tile.max(0.0),
        _ => 0.0,
    };
    let cavity = match p.shape {
        Shape::Cup { radius, height } if radius > 0.0 => (height / (2.0 * radius)).clamp(0.6, 2.5),
        _ => 0.0,
    };
    Instance {
        model: (*model).into(),
        normal: [col3(0), col3(1), col3(2)],
        color: p.color,
        params: [
            if p.highlight { 1.0 } else { 0.0 },
            p.gloss.clamp(0.0, 1.0),
            tile,
            cavity,
        ],
        extra: [
            p.id.raw() as f32,
            match p.pattern {
                Pattern::Plain => 0.0,
                Pattern::Stain => 1.0,
            },
            0.0,
            0.0,
        ],
    }
}

fn globals(
    scene: &RenderScene,
    camera: &Camera,
    view_proj: Matrix4<f32>,
    encode_srgb: bool,
) -> Globals {
    let l = &scene.lighting;
    let v4 = |c: [f32; 3]| [c[0], c[1], c[2], 1.0];
    let sun = Vector3::from(l.sun_direction);
    let sun = if sun.norm() > 1e-6 {
        sun.normalize()
    } else {
        Vector3::z()
    };
    let mut occluders = [[0.0f32; 4]; 2 * MAX_OCCLUDERS];
    let mut count = 0;
    for p in &scene.primitives {
        if count == MAX_OCCLUDERS {
            break;
        }
        if matches!(p.shape, Shape::Plane { .. } | Shape::Disc { .. }) {
            continue;
        }
        let (lo, hi) = world_bounds(p);
        let round = if p.shape.is_round() { 1.0 } else { 0.0 };
        occluders[2 * count] = [lo.x, lo.y, lo.z, round];
        occluders[2 * count + 1] = [hi.x, hi.y, hi.z, 0.0];
        count += 1;
    }
    Globals {
        view_proj: view_proj.into(),
        inv_view_proj: view_proj
            .try_inverse()
            .unwrap_or_else(Matrix4::identity)
            .into(),
        light_view_proj: Matrix4::identity().into(),
        shadow: [0.0; 4],
        eye: [
            camera.eye.x,
            camera.eye.y,
            camera.eye.z,
            if encode_srgb { 1.0 } else { 0.0 },
        ],
        sun_dir: [sun.x, sun.y, sun.z, 0.0],
        sun_color: v4(l.sun_color),
        sky_ambient: v4(l.sky_ambient),
        ground_ambient: v4(l.ground_ambient),
        zenith: v4(l.zenith_color),
        horizon: v4(l.horizon_color),
        nadir: v4(l.nadir_color),
        highlight: v4(l.highlight_color),
        counts: [count as f32, l.contact_shading.max(0.0), 0.0, 0.0],
        occluders,
    }
}
