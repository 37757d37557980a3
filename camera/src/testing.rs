//! A demo cabinet scene shared by the benches, the tests and the root
//! binary's `actaim bench`, so every figure is measured on the same scene.

use glam::{Quat, Vec3};
use parry3d::math::Pose;
use parry3d::shape::SharedShape;

use crate::camera::Camera;
use crate::error::Result;
use crate::scene::{RenderItem, RenderScene};
use crate::views::{distance_to_frame, frontal_view};

/// The centre of the demo cabinet's bounds, world frame.
pub const DEMO_CABINET_CENTER: Vec3 = Vec3::new(0.0, 0.0, 0.65);

/// A radius that bounds the demo cabinet around [`DEMO_CABINET_CENTER`],
/// metres.
pub const DEMO_CABINET_RADIUS_M: f32 = 0.78;

/// Labels of the demo cabinet's parts.
pub mod labels {
    /// Carcass, shelf and legs.
    pub const BODY: u16 = 1;
    /// The left door (open 30 degrees) and its handle.
    pub const LEFT_DOOR: u16 = 2;
    /// The right door (closed) and its handle.
    pub const RIGHT_DOOR: u16 = 3;
    /// The lower drawer (pulled out 0.15 m).
    pub const LOWER_DRAWER: u16 = 4;
    /// The upper drawer (closed).
    pub const UPPER_DRAWER: u16 = 5;
}

/// A cabinet of 26 boxes and cylinders, front facing +x, standing on legs
/// on z = 0: two doors above a shelf (the left one open 30 degrees) and two
/// drawers below (the lower one pulled out 0.15 m). 0.5 m deep, 0.8 m wide,
/// 1.15 m tall.
#[must_use]
pub fn demo_cabinet_scene() -> RenderScene {
    let mut items = Vec::new();
    let mut cuboid = |half: [f32; 3], pose: Pose, label: u16| {
        items.push(RenderItem {
            shape: SharedShape::cuboid(half[0], half[1], half[2]),
            world_from_shape: pose,
            label,
        });
    };
    let at = |x: f32, y: f32, z: f32| Pose::translation(x, y, z);
    // Carcass.
    cuboid([0.25, 0.01, 0.5], at(0.0, -0.39, 0.65), labels::BODY);
    cuboid([0.25, 0.01, 0.5], at(0.0, 0.39, 0.65), labels::BODY);
    cuboid([0.25, 0.4, 0.01], at(0.0, 0.0, 1.14), labels::BODY);
    cuboid([0.25, 0.4, 0.01], at(0.0, 0.0, 0.16), labels::BODY);
    cuboid([0.01, 0.38, 0.48], at(-0.24, 0.0, 0.65), labels::BODY);
    cuboid([0.24, 0.38, 0.01], at(0.0, 0.0, 0.65), labels::BODY);
    // Doors: the left one swings about its hinge at y = -0.4.
    let open_rad = 30_f32.to_radians();
    let hinge = at(0.26, -0.4, 0.895) * Pose::from_rotation(Quat::from_rotation_z(-open_rad));
    let left_door = hinge * at(0.0, 0.2, 0.0);
    cuboid([0.01, 0.195, 0.235], left_door, labels::LEFT_DOOR);
    let right_door = at(0.26, 0.2, 0.895);
    cuboid([0.01, 0.195, 0.235], right_door, labels::RIGHT_DOOR);
    // Drawers: front, bottom, two sides, back.
    let mut drawer_handles = Vec::new();
    for (z_m, pull_m, label) in [
        (0.29, 0.15, labels::LOWER_DRAWER),
        (0.53, 0.0, labels::UPPER_DRAWER),
    ] {
        let x = pull_m;
        cuboid([0.01, 0.38, 0.11], at(0.26 + x, 0.0, z_m), label);
        cuboid([0.22, 0.37, 0.005], at(0.03 + x, 0.0, z_m - 0.1), label);
        cuboid([0.22, 0.005, 0.08], at(0.03 + x, -0.365, z_m - 0.02), label);
        cuboid([0.22, 0.005, 0.08], at(0.03 + x, 0.365, z_m - 0.02), label);
        cuboid([0.005, 0.37, 0.08], at(-0.19 + x, 0.0, z_m - 0.02), label);
        drawer_handles.push((at(0.30 + x, 0.0, z_m + 0.05), label));
    }
    let vertical = Pose::from_rotation(Quat::from_rotation_x(std::f32::consts::FRAC_PI_2));
    let mut cylinder = |half_height: f32, radius: f32, pose: Pose, label: u16| {
        items.push(RenderItem {
            shape: SharedShape::cylinder(half_height, radius),
            world_from_shape: pose,
            label,
        });
    };
    // Handles: vertical bars on the doors, horizontal (local y) on drawers.
    cylinder(
        0.06,
        0.01,
        left_door * at(0.04, 0.15, 0.0) * vertical,
        labels::LEFT_DOOR,
    );
    cylinder(
        0.06,
        0.01,
        right_door * at(0.04, -0.15, 0.0) * vertical,
        labels::RIGHT_DOOR,
    );
    for (pose, label) in drawer_handles {
        cylinder(0.1, 0.012, pose, label);
    }
    // Legs.
    for (x, y) in [(0.2, 0.35), (0.2, -0.35), (-0.2, 0.35), (-0.2, -0.35)] {
        cylinder(0.075, 0.02, at(x, y, 0.075) * vertical, labels::BODY);
    }
    RenderScene { items }
}

/// Frontal view `view` of the demo cabinet at 60 degrees vertical field of
/// view, at the distance where the cabinet fills the frame.
///
/// # Errors
/// As [`frontal_view`].
pub fn demo_cabinet_camera(view: usize, width: u32, height: u32) -> Result<Camera> {
    let fov_y_rad = 60_f32.to_radians();
    frontal_view(
        view,
        DEMO_CABINET_CENTER,
        distance_to_frame(DEMO_CABINET_RADIUS_M, fov_y_rad),
        width,
        height,
        fov_y_rad,
    )
}
