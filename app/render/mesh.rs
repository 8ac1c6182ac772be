//! CPU geometry of the unit shapes every primitive is drawn from (scaled by its instance transform).
//!
//! Each mesh is built once per renderer. Triangles face outwards (counter-clockwise seen from the side the
//! vertex normals point to); [`MeshData::push_triangle`] orients them from the normals, so winding cannot go
//! wrong by hand.

use bytemuck::{Pod, Zeroable};
use std::f32::consts::TAU;

use super::scene::{CUP_BOTTOM_FRACTION, CUP_WALL_FRACTION};

/// Segments around the circumference of round meshes.
const SEGMENTS: u32 = 48;
/// Latitude bands of the sphere.
const STACKS: u32 = 24;

/// One vertex as the vertex shader reads it.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct Vertex {
    /// Position in the unit shape's frame.
    pub position: [f32; 3],
    /// Unit normal in the same frame.
    pub normal: [f32; 3],
    /// Baked ambient occlusion, 1 = open: darkens the inside of cups.
    pub occlusion: f32,
}

/// The unit meshes; [`super::Shape`]s map onto these with a scale.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MeshKind {
    /// Cube spanning -0.5..0.5 on each axis.
    Cube,
    /// Closed cylinder of radius 1 along Z, spanning -0.5..0.5.
    Cylinder,
    /// Sphere of radius 1.
    Sphere,
    /// Open cup of radius 1 along Z, spanning -0.5..0.5, open at +Z.
    Cup,
    /// Disc of radius 1 at z = 0 facing +Z.
    Disc,
    /// Square spanning -0.5..0.5 in X and Y at z = 0 facing +Z.
    Plane,
}

impl MeshKind {
    /// Every mesh kind, in the order the renderer draws them.
    pub const ALL: [MeshKind; 6] = [
        MeshKind::Plane,
        MeshKind::Cube,
        MeshKind::Cylinder,
        MeshKind::Sphere,
        MeshKind::Cup,
        MeshKind::Disc,
    ];
}

/// An indexed triangle list.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshData {
    /// The vertices.
    pub vertices: Vec<Vertex>,
    /// Three indices per triangle.
    pub indices: Vec<u32>,
}

impl MeshData {
    /// Appends a vertex and returns its index.
    pub fn push_vertex(&mut self, position: [f32; 3], normal: [f32; 3], occlusion: f32) -> u32 {
        self.vertices.push(Vertex {
            position,
            normal,
            occlusion,
        });
        (self.vertices.len() - 1) as u32
    }

    /// Appends a triangle, wound so it faces the way its vertex normals point. Degenerate ones are dropped.
    pub fn push_triangle(&mut self, a: u32, b: u32, c: u32) {
        let [pa, pb, pc] = [a, b, c].map(|i| self.vertices[i as usize].position);
        let n = cross(sub(pb, pa), sub(pc, pa));
        if dot(n, n) < 1e-14 {
            return;
        }
        let want = [a, b, c]
            .map(|i| self.vertices[i as usize].normal)
            .into_iter()
            .fold([0.0; 3], add);
        if dot(n, want) >= 0.0 {
            self.indices.extend([a, b, c]);
        } else {
            self.indices.extend([a, c, b]);
        }
    }

    /// Appends the quad `a b c d` (in order around its edge) as two triangles.
    pub fn push_quad(&mut self, a: u32, b: u32, c: u32, d: u32) {
        self.push_triangle(a, b, c);
        self.push_triangle(a, c, d);
    }

    /// Appends a band of revolution around Z from ring `(r0, z0)` to ring `(r1, z1)`. Normals are
    /// `(nr cos, nr sin, nz)` at each ring, occlusion `ao0`/`ao1`.
    fn push_band(&mut self, from: Ring, to: Ring) {
        let start = self.vertices.len() as u32;
        for i in 0..=SEGMENTS {
            let (s, c) = (TAU * i as f32 / SEGMENTS as f32).sin_cos();
            for ring in [from, to] {
                self.push_vertex(
                    [ring.r * c, ring.r * s, ring.z],
                    [ring.nr * c, ring.nr * s, ring.nz],
                    ring.ao,
                );
            }
        }
        for i in 0..SEGMENTS {
            let k = start + 2 * i;
            self.push_quad(k, k + 2, k + 3, k + 1);
        }
    }

