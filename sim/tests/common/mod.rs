//! A hand-built test cabinet, independent of the procedural library so that
//! physics tests keep their meaning when the generators change.

#![allow(clippy::unwrap_used)]
#![allow(dead_code)]

use actaim_objects::{Geometry, JointKind, JointSpec, LinkSpec, ObjectSpec, Origin, ShapeSpec};
use glam::Vec3;

pub fn board(name: &str, center: Vec3, size: Vec3) -> ShapeSpec {
    ShapeSpec {
        name: name.into(),
        geometry: Geometry::Box { size },
        origin: Origin::at(center),
    }
}

/// Front face of the carcass (x).
pub const FRONT_X: f32 = 0.25;
/// Drawer handle bar: centre, and the x of its front face (what a camera sees).
pub const DRAWER_HANDLE: Vec3 = Vec3::new(FRONT_X + 0.02 + 0.04, 0.0, 0.6);
pub const DRAWER_HANDLE_FRONT_X: f32 = FRONT_X + 0.02 + 0.04 + 0.01;
/// Door hinge (on the left side, y = -0.29), axis -z so it opens towards +x.
pub const HINGE: Vec3 = Vec3::new(FRONT_X + 0.015, -0.29, 0.2);
pub const DOOR_WIDTH: f32 = 0.57;
pub const DOOR_THICKNESS: f32 = 0.02;

/// A 0.6 x 0.5 x 0.8 m cabinet: a drawer (prismatic, 0-0.3 m) on top and a
/// door (revolute, 0-1.57 rad, hinged left) below, both with bar handles.
pub fn cabinet() -> ObjectSpec {
    let body = LinkSpec {
        name: "body".into(),
        mass_kg: 20.0,
        shapes: vec![
            board(
                "frame",
                Vec3::new(-0.24, 0.0, 0.4),
                Vec3::new(0.02, 0.6, 0.8),
            ),
            board(
                "frame",
                Vec3::new(0.0, -0.29, 0.4),
                Vec3::new(0.5, 0.02, 0.8),
            ),
            board(
                "frame",
                Vec3::new(0.0, 0.29, 0.4),
                Vec3::new(0.5, 0.02, 0.8),
            ),
            board(
                "frame",
                Vec3::new(0.0, 0.0, 0.79),
                Vec3::new(0.5, 0.56, 0.02),
            ),
            board(
                "frame",
                Vec3::new(0.0, 0.0, 0.01),
                Vec3::new(0.5, 0.56, 0.02),
            ),
            board(
                "frame",
                Vec3::new(0.0, 0.0, 0.4),
                Vec3::new(0.5, 0.56, 0.02),
            ),
        ],
    };
    // Drawer frame at the front face centre of its panel's back.
    let drawer = LinkSpec {
        name: "drawer".into(),
        mass_kg: 2.0,
        shapes: vec![
            board(
                "panel",
                Vec3::new(0.01, 0.0, 0.0),
                Vec3::new(0.02, 0.54, 0.34),
            ),
            board(
                "frame",
                Vec3::new(-0.22, 0.0, -0.15),
                Vec3::new(0.44, 0.5, 0.01),
            ),
            board(
                "handle",
                Vec3::new(0.06, 0.0, 0.0),
                Vec3::new(0.02, 0.2, 0.02),
            ),
            board(
                "handle",
                Vec3::new(0.035, -0.09, 0.0),
                Vec3::new(0.03, 0.02, 0.02),
            ),
            board(
                "handle",
                Vec3::new(0.035, 0.09, 0.0),
                Vec3::new(0.03, 0.02, 0.02),
            ),
        ],
    };
    // Door frame at the hinge; the panel extends along +y.
    let door = LinkSpec {
        name: "door".into(),
        mass_kg: 3.0,
        shapes: vec![
            board(
                "panel",
                Vec3::new(0.0, DOOR_WIDTH / 2.0, 0.0),
                Vec3::new(DOOR_THICKNESS, DOOR_WIDTH, 0.36),
            ),
            board(
                "handle",
                Vec3::new(0.055, 0.48, 0.0),
                Vec3::new(0.02, 0.02, 0.16),
            ),
            board(
                "handle",
                Vec3::new(0.03, 0.48, 0.07),
                Vec3::new(0.03, 0.02, 0.02),
            ),
            board(
                "handle",
                Vec3::new(0.03, 0.48, -0.07),
                Vec3::new(0.03, 0.02, 0.02),
            ),
        ],
    };
    let joint = |name: &str, kind, child: &str, origin, axis, upper| JointSpec {
        name: name.into(),
        kind,
        parent: "body".into(),
        child: child.into(),
        origin: Origin::at(origin),
        axis,
        lower: 0.0,
        upper,
        damping: 5.0,
        friction: 0.3,
    };
    ObjectSpec {
        name: "test_cabinet".into(),
        category: None,
        instance: 0,
        links: vec![body, drawer, door],
        joints: vec![
            joint(
                "drawer_slide",
                JointKind::Prismatic,
                "drawer",
                Vec3::new(FRONT_X + 0.0, 0.0, 0.6),
                Vec3::X,
                0.3,
            ),
            joint(
                "door_hinge",
                JointKind::Revolute,
                "door",
                HINGE,
                -Vec3::Z,
                1.57,
            ),
        ],
    }
}
