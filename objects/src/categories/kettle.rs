//! Kettles: a round (or square) body with a fixed spout and handle arch, and
//! a lid hinged at the back or at the handle side, or lifting off; lids are
//! grasped by a knob, a small bar or a lip.

use glam::Vec3;

use crate::parts::container_lid;

use crate::parts::{
    Axis, BASE, CLEARANCE_M, Carcass, HandleStyle, InstanceRng, ObjectBuilder, PLASTIC_KG_PER_M3,
    Part, box_between, cylinder, handle, ring_wall,
};
use crate::{Category, ObjectSpec, Origin, ShapeSpec};

const LIP_M: f32 = 0.04;

#[derive(Clone, Copy, PartialEq)]
enum Lid {
    /// Hinged about y at the back.
    Back,
    /// Hinged about x at the handle side (-y).
    Side,
    /// Lifts off along z.
    Lift,
}

/// Instance `instance` (< 8).
pub fn generate(instance: u32) -> ObjectSpec {
    use HandleStyle::{Bar, Knob, None};
    let mut rng = InstanceRng::new(Category::Kettle, instance);
    let (radius, height, square, lid, style) = match instance {
        0 => (0.085, 0.18, false, Lid::Back, Knob),
        1 => (0.09, 0.2, false, Lid::Back, None),
        2 => (0.08, 0.17, false, Lid::Lift, Knob),
        3 => (0.09, 0.19, false, Lid::Side, Knob),
        4 => (0.1, 0.16, false, Lid::Lift, None),
        5 => (0.095, 0.2, false, Lid::Back, Bar),
        6 => (0.075, 0.22, true, Lid::Side, Knob),
        _ => (0.075, 0.26, false, Lid::Lift, Knob),
    };
    let radius = rng.jitter(radius, 0.08);
    let height = rng.jitter(height, 0.08);
    let center = Vec3::new(-radius, 0.0, 0.0);
    let mut base: Vec<ShapeSpec> = if square {
        Carcass::open_top(
            center - Vec3::new(radius, radius, 0.0),
            center + Vec3::new(radius, radius, height),
            0.006,
        )
        .shapes()
    } else {
        let mut s = ring_wall("frame", center, radius, height, 0.006, 10);
        s.push(cylinder(
            "frame",
            center + Vec3::new(0.0, 0.0, 0.005),
            radius - 0.004,
            0.01,
            Axis::Z,
        ));
        s
    };
    // Spout on +y, rising at `rise` rad; handle arch on -y.
    let rise = rng.uniform(0.5, 0.8);
    let spout_len = 0.09;
    let dir = Vec3::new(0.0, rise.cos(), rise.sin());
    let spout_root = center + Vec3::new(0.0, radius - 0.01, 0.35 * height);
    base.push(ShapeSpec {
        name: "spout".to_owned(),
        geometry: crate::Geometry::Cylinder {
            radius: 0.012,
            length: spout_len,
        },
        origin: Origin::new(
            spout_root + dir * (0.5 * spout_len),
            Vec3::new(rise - std::f32::consts::FRAC_PI_2, 0.0, 0.0),
        ),
    });
    let (ay0, ay1) = (-radius - 0.06, -radius - 0.045);
    let (az0, az1) = (0.3 * height, 0.85 * height);
    base.extend([
        box_between(
            "side_handle",
            center + Vec3::new(-0.012, -radius + 0.002, az0),
            center + Vec3::new(0.012, ay1, az0 + 0.015),
        ),
        box_between(
            "side_handle",
            center + Vec3::new(-0.012, -radius + 0.002, az1 - 0.015),
            center + Vec3::new(0.012, ay1, az1),
        ),
        box_between(
            "side_handle",
            center + Vec3::new(-0.012, ay0, az0),
            center + Vec3::new(0.012, ay1, az1),
        ),
    ]);
    let mut b = ObjectBuilder::new(base);
    let c = CLEARANCE_M;
    let lid_t = rng.uniform(0.012, 0.018);
    let z0 = height + c;
    let lid_top = center + Vec3::new(0.0, 0.0, z0 + lid_t);
    let mut shapes = container_lid(center, radius, square, z0, lid_t, 0.004, LIP_M, 0.035);
    shapes.extend(handle(style, lid_top, Vec3::Z, Axis::Y, 0.08));
    let lid_part = Part::new("lid", shapes, PLASTIC_KG_PER_M3);
    let open_rad = rng.uniform(1.2, 1.6);
    match lid {
        Lid::Back => {
            b.revolute(
                BASE,
                lid_part,
                Vec3::new(-2.0 * radius - 0.004, 0.0, z0),
                Vec3::NEG_Y,
                (0.0, open_rad),
            );
        }
        Lid::Side => {
            b.revolute(
                BASE,
                lid_part,
                Vec3::new(-radius, -radius - 0.004, z0),
                Vec3::X,
                (0.0, open_rad),
            );
        }
        Lid::Lift => {
            b.prismatic(BASE, lid_part, Vec3::Z, (0.0, rng.uniform(0.12, 0.2)));
        }
    }
    b.build(Category::Kettle, instance)
}
