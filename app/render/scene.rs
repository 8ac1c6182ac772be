//! What to draw: primitives with shapes, transforms and colours, plus the lighting they are drawn under.
//!
//! The world is Z-up (ROS convention) and in metres. Colours are linear RGBA; the shader encodes to sRGB.

use nalgebra::{Isometry3, Matrix4, Vector3};

use super::ids::ObjectId;

/// The shape of one primitive, in its own frame. Every shape is centred on its frame's origin except the
/// flat ones (disc, plane), which lie in the frame's XY plane facing +Z.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// A box with full extents `size` along X, Y, Z.
    Box {
        /// Full extents in metres.
        size: [f32; 3],
    },
    /// A closed cylinder along local Z (URDF convention), spanning `-length/2..length/2`.
    Cylinder {
        /// Radius in metres.
        radius: f32,
        /// Full length along Z in metres.
        length: f32,
    },
    /// A sphere.
    Sphere {
        /// Radius in metres.
        radius: f32,
    },
    /// A capsule along local Z: a cylinder of `length` between the centres of its two hemispherical caps,
    /// so its total length is `length + 2 * radius`.
    Capsule {
        /// Radius of the cylinder and of the caps, in metres.
        radius: f32,
        /// Distance between the cap centres, in metres.
        length: f32,
    },
    /// An open-topped cup, bucket or bin: a thin-walled cylinder along local Z with a bottom and no lid, so
    /// the camera can see into it. It spans `-height/2..height/2`; the opening is at `+height/2`. The inside
    /// is shaded darker than the outside. Add liquid with [`Primitive::liquid_in_cup`].
    Cup {
        /// Outer radius in metres.
        radius: f32,
        /// Outer height in metres.
        height: f32,
    },
    /// A flat disc in the local XY plane facing +Z, visible from above only: liquid surfaces, lids, mats.
    Disc {
        /// Radius in metres.
        radius: f32,
    },
    /// A flat rectangle in the local XY plane facing +Z, visible from above only: floors and table cloths.
    /// With `tile > 0` it is drawn as a checkerboard of `tile`-metre squares in two tones of its colour.
    Plane {
        /// Full extents along X and Y in metres.
        size: [f32; 2],
        /// Checker square size in metres; 0 for a plain surface.
        tile: f32,
    },
}

/// The cup's wall thickness as a fraction of its radius (the mesh is shared by every cup; `CUP_INNER` in
/// shader.wgsl is one minus this).
pub const CUP_WALL_FRACTION: f32 = 0.08;
/// The cup's bottom thickness as a fraction of its height.
pub const CUP_BOTTOM_FRACTION: f32 = 0.08;

impl Shape {
    /// The half extents of the shape's local bounding box, used for contact shading and culling.
    pub fn half_extents(&self) -> [f32; 3] {
        match *self {
            Shape::Box { size } => [size[0] / 2.0, size[1] / 2.0, size[2] / 2.0],
            Shape::Cylinder { radius, length } => [radius, radius, length / 2.0],
            Shape::Sphere { radius } => [radius; 3],
            Shape::Capsule { radius, length } => [radius, radius, length / 2.0 + radius],
            Shape::Cup { radius, height } => [radius, radius, height / 2.0],
            Shape::Disc { radius } => [radius, radius, 0.0],
            Shape::Plane { size, .. } => [size[0] / 2.0, size[1] / 2.0, 0.0],
        }
    }

    /// True for shapes whose footprint is round (cylinders, spheres, cups): their contact shading is round.
    pub fn is_round(&self) -> bool {
        !matches!(self, Shape::Box { .. } | Shape::Plane { .. })
    }
}

/// One thing to draw: a shape placed in the world with a colour.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Primitive {
    /// The shape, in its own frame.
    pub shape: Shape,
    /// Shape frame to world: a rigid pose, optionally with extra scale folded in.
    pub transform: Matrix4<f32>,
    /// Linear RGBA colour. Alpha below 1 draws the primitive translucent, after the opaque ones.
    pub color: [f32; 4],
    /// Draw with the highlight tint and rim so the object the current action targets stands out.
    pub highlight: bool,
    /// Shininess from 0 (matte) to 1 (glossy, e.g. ceramic or liquid).
    pub gloss: f32,
    /// What the id pass writes for this primitive's pixels ([`ObjectId::NONE`] unless tagged).
    pub id: ObjectId,
    /// How the colour is laid over the surface: plain, or as an uneven stain.
    pub pattern: Pattern,
}

