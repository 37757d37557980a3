//! A pinhole camera with square pixels and an OpenGL-style frame: the camera
//! looks along its -z axis, y is up and x is right. Pixel `(u, v)` counts
//! columns from the left and rows from the top; pixel centres sit at `+0.5`.

use glam::{Mat3, Quat, Vec3};
use parry3d::math::Pose;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// The largest image side this crate accepts, in pixels.
pub const MAX_IMAGE_SIDE_PX: u32 = 16_384;

/// A pinhole depth camera.
///
/// The fields are public; a camera built by hand is checked by
/// [`Camera::validate`], and functions that take a camera document what they
/// do with an invalid one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Vertical field of view in radians, in `(0, pi)`.
    pub fov_y_rad: f32,
    /// The camera's pose: maps camera-frame points to world-frame points.
    pub world_from_camera: Pose,
}

impl Camera {
    /// A camera at `world_from_camera` with the given intrinsics, checked.
    ///
    /// # Errors
    /// [`Error::InvalidCamera`] if the size or field of view cannot form an
    /// image (see [`Camera::validate`]).
    pub fn new(width: u32, height: u32, fov_y_rad: f32, world_from_camera: Pose) -> Result<Self> {
        let camera = Self {
            width,
            height,
            fov_y_rad,
            world_from_camera,
        };
        camera.validate()?;
        Ok(camera)
    }

    /// A camera at `eye_world` looking at `target_world`, with `up_world`
    /// projecting to the image's up direction.
    ///
    /// # Errors
    /// [`Error::InvalidCamera`] if the eye is on the target, `up_world` is
    /// parallel to the viewing direction, or the intrinsics are invalid.
    pub fn look_at(
        eye_world: Vec3,
        target_world: Vec3,
        up_world: Vec3,
        width: u32,
        height: u32,
        fov_y_rad: f32,
    ) -> Result<Self> {
        // The camera looks along -z, so +z points from the target to the eye.
        let z_axis = (eye_world - target_world).normalize_or_zero();
        let x_axis = up_world.cross(z_axis).normalize_or_zero();
        if z_axis == Vec3::ZERO || x_axis == Vec3::ZERO || !eye_world.is_finite() {
            return Err(Error::InvalidCamera(format!(
                "look_at eye {eye_world} target {target_world} up {up_world} is degenerate"
            )));
        }
        let y_axis = z_axis.cross(x_axis);
        let rotation = Quat::from_mat3(&Mat3::from_cols(x_axis, y_axis, z_axis)).normalize();
        Self::new(
            width,
            height,
            fov_y_rad,
            Pose::from_parts(eye_world, rotation),
        )
    }

    /// Checks that the camera can form an image: both sides in
    /// `1..=MAX_IMAGE_SIDE_PX`, a finite field of view in `(0, pi)` and a
    /// finite pose.
    ///
    /// # Errors
    /// [`Error::InvalidCamera`] naming what is wrong.
    pub fn validate(&self) -> Result<()> {
        if self.width == 0
            || self.height == 0
            || self.width > MAX_IMAGE_SIDE_PX
            || self.height > MAX_IMAGE_SIDE_PX
        {
            return Err(Error::InvalidCamera(format!(
                "image size {}x{} outside 1..={MAX_IMAGE_SIDE_PX}",
                self.width, self.height
            )));
        }
        if !(self.fov_y_rad.is_finite()
            && self.fov_y_rad > 0.0
            && self.fov_y_rad < std::f32::consts::PI)
        {
            return Err(Error::InvalidCamera(format!(
                "fov_y_rad {} outside (0, pi)",
                self.fov_y_rad
            )));
        }
        if !self.world_from_camera.is_finite() {
            return Err(Error::InvalidCamera("pose is not finite".to_owned()));
        }
        Ok(())
    }

    /// Whether [`Camera::validate`] passes.
    #[must_use]
    pub fn is_valid(&self) -> bool {
        self.validate().is_ok()
    }

    /// The focal length in pixels: `(height / 2) / tan(fov_y / 2)`.
    #[must_use]
    pub fn focal_px(&self) -> f32 {
        0.5 * self.height as f32 / (0.5 * self.fov_y_rad).tan()
    }

