//! What a goal image tells the goal model's proposals, from the two
//! observations alone (no joint state): where the object must change (the
//! goal region).
//!
//! `scripts/goal-failures` counts why Table II's proposals fail: without
//! the region, a quarter of the increase proposals moved another part.

use actaim_camera::{Camera, DepthImage};
use glam::Vec3;

/// Fewer changed points than this: the goal region is ignored (the goal
/// barely shows, or only at the object's silhouette).
pub const MIN_REGION_POINTS: usize = 10;

/// The visible points (indices into `cloud`) whose surface the goal image
/// no longer shows where they are: seen from the same camera, the goal's
/// depth at their pixel differs from their own by more than `min_m`, or
/// the goal sees nothing there.
pub fn changed_points(
    cloud: &[[f32; 3]],
    camera: &Camera,
    goal: &DepthImage,
    min_m: f32,
) -> Vec<usize> {
    cloud
        .iter()
        .enumerate()
        .filter(|(_, p)| match goal_depth_at(camera, goal, **p) {
            Some((depth, Some(g))) => (g - depth).abs() > min_m,
            Some((_, None)) => true,
            None => false,
        })
        .map(|(i, _)| i)
        .collect()
}

/// The point's own z-depth and the goal's at its pixel (`None` inside: the
/// goal sees nothing there); `None` if the point is outside the image.
fn goal_depth_at(camera: &Camera, goal: &DepthImage, p: [f32; 3]) -> Option<(f32, Option<f32>)> {
    let (u, v, depth) = camera.project(Vec3::from_array(p))?;
    let (u, v) = camera.pixel_of(u, v)?;
    Some((depth, goal.depth_at(u, v).filter(|d| *d > 0.0)))
}