/// How a primitive's colour covers its surface.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Pattern {
    /// Evenly, at the colour's alpha.
    #[default]
    Plain,
    /// As a dried stain on a disc: a darker ring near the edge and uneven blotches inside, with the surface
    /// below showing through between them (the colour's alpha is the darkest coverage). The id pass marks
    /// only the pixels the stain visibly covers.
    Stain,
}

impl Primitive {
    /// A matte light-grey primitive at `pose`; set colour and the rest with the `with_*` builders.
    pub fn new(shape: Shape, pose: Isometry3<f32>) -> Self {
        Self {
            shape,
            transform: pose.to_homogeneous(),
            color: [0.7, 0.7, 0.7, 1.0],
            highlight: false,
            gloss: 0.2,
            id: ObjectId::NONE,
            pattern: Pattern::Plain,
        }
    }

    /// The same primitive tagged with `id` for the id pass.
    pub fn with_id(mut self, id: ObjectId) -> Self {
        self.id = id;
        self
    }

    /// The same primitive drawn with `pattern`.
    pub fn with_pattern(mut self, pattern: Pattern) -> Self {
        self.pattern = pattern;
        self
    }

    /// A primitive translated to `(x, y, z)` with no rotation.
    pub fn at(shape: Shape, x: f32, y: f32, z: f32) -> Self {
        Self::new(shape, Isometry3::translation(x, y, z))
    }

    /// The same primitive with linear RGBA colour `color`.
    pub fn with_color(mut self, color: [f32; 4]) -> Self {
        self.color = color;
        self
    }

    /// The same primitive with linear RGB colour `rgb`, opaque.
    pub fn with_rgb(self, r: f32, g: f32, b: f32) -> Self {
        self.with_color([r, g, b, 1.0])
    }

    /// The same primitive with shininess `gloss` (0 matte .. 1 glossy).
    pub fn with_gloss(mut self, gloss: f32) -> Self {
        self.gloss = gloss;
        self
    }

    /// The same primitive with its highlight flag set to `on`.
    pub fn highlighted(mut self, on: bool) -> Self {
        self.highlight = on;
        self
    }

    /// A liquid surface for a cup drawn with `cup_pose` and `Shape::Cup { radius, height }`: a disc just
    /// inside the wall at `fill` (0 = the inner bottom, 1 = the rim), coloured `color`, glossy. In a tilted
    /// cup the surface stays level, as liquid does: the ellipse where a horizontal plane through the cup's
    /// axis at `fill` cuts the inner wall (moved along the axis as far as needed to stay between the bottom
    /// and the rim). Tilted further than 60 degrees, or when the ellipse cannot fit, it is drawn across the
    /// cup instead.
    pub fn liquid_in_cup(
        cup_pose: Isometry3<f32>,
        radius: f32,
        height: f32,
        fill: f32,
        color: [f32; 4],
    ) -> Self {
        let inner_radius = radius * (1.0 - CUP_WALL_FRACTION) * 0.995;
        let bottom = -height / 2.0 + height * CUP_BOTTOM_FRACTION;
        let z = bottom + (height / 2.0 - bottom) * fill.clamp(0.0, 1.0);
        let z = z.max(bottom + 0.0005);
        let disc = Shape::Disc {
            radius: inner_radius,
        };
        let across = Self::new(disc, cup_pose * Isometry3::translation(0.0, 0.0, z))
            .with_color(color)
            .with_gloss(0.8);
        let axis = cup_pose.rotation * Vector3::z();
        let cos = axis.z;
        if !(0.5..0.9999).contains(&cos) {
            return across;
        }
        // The level ellipse reaches `inner_radius * tan` up and down the axis from its centre.
        let reach = inner_radius * (1.0 - cos * cos).sqrt() / cos;
        let (lo, hi) = (bottom + 0.0005 + reach, height / 2.0 - reach);
        if lo > hi {
            return across;
        }
        let centre = cup_pose * nalgebra::Point3::new(0.0, 0.0, z.clamp(lo, hi));
        let yaw = axis.y.atan2(axis.x);
        let mut level = across;
        level.transform = Matrix4::new_translation(&centre.coords)
            * Matrix4::from_euler_angles(0.0, 0.0, yaw)
            * Matrix4::new_nonuniform_scaling(&Vector3::new(1.0 / cos, 1.0, 1.0));
        level
    }

