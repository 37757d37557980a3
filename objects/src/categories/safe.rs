//! Safes: a thick-walled carcass with a door (hinged left or right), some
//! with two doors, an outer drawer, or a recessed inner drawer behind the
//! door.

use glam::Vec3;

use super::fronts::{Front, FrontStyle, Hinge, Row, add_fronts};
use crate::parts::{
    Axis, BASE, CLEARANCE_M, Carcass, HandleStyle, InstanceRng, METAL_KG_PER_M3, ObjectBuilder,
    Part, box_between, handle,
};
use crate::{Category, ObjectSpec};

/// How far the inner drawer's front sits behind the carcass front.
const INNER_RECESS_M: f32 = 0.06;

/// Instance `instance` (< 8).
pub fn generate(instance: u32) -> ObjectSpec {
    use Front::{Door, Drawer};
    use HandleStyle::{Bar, Knob};
    let mut rng = InstanceRng::new(Category::Safe, instance);
    // (width, height, rows bottom-up, inner drawer)
    let (width, height, rows, inner): (f32, f32, Vec<Row>, bool) = match instance {
        0 => (
            0.38,
            0.32,
            vec![Row::new(1.0, &[Door(Hinge::Left, Knob)])],
            false,
        ),
        1 => (
            0.45,
            0.45,
            vec![Row::new(1.0, &[Door(Hinge::Right, Bar)])],
            false,
        ),
        2 => (
            0.5,
            0.55,
            vec![Row::new(1.0, &[Door(Hinge::Left, Bar)])],
            true,
        ),
        3 => (
            0.42,
            0.4,
            vec![Row::new(1.0, &[Door(Hinge::Right, Knob)])],
            true,
        ),
        4 => (
            0.45,
            0.8,
            vec![
                Row::new(1.0, &[Door(Hinge::Left, Knob)]),
                Row::new(1.0, &[Door(Hinge::Left, Knob)]),
            ],
            false,
        ),
        5 => (
            0.75,
            0.6,
            vec![Row::new(
                1.0,
                &[Door(Hinge::Left, Bar), Door(Hinge::Right, Bar)],
            )],
            false,
        ),
        6 => (
            0.5,
            1.2,
            vec![Row::new(1.0, &[Door(Hinge::Right, Bar)])],
            true,
        ),
        _ => (
            0.5,
            0.6,
            vec![
                Row::new(1.0, &[Drawer(Bar)]),
                Row::new(2.5, &[Door(Hinge::Left, Bar)]),
            ],
            false,
        ),
    };
    let width = rng.jitter(width, 0.06);
    let height = rng.jitter(height, 0.06);
    let depth = rng.uniform(0.35, 0.5);
    let carcass = Carcass::open_front(
        Vec3::new(-depth, -0.5 * width, 0.0),
        Vec3::new(0.0, 0.5 * width, height),
        0.04,
    );
    let mut b = ObjectBuilder::new(carcass.shapes());
    let style = FrontStyle::sample(&mut rng, 0.05);
    add_fronts(&mut b, &carcass, None, &rows, style);
    if inner {
        add_inner_drawer(&mut b, &carcass, &mut rng);
    }
    b.build(Category::Safe, instance)
}

/// A drawer at the bottom of the cavity, its front recessed so that its knob
/// stays clear of the closed door.
fn add_inner_drawer(b: &mut ObjectBuilder, carcass: &Carcass, rng: &mut InstanceRng) {
    let c = CLEARANCE_M;
    let (ilo, ihi) = (carcass.inner_min(), carcass.inner_max());
    let h = (0.3 * (ihi.z - ilo.z)).clamp(0.08, 0.15);
    let (y0, y1, z0, z1) = (ilo.y + c, ihi.y - c, ilo.z + c, ilo.z + c + h);
    let x1 = carcass.max.x - INNER_RECESS_M;
    let x0 = x1 - 0.015;
    let back = ilo.x + c;
    let t = 0.01;
    let mut shapes = vec![
        box_between("panel", Vec3::new(x0, y0, z0), Vec3::new(x1, y1, z1)),
        box_between(
            "drawer_board",
            Vec3::new(back, y0, z0),
            Vec3::new(x0, y1, z0 + t),
        ),
        box_between(
            "drawer_board",
            Vec3::new(back, y0, z0 + t),
            Vec3::new(x0, y0 + t, z1 - 0.02),
        ),
        box_between(
            "drawer_board",
            Vec3::new(back, y1 - t, z0 + t),
            Vec3::new(x0, y1, z1 - 0.02),
        ),
    ];
    shapes.extend(handle(
        HandleStyle::Knob,
        Vec3::new(x1, 0.5 * (y0 + y1), 0.5 * (z0 + z1)),
        Vec3::X,
        Axis::Y,
        0.0,
    ));
    let travel = rng.uniform(0.15, 0.25).min(0.8 * (x1 - back));
    b.prismatic(
        BASE,
        Part::new("drawer", shapes, METAL_KG_PER_M3 * 0.3),
        Vec3::X,
        (0.0, travel),
    );
}
