//! The pinhole camera the scene is seen through, and its view and projection matrices (wgpu clip space,
//! depth 0..1).

use nalgebra::{Isometry3, Matrix4, Point3, Vector3};

/// A perspective camera: where it is, what it looks at, and its field of view. The aspect ratio comes from
/// the size of the image being rendered.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye position in world coordinates (metres).
    pub eye: Point3<f32>,
    /// A point the camera looks at.
    pub target: Point3<f32>,
    /// World direction that appears upwards in the image (need not be orthogonal to the view direction).
    pub up: Vector3<f32>,
    /// Vertical field of view in radians.
    pub fovy: f32,
    /// Distance to the near clipping plane in metres.
    pub near: f32,
    /// Distance to the far clipping plane in metres.
    pub far: f32,
}

impl Default for Camera {
    fn default() -> Self {
        Self::look_at(Point3::new(2.5, -2.0, 1.8), Point3::new(0.0, 0.0, 0.6))
    }
}

impl Camera {
    /// A camera at `eye` looking at `target` with world +Z up, a 60 degree vertical field of view and
    /// clipping planes at 0.05 and 100 m. Looking straight up or down, +Y is used as up instead.
    pub fn look_at(eye: Point3<f32>, target: Point3<f32>) -> Self {
        Self {
            eye,
            target,
            up: Vector3::z(),
            fovy: 60f32.to_radians(),
            near: 0.05,
            far: 100.0,
        }
    }

    /// A camera at a ROS-style camera link pose: the link's +X is the viewing direction, +Y is left in the
    /// image and +Z is up (as for a robot's head camera link, not its optical frame).
    pub fn from_pose(pose: &Isometry3<f32>) -> Self {
        let eye = Point3::from(pose.translation.vector);
        let forward = pose.rotation * Vector3::x();
        let up = pose.rotation * Vector3::z();
        Self {
            up,
            ..Self::look_at(eye, eye + forward)
        }
    }

    /// The same camera with vertical field of view `degrees`.
    pub fn with_fovy_degrees(mut self, degrees: f32) -> Self {
        self.fovy = degrees.to_radians();
        self
    }

    /// The same camera with clipping planes at `near` and `far` metres.
    pub fn with_clip(mut self, near: f32, far: f32) -> Self {
        self.near = near;
        self.far = far;
        self
    }

    /// The world-to-view matrix (right-handed, camera looking down its -Z).
    pub fn view_matrix(&self) -> Matrix4<f32> {
        let dir = self.target - self.eye;
        let dir = if dir.norm() > 1e-9 { dir } else { Vector3::x() };
        let mut up = self.up;
        if dir.normalize().cross(&up.normalize()).norm() < 1e-4 {
            up = if dir.normalize().cross(&Vector3::y()).norm() < 1e-4 {
                Vector3::x()
            } else {
                Vector3::y()
            };
        }
        Matrix4::look_at_rh(&self.eye, &(self.eye + dir), &up)
    }

    /// The view-to-clip matrix for wgpu's clip space (x, y in -1..1, depth 0..1) at `aspect` = width/height.
    pub fn projection_matrix(&self, aspect: f32) -> Matrix4<f32> {
        let f = 1.0 / (self.fovy / 2.0).tan();
        let (n, fa) = (self.near, self.far);
        let aspect = if aspect > 0.0 { aspect } else { 1.0 };
        Matrix4::new(
            f / aspect,
            0.0,
            0.0,
            0.0,
            0.0,
            f,
            0.0,
            0.0,
            0.0,
            0.0,
            fa / (n - fa),
            n * fa / (n - fa),
            0.0,
            0.0,
            -1.0,
            0.0,
        )
    }

    /// Projection times view for an image `width` x `height` pixels.
    pub fn view_projection(&self, width: u32, height: u32) -> Matrix4<f32> {
        let aspect = width.max(1) as f32 / height.max(1) as f32;
        self.projection_matrix(aspect) * self.view_matrix()
    }
}