    /// A dried stain on the inner bottom of a cup drawn with `cup_pose` and `Shape::Cup { radius, height }`:
    /// a [`Pattern::Stain`] disc just above the bottom, coloured `color` (its alpha is the densest
    /// coverage), matte.
    pub fn stain_in_cup(
        cup_pose: Isometry3<f32>,
        radius: f32,
        height: f32,
        color: [f32; 4],
    ) -> Self {
        let inner_radius = radius * (1.0 - CUP_WALL_FRACTION) * 0.995;
        let bottom = -height / 2.0 + height * CUP_BOTTOM_FRACTION;
        let pose = cup_pose * Isometry3::translation(0.0, 0.0, bottom + 0.0008);
        Self::new(
            Shape::Disc {
                radius: inner_radius,
            },
            pose,
        )
        .with_color(color)
        .with_gloss(0.3)
        .with_pattern(Pattern::Stain)
    }
}

/// The light the scene is drawn under: a sun (directional light) plus hemisphere ambient, and the
/// background gradient behind everything. All colours linear RGB, pre-multiplied by intensity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lighting {
    /// Direction from the scene towards the sun (need not be normalised).
    pub sun_direction: [f32; 3],
    /// Sun colour times intensity.
    pub sun_color: [f32; 3],
    /// Ambient light arriving from above (surfaces facing +Z).
    pub sky_ambient: [f32; 3],
    /// Ambient light arriving from below (surfaces facing -Z).
    pub ground_ambient: [f32; 3],
    /// Background colour straight up.
    pub zenith_color: [f32; 3],
    /// Background colour at the horizon.
    pub horizon_color: [f32; 3],
    /// Background colour below the horizon (beyond the floor).
    pub nadir_color: [f32; 3],
    /// Tint added to highlighted primitives, times strength.
    pub highlight_color: [f32; 3],
    /// Strength of the soft darkening on upward-facing surfaces under and around objects (0 turns it off).
    pub contact_shading: f32,
    /// Whether opaque primitives cast sun shadows (a shadow map of [`super::SHADOW_MAP_SIZE`] texels
    /// fitted around them).
    pub shadows: bool,
}

impl Default for Lighting {
    fn default() -> Self {
        Self {
            sun_direction: [0.45, 0.3, 0.85],
            sun_color: [1.05, 1.0, 0.92],
            sky_ambient: [0.34, 0.36, 0.42],
            ground_ambient: [0.17, 0.16, 0.15],
            zenith_color: [0.42, 0.52, 0.68],
            horizon_color: [0.78, 0.8, 0.82],
            nadir_color: [0.3, 0.29, 0.28],
            highlight_color: [1.0, 0.5, 0.04],
            contact_shading: 0.7,
            shadows: true,
        }
    }
}

/// Everything to draw in one frame: primitives and lighting.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RenderScene {
    /// The primitives, in any order (depth testing sorts out occlusion; translucent ones are sorted).
    pub primitives: Vec<Primitive>,
    /// Sun, ambient and background.
    pub lighting: Lighting,
}

impl RenderScene {
    /// An empty scene with the default lighting.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a primitive and returns the scene, for building scenes in one expression.
    pub fn with(mut self, primitive: Primitive) -> Self {
        self.primitives.push(primitive);
        self
    }

    /// Adds a primitive.
    pub fn push(&mut self, primitive: Primitive) {
        self.primitives.push(primitive);
    }

    /// Adds a checkered floor of `size` x `size` metres at z = 0 centred on the origin.
    pub fn with_floor(self, size: f32, tile: f32, color: [f32; 3]) -> Self {
        self.with(
            Primitive::at(
                Shape::Plane {
                    size: [size, size],
                    tile,
                },
                0.0,
                0.0,
                0.0,
            )
            .with_rgb(color[0], color[1], color[2])
            .with_gloss(0.1),
        )
    }
}

/// The world-space axis-aligned bounds of a primitive: `(min, max)`.
pub(crate) fn world_bounds(p: &Primitive) -> (Vector3<f32>, Vector3<f32>) {
    let h = p.shape.half_extents();
    let mut lo = Vector3::repeat(f32::INFINITY);
    let mut hi = Vector3::repeat(f32::NEG_INFINITY);
    for i in 0..8 {
        let corner = nalgebra::Point3::new(
            if i & 1 == 0 { -h[0] } else { h[0] },
            if i & 2 == 0 { -h[1] } else { h[1] },
            if i & 4 == 0 { -h[2] } else { h[2] },
        );
        let w = p.transform.transform_point(&corner).coords;
        lo = lo.inf(&w);
        hi = hi.sup(&w);
    }
    (lo, hi)
}
