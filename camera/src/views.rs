//! The paper's five frontal views: cameras on a circle around the world z
//! axis (z up), in front of the object (whose front faces +x), all looking at
//! one target.
//!
//! The public ActAIM code places its cameras 1.7 m out and 0.8 m above a
//! target at (0, 0, 1): an elevation of about 25 degrees at 1.88 m.

use glam::Vec3;

use crate::camera::Camera;
use crate::error::{Error, Result};

/// How many frontal views there are.
pub const VIEW_COUNT: usize = 5;

/// The yaw of each view about the world z axis, in degrees; 0 looks at the
/// object's front from +x.
pub const VIEW_YAWS_DEG: [f32; VIEW_COUNT] = [-45.0, -22.5, 0.0, 22.5, 45.0];

/// The elevation of every view above the target's horizontal plane, degrees.
pub const VIEW_ELEVATION_DEG: f32 = 25.0;

/// The distance of the public ActAIM cameras from their target, in metres
/// (`hypot(1.7, 0.8)`).
pub const ACTAIM_VIEW_DISTANCE_M: f32 = 1.878_829_4;

/// The camera of frontal view `view` (`0..VIEW_COUNT`): placed at
/// `target + distance * (cos(elev) cos(yaw), cos(elev) sin(yaw), sin(elev))`
/// and looking at `target_world` with world z up.
///
/// # Errors
/// [`Error::ViewOutOfRange`] for `view >= VIEW_COUNT`; [`Error::InvalidCamera`]
/// for a non-positive distance or invalid intrinsics.
pub fn frontal_view(
    view: usize,
    target_world: Vec3,
    distance_m: f32,
    width: u32,
    height: u32,
    fov_y_rad: f32,
) -> Result<Camera> {
    let yaw_deg = *VIEW_YAWS_DEG.get(view).ok_or(Error::ViewOutOfRange(view))?;
    if !(distance_m.is_finite() && distance_m > 0.0) {
        return Err(Error::InvalidCamera(format!(
            "view distance {distance_m} m is not positive"
        )));
    }
    let eye_world = target_world + distance_m * view_direction(yaw_deg.to_radians());
    Camera::look_at(eye_world, target_world, Vec3::Z, width, height, fov_y_rad)
}

/// The unit vector from the target to the camera for a yaw in radians, at
/// [`VIEW_ELEVATION_DEG`].
#[must_use]
pub fn view_direction(yaw_rad: f32) -> Vec3 {
    let elevation_rad = VIEW_ELEVATION_DEG.to_radians();
    Vec3::new(
        elevation_rad.cos() * yaw_rad.cos(),
        elevation_rad.cos() * yaw_rad.sin(),
        elevation_rad.sin(),
    )
}

/// The distance at which a sphere of `bounding_radius_m` fills the vertical
/// field of view with about 10% margin: `1.1 * r / sin(fov_y / 2)`. For an
/// image wider than tall the sphere then fits horizontally too. Returns 0 for
/// a field of view outside `(0, pi)`.
#[must_use]
pub fn distance_to_frame(bounding_radius_m: f32, fov_y_rad: f32) -> f32 {
    if !(fov_y_rad > 0.0 && fov_y_rad < std::f32::consts::PI) {
        return 0.0;
    }
    1.1 * bounding_radius_m / (0.5 * fov_y_rad).sin()
}
