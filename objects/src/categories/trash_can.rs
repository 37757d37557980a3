//! Trash cans: square or round bins with a lid hinged at the back, a swing
//! lid pivoting in a fixed top cover, and kitchen cans with a slide-out bin.

use glam::Vec3;

use super::fronts::{Front, FrontStyle, Row, add_fronts};
use crate::parts::{
    Axis, BASE, CLEARANCE_M, Carcass, HandleStyle, InstanceRng, ObjectBuilder, PLASTIC_KG_PER_M3,
    Part, box_between, cylinder, handle, ring_wall,
};
use crate::{Category, ObjectSpec};

const LIP_M: f32 = 0.038;
const LID_M: f32 = 0.02;

#[derive(Clone, Copy, PartialEq)]
enum Top {
    /// A lid hinged at the back.
    Hinged(HandleStyle),
    /// A flap pivoting about its middle in a fixed cover.
    Swing,
    /// Nothing on top (open).
    Open,
}

/// Instance `instance` (< 8).
pub fn generate(instance: u32) -> ObjectSpec {
    use HandleStyle::{Bar, Knob, None};
    let mut rng = InstanceRng::new(Category::TrashCan, instance);
    // (round, top, slide-out bin)
    let (round, top, bin) = match instance {
        0 => (false, Top::Hinged(None), Option::None),
        1 => (true, Top::Hinged(Knob), Option::None),
        2 => (false, Top::Hinged(None), Some(Bar)),
        3 => (false, Top::Swing, Option::None),
        4 => (true, Top::Hinged(None), Option::None),
        5 => (false, Top::Open, Some(Knob)),
        6 => (false, Top::Swing, Some(Bar)),
        _ => (false, Top::Hinged(Bar), Option::None),
    };
    let c = CLEARANCE_M;
    let height = rng.uniform(0.4, 0.65);
    if round {
        let radius = rng.uniform(0.13, 0.18);
        let center = Vec3::new(-radius, 0.0, 0.0);
        let mut base = ring_wall("frame", center, radius, height, 0.012, 8);
        base.push(cylinder(
            "frame",
            center + Vec3::new(0.0, 0.0, 0.006),
            radius - 0.01,
            0.012,
            Axis::Z,
        ));
        let mut b = ObjectBuilder::new(base);
        let z0 = height + c;
        let mut shapes = vec![
            cylinder(
                "panel",
                center + Vec3::new(0.0, 0.0, z0 + 0.5 * LID_M),
                radius + 0.005,
                LID_M,
                Axis::Z,
            ),
            box_between(
                "handle",
                Vec3::new(-0.01, -0.04, z0),
                Vec3::new(LIP_M, 0.04, z0 + LID_M),
            ),
        ];
        if let Top::Hinged(style) = top {
            shapes.extend(handle(
                style,
                center + Vec3::new(0.3 * radius, 0.0, z0 + LID_M),
                Vec3::Z,
                Axis::Y,
                radius,
            ));
        }
        let hinge = Vec3::new(-2.0 * radius - 0.005, 0.0, z0);
        b.revolute(
            BASE,
            Part::new("lid", shapes, PLASTIC_KG_PER_M3),
            hinge,
            Vec3::NEG_Y,
            (0.0, rng.uniform(1.4, 1.8)),
        );
        return b.build(Category::TrashCan, instance);
    }
    let depth = rng.uniform(0.28, 0.4);
    let width = rng.uniform(0.28, 0.4);
    let body = Carcass::open_top(
        Vec3::new(-depth, -0.5 * width, 0.0),
        Vec3::new(0.0, 0.5 * width, height),
        0.015,
    );
    let mut b = ObjectBuilder::new(if bin.is_some() {
        body.shapes_without_front()
    } else {
        body.shapes()
    });
    if let Some(style) = bin {
        let fronts = FrontStyle::sample(&mut rng, 0.018);
        add_fronts(
            &mut b,
            &body,
            Some((0.0, height)),
            &[Row::new(1.0, &[Front::Drawer(style)])],
            fronts,
        );
    }
    let (x0, y0, y1) = (-depth, -0.5 * width, 0.5 * width);
    match top {
        Top::Hinged(style) => {
            let z0 = height + c;
            let mut shapes = vec![
                box_between(
                    "panel",
                    Vec3::new(x0, y0, z0),
                    Vec3::new(0.0, y1, z0 + LID_M),
                ),
                box_between(
                    "handle",
                    Vec3::new(0.0, -0.06, z0),
                    Vec3::new(LIP_M + 0.03, 0.06, z0 + LID_M),
                ),
            ];
            shapes.extend(handle(
                style,
                Vec3::new(-0.07, 0.0, z0 + LID_M),
                Vec3::Z,
                Axis::Y,
                0.6 * width,
            ));
            b.revolute(
                BASE,
                Part::new("lid", shapes, PLASTIC_KG_PER_M3),
                Vec3::new(x0, 0.0, z0),
                Vec3::NEG_Y,
                (0.0, rng.uniform(1.4, 1.8)),
            );
        }
        Top::Swing => {
            // Cover with a hole; the flap pivots about y through the hole's centre.
            let (z0, z1) = (height, height + LID_M);
            let (hx0, hx1) = (-0.8 * depth, -0.2 * depth);
            let (hy0, hy1) = (-0.35 * width, 0.35 * width);
            b.add_to_base(vec![
                box_between("frame", Vec3::new(x0, y0, z0), Vec3::new(hx0, y1, z1)),
                box_between("frame", Vec3::new(hx1, y0, z0), Vec3::new(0.0, y1, z1)),
                box_between("frame", Vec3::new(hx0, y0, z0), Vec3::new(hx1, hy0, z1)),
                box_between("frame", Vec3::new(hx0, hy1, z0), Vec3::new(hx1, y1, z1)),
            ]);
            let mut shapes = vec![box_between(
                "panel",
                Vec3::new(hx0 + c, hy0 + c, z0),
                Vec3::new(hx1 - c, hy1 - c, z1),
            )];
            shapes.extend(handle(
                HandleStyle::Knob,
                Vec3::new(hx1 - 0.04, 0.0, z1),
                Vec3::Z,
                Axis::Y,
                0.0,
            ));
            let pivot = Vec3::new(0.5 * (hx0 + hx1), 0.0, 0.5 * (z0 + z1));
            let swing = rng.uniform(0.7, 1.0);
            b.revolute(
                BASE,
                Part::new("lid", shapes, PLASTIC_KG_PER_M3),
                pivot,
                Vec3::Y,
                (-swing, swing),
            );
        }
        Top::Open => {}
    }
    b.build(Category::TrashCan, instance)
}