    /// Appends a flat disc of radius `r` at height `z` facing `+Z` (`up`) or `-Z`, with occlusion `ao_centre`
    /// at the centre and `ao_edge` at the rim.
    fn push_disc(&mut self, r: f32, z: f32, up: bool, ao_centre: f32, ao_edge: f32) {
        let nz = if up { 1.0 } else { -1.0 };
        self.push_band(
            Ring::flat(0.0, z, nz, ao_centre),
            Ring::flat(r, z, nz, ao_edge),
        );
    }
}

/// One ring of a surface of revolution: radius, height, normal components and occlusion.
#[derive(Clone, Copy)]
struct Ring {
    r: f32,
    z: f32,
    nr: f32,
    nz: f32,
    ao: f32,
}

impl Ring {
    fn flat(r: f32, z: f32, nz: f32, ao: f32) -> Self {
        Self {
            r,
            z,
            nr: 0.0,
            nz,
            ao,
        }
    }

    fn side(r: f32, z: f32, nr: f32, ao: f32) -> Self {
        Self {
            r,
            z,
            nr,
            nz: 0.0,
            ao,
        }
    }
}

/// Builds the unit mesh of `kind`.
pub fn unit_mesh(kind: MeshKind) -> MeshData {
    let mut m = MeshData::default();
    match kind {
        MeshKind::Cube => cube(&mut m),
        MeshKind::Cylinder => {
            m.push_band(
                Ring::side(1.0, -0.5, 1.0, 1.0),
                Ring::side(1.0, 0.5, 1.0, 1.0),
            );
            m.push_disc(1.0, 0.5, true, 1.0, 1.0);
            m.push_disc(1.0, -0.5, false, 1.0, 1.0);
        }
        MeshKind::Sphere => {
            for j in 0..STACKS {
                let ring = |j: u32| {
                    let (s, c) = (std::f32::consts::PI * j as f32 / STACKS as f32).sin_cos();
                    Ring {
                        r: s,
                        z: -c,
                        nr: s,
                        nz: -c,
                        ao: 1.0,
                    }
                };
                m.push_band(ring(j), ring(j + 1));
            }
        }
        MeshKind::Cup => cup(&mut m),
        MeshKind::Disc => m.push_disc(1.0, 0.0, true, 1.0, 1.0),
        MeshKind::Plane => {
            let n = [0.0, 0.0, 1.0];
            let a = m.push_vertex([-0.5, -0.5, 0.0], n, 1.0);
            let b = m.push_vertex([0.5, -0.5, 0.0], n, 1.0);
            let c = m.push_vertex([0.5, 0.5, 0.0], n, 1.0);
            let d = m.push_vertex([-0.5, 0.5, 0.0], n, 1.0);
            m.push_quad(a, b, c, d);
        }
    }
    m
}

/// The unit cube: six faces of four vertices each, flat normals.
fn cube(m: &mut MeshData) {
    for axis in 0..3 {
        for sign in [-1.0f32, 1.0] {
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            let mut normal = [0.0; 3];
            normal[axis] = sign;
            let corner = |a: f32, b: f32| {
                let mut p = [0.0; 3];
                p[axis] = 0.5 * sign;
                p[u] = a;
                p[v] = b;
                p
            };
            let i = [(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)]
                .map(|(a, b)| m.push_vertex(corner(a, b), normal, 1.0));
            m.push_quad(i[0], i[1], i[2], i[3]);
        }
    }
}

/// The unit cup: outer wall, rim, inner wall and inner bottom (both darker towards the bottom), outer base.
fn cup(m: &mut MeshData) {
    let inner = 1.0 - CUP_WALL_FRACTION;
    let floor = -0.5 + CUP_BOTTOM_FRACTION;
    let (ao_top, ao_bottom) = (0.8, 0.55);
    m.push_band(
        Ring::side(1.0, -0.5, 1.0, 1.0),
        Ring::side(1.0, 0.5, 1.0, 1.0),
    );
    m.push_band(
        Ring::flat(inner, 0.5, 1.0, 0.95),
        Ring::flat(1.0, 0.5, 1.0, 1.0),
    );
    m.push_band(
        Ring::side(inner, 0.5, -1.0, ao_top),
        Ring::side(inner, floor, -1.0, ao_bottom),
    );
    m.push_disc(inner, floor, true, 0.62, ao_bottom);
    m.push_disc(1.0, -0.5, false, 1.0, 1.0);
}

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn add(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
