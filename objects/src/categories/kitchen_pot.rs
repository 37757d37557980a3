//! Kitchen pots: a round (or square) pot with fixed side handles and a lid
//! that lifts (prismatic along z), some also sliding sideways, one hinged;
//! lids are grasped by a knob on top or by a lip on their rim.

use glam::Vec3;

use crate::parts::container_lid;

use crate::parts::{
    Axis, BASE, CLEARANCE_M, Carcass, HandleStyle, InstanceRng, METAL_KG_PER_M3, ObjectBuilder,
    Part, box_between, cylinder, handle, ring_wall,
};
use crate::{Category, ObjectSpec, ShapeSpec};

const LIP_M: f32 = 0.04;

#[derive(Clone, Copy, PartialEq)]
enum Motion {
    Lift,
    LiftSlide(Vec3),
    Hinged,
}

/// Instance `instance` (< 8).
pub fn generate(instance: u32) -> ObjectSpec {
    use HandleStyle::{Knob, None};
    let mut rng = InstanceRng::new(Category::KitchenPot, instance);
    // (radius, height, square, motion, lid handle)
    let (radius, height, square, motion, style) = match instance {
        0 => (0.11, 0.12, false, Motion::Lift, Knob),
        1 => (0.13, 0.14, false, Motion::Lift, None),
        2 => (0.12, 0.13, false, Motion::LiftSlide(Vec3::X), Knob),
        3 => (0.14, 0.12, false, Motion::LiftSlide(Vec3::Y), None),
        4 => (0.16, 0.08, false, Motion::Lift, Knob),
        5 => (0.13, 0.24, false, Motion::Lift, Knob),
        6 => (0.12, 0.15, false, Motion::Hinged, None),
        _ => (0.11, 0.13, true, Motion::LiftSlide(Vec3::X), Knob),
    };
    let radius = rng.jitter(radius, 0.08);
    let height = rng.jitter(height, 0.08);
    let wall = 0.008;
    let center = Vec3::new(-radius, 0.0, 0.0);
    let mut base: Vec<ShapeSpec> = if square {
        Carcass::open_top(
            center - Vec3::new(radius, radius, 0.0),
            center + Vec3::new(radius, radius, height),
            wall,
        )
        .shapes()
    } else {
        let mut s = ring_wall("frame", center, radius, height, wall, 10);
        s.push(cylinder(
            "frame",
            center + Vec3::new(0.0, 0.0, 0.005),
            radius - 0.005,
            0.01,
            Axis::Z,
        ));
        s
    };
    // Fixed side handles (long one for the shallow pan).
    let grip_len = if radius > 0.15 { 0.15 } else { 0.05 };
    for sign in [-1.0_f32, 1.0] {
        let y0 = sign * (radius - 0.002);
        let y1 = sign * (radius + grip_len);
        base.push(box_between(
            "side_handle",
            Vec3::new(center.x - 0.025, y0.min(y1), height - 0.035),
            Vec3::new(center.x + 0.025, y0.max(y1), height - 0.02),
        ));
    }
    let mut b = ObjectBuilder::new(base);
    let c = CLEARANCE_M;
    let lid_t = rng.uniform(0.012, 0.018);
    let z0 = height + c;
    let lid_top = center + Vec3::new(0.0, 0.0, z0 + lid_t);
    let overhang = if square { 0.005 } else { 0.008 };
    let mut shapes = container_lid(center, radius, square, z0, lid_t, overhang, LIP_M, 0.04);
    shapes.extend(handle(style, lid_top, Vec3::Z, Axis::Y, 0.0));
    let density = 0.3 * METAL_KG_PER_M3;
    let lift = rng.uniform(0.15, 0.25);
    match motion {
        Motion::Lift => {
            b.prismatic(
                BASE,
                Part::new("lid", shapes, density),
                Vec3::Z,
                (0.0, lift),
            );
        }
        Motion::LiftSlide(axis) => {
            // A carrier inside the lid takes the lift; the lid slides on it.
            let carrier = vec![ShapeSpec {
                name: "carrier".to_owned(),
                geometry: crate::Geometry::Sphere {
                    radius: 0.25 * lid_t,
                },
                origin: crate::Origin::at(center + Vec3::new(0.0, 0.0, z0 + 0.5 * lid_t)),
            }];
            let carrier = b.prismatic(
                BASE,
                Part::new("lid_lift", carrier, density),
                Vec3::Z,
                (0.0, lift),
            );
            let slide = rng.uniform(0.12, 0.2);
            b.prismatic(
                &carrier,
                Part::new("lid", shapes, density),
                axis,
                (0.0, slide),
            );
        }
        Motion::Hinged => {
            let hinge = Vec3::new(-2.0 * radius - 0.008, 0.0, z0);
            b.revolute(
                BASE,
                Part::new("lid", shapes, density),
                hinge,
                Vec3::NEG_Y,
                (0.0, rng.uniform(1.2, 1.6)),
            );
        }
    }
    b.build(Category::KitchenPot, instance)
}