    /// The principal point `(cx, cy)` in pixels: the image centre.
    #[must_use]
    pub fn principal_point_px(&self) -> (f32, f32) {
        (0.5 * self.width as f32, 0.5 * self.height as f32)
    }

    /// The camera-frame ray direction through the centre of pixel
    /// `(u, v)` (column, row). Its z is -1, so the time of impact along it is
    /// the z-depth in metres.
    #[must_use]
    pub fn pixel_ray_camera(&self, u: u32, v: u32) -> Vec3 {
        self.image_point_ray_camera(u as f32 + 0.5, v as f32 + 0.5)
    }

    /// The camera-frame ray direction (z = -1) through the continuous image
    /// point `(u_px, v_px)`; pixel `(i, j)` covers `[i, i+1) x [j, j+1)`.
    #[must_use]
    pub fn image_point_ray_camera(&self, u_px: f32, v_px: f32) -> Vec3 {
        let f = self.focal_px();
        let (cx, cy) = self.principal_point_px();
        Vec3::new((u_px - cx) / f, -(v_px - cy) / f, -1.0)
    }

    /// The world-frame ray direction through the centre of pixel `(u, v)`:
    /// the camera ray rotated into the world; its length is the factor from
    /// z-depth to distance.
    #[must_use]
    pub fn pixel_ray_world(&self, u: u32, v: u32) -> Vec3 {
        self.world_from_camera
            .transform_vector(self.pixel_ray_camera(u, v))
    }

    /// The camera position in the world.
    #[must_use]
    pub fn eye_world(&self) -> Vec3 {
        self.world_from_camera.translation
    }

    /// Projects a world point to the continuous image point `(u_px, v_px)`
    /// and its z-depth in metres. `None` if the point is not in front of the
    /// camera; a point in front but outside the image still projects (its
    /// `u_px`/`v_px` lie outside `0..width` / `0..height`).
    #[must_use]
    pub fn project(&self, point_world: Vec3) -> Option<(f32, f32, f32)> {
        let p = self.world_from_camera.inverse_transform_point(point_world);
        self.project_camera(p)
    }

    /// Like [`Camera::project`] for a point already in the camera frame.
    #[must_use]
    pub fn project_camera(&self, point_camera: Vec3) -> Option<(f32, f32, f32)> {
        let depth_m = -point_camera.z;
        if depth_m.is_nan() || depth_m <= 0.0 {
            return None;
        }
        let f = self.focal_px();
        let (cx, cy) = self.principal_point_px();
        Some((
            cx + f * point_camera.x / depth_m,
            cy - f * point_camera.y / depth_m,
            depth_m,
        ))
    }

    /// The pixel `(u, v)` that contains a continuous image point, if inside
    /// the image.
    #[must_use]
    pub fn pixel_of(&self, u_px: f32, v_px: f32) -> Option<(u32, u32)> {
        if u_px >= 0.0 && v_px >= 0.0 && u_px < self.width as f32 && v_px < self.height as f32 {
            Some((u_px as u32, v_px as u32))
        } else {
            None
        }
    }
}

/// The serde-facing camera intrinsics (degrees, for people writing TOML).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraConfig {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Vertical field of view in degrees.
    pub fov_y_deg: f32,
}

impl Default for CameraConfig {
    /// 128x128 pixels, 60 degrees vertical field of view.
    fn default() -> Self {
        Self {
            width: 128,
            height: 128,
            fov_y_deg: 60.0,
        }
    }
}

impl CameraConfig {
    /// The vertical field of view in radians.
    #[must_use]
    pub fn fov_y_rad(&self) -> f32 {
        self.fov_y_deg.to_radians()
    }

    /// A camera with these intrinsics at `world_from_camera`.
    ///
    /// # Errors
    /// [`Error::InvalidCamera`] if the intrinsics cannot form an image.
    pub fn camera(&self, world_from_camera: Pose) -> Result<Camera> {
        Camera::new(self.width, self.height, self.fov_y_rad(), world_from_camera)
    }

    /// Checks the intrinsics as [`Camera::validate`] would.
    ///
    /// # Errors
    /// [`Error::InvalidCamera`] naming what is wrong.
    pub fn validate(&self) -> Result<()> {
        self.camera(Pose::IDENTITY).map(|_| ())
    }
}
