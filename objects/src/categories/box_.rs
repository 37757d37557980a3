//! Boxes: an open-top body under a lid hinged at the back (or at a side, or
//! sliding), of different sizes; lids are grasped by an overhanging lip, a
//! knob or a bar; some boxes have a drop-down front flap.

use glam::Vec3;

use crate::parts::{
    Axis, BASE, CLEARANCE_M, Carcass, HandleStyle, InstanceRng, ObjectBuilder, Part, box_between,
    handle,
};
use crate::{Category, ObjectSpec};

/// How far a lid's lip overhangs the body.
const LIP_M: f32 = 0.038;

#[derive(Clone, Copy, PartialEq)]
enum Lid {
    /// Hinged at the back, one leaf.
    Back(HandleStyle),
    /// Two leaves side by side, both hinged at the back.
    Split,
    /// Slides forwards.
    Sliding,
    /// Hinged at the low-y side.
    Side,
}

/// Instance `instance` (< 8).
pub fn generate(instance: u32) -> ObjectSpec {
    use HandleStyle::{Bar, Knob, None};
    let mut rng = InstanceRng::new(Category::Box, instance);
    // (size x-y-z, lid, front flap)
    let (size, lid, flap) = match instance {
        0 => (Vec3::new(0.15, 0.2, 0.1), Lid::Back(None), Option::None),
        1 => (Vec3::new(0.25, 0.35, 0.2), Lid::Back(Knob), Option::None),
        2 => (Vec3::new(0.4, 0.7, 0.4), Lid::Back(Bar), Option::None),
        3 => (Vec3::new(0.3, 0.35, 0.3), Lid::Back(Knob), Some(Knob)),
        4 => (Vec3::new(0.3, 0.6, 0.25), Lid::Split, Option::None),
        5 => (Vec3::new(0.3, 0.22, 0.12), Lid::Sliding, Option::None),
        6 => (Vec3::new(0.45, 0.8, 0.45), Lid::Back(Bar), Some(Bar)),
        _ => (Vec3::new(0.22, 0.3, 0.15), Lid::Side, Option::None),
    };
    let size = Vec3::new(
        rng.jitter(size.x, 0.1),
        rng.jitter(size.y, 0.1),
        rng.jitter(size.z, 0.1),
    );
    let wall = if size.z > 0.3 { 0.018 } else { 0.012 };
    let lid_t = rng.uniform(0.015, 0.025);
    let open_rad = rng.uniform(1.5, 1.9);
    let body = Carcass::open_top(
        Vec3::new(-size.x, -0.5 * size.y, 0.0),
        Vec3::new(0.0, 0.5 * size.y, size.z),
        wall,
    );
    let mut b = ObjectBuilder::new(if flap.is_some() {
        body.shapes_without_front()
    } else {
        body.shapes()
    });
    let c = CLEARANCE_M;
    let (x0, y0, y1) = (-size.x, -0.5 * size.y - 0.005, 0.5 * size.y + 0.005);
    let (z0, z1) = (size.z + c, size.z + c + lid_t);
    let leaf = |ya: f32, yb: f32, style: HandleStyle| {
        let mut shapes = vec![
            box_between("panel", Vec3::new(x0, ya, z0), Vec3::new(0.0, yb, z1)),
            box_between("handle", Vec3::new(0.0, ya, z0), Vec3::new(LIP_M, yb, z1)),
        ];
        let yc = 0.5 * (ya + yb);
        shapes.extend(handle(
            style,
            Vec3::new(-0.06, yc, z1),
            Vec3::Z,
            Axis::Y,
            0.6 * (yb - ya),
        ));
        shapes
    };
    match lid {
        Lid::Back(style) => {
            let shapes = leaf(y0, y1, style);
            b.revolute(
                BASE,
                Part::wood("lid", shapes),
                Vec3::new(x0, 0.0, z0),
                Vec3::NEG_Y,
                (0.0, open_rad),
            );
        }
        Lid::Split => {
            for (ya, yb) in [(y0, -0.5 * c), (0.5 * c, y1)] {
                let shapes = leaf(ya, yb, HandleStyle::None);
                let at = Vec3::new(x0, 0.5 * (ya + yb), z0);
                b.revolute(
                    BASE,
                    Part::wood("lid", shapes),
                    at,
                    Vec3::NEG_Y,
                    (0.0, open_rad),
                );
            }
        }
        Lid::Sliding => {
            let shapes = leaf(y0, y1, HandleStyle::None);
            let travel = rng.uniform(0.5, 0.7) * size.x;
            b.prismatic(BASE, Part::wood("lid", shapes), Vec3::X, (0.0, travel));
        }
        Lid::Side => {
            let shapes = vec![
                box_between("panel", Vec3::new(x0, y0, z0), Vec3::new(0.005, y1, z1)),
                box_between(
                    "handle",
                    Vec3::new(x0, y1, z0),
                    Vec3::new(0.005, y1 + LIP_M, z1),
                ),
            ];
            b.revolute(
                BASE,
                Part::wood("lid", shapes),
                Vec3::new(-0.5 * size.x, y0, z0),
                Vec3::X,
                (0.0, open_rad),
            );
        }
    }
    if let Some(style) = flap {
        let (fx0, fx1) = (c, c + wall);
        let top = size.z - c;
        let mut shapes = vec![box_between(
            "panel",
            Vec3::new(fx0, -0.5 * size.y, c),
            Vec3::new(fx1, 0.5 * size.y, top),
        )];
        shapes.extend(handle(
            style,
            Vec3::new(fx1, 0.0, top - 0.05),
            Vec3::X,
            Axis::Y,
            0.5 * size.y,
        ));
        b.revolute(
            BASE,
            Part::wood("flap", shapes),
            Vec3::new(fx1, 0.0, c),
            Vec3::Y,
            (0.0, 1.5),
        );
    }
    b.build(Category::Box, instance)
}
