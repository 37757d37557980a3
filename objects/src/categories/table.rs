//! Tables: a top on legs with one to three drawers in an apron under the
//! top, some with a pedestal cabinet (door or drawers) at one end.

use glam::Vec3;

use super::fronts::{Front, FrontStyle, Hinge, Row, add_fronts};
use crate::parts::{Carcass, HandleStyle, InstanceRng, ObjectBuilder, box_between};
use crate::{Category, ObjectSpec};

const LEG_M: f32 = 0.045;
const TOP_M: f32 = 0.03;

/// Instance `instance` (< 8).
pub fn generate(instance: u32) -> ObjectSpec {
    use Front::{Door, Drawer};
    use HandleStyle::{Bar, Knob};
    let mut rng = InstanceRng::new(Category::Table, instance);
    let hinge = if rng.chance(0.5) {
        Hinge::Left
    } else {
        Hinge::Right
    };
    // (apron drawers, pedestal rows bottom-up, width)
    let (apron, pedestal, width): (Vec<Front>, Vec<Row>, f32) = match instance {
        0 => (vec![Drawer(Bar)], vec![], 1.0),
        1 => (vec![Drawer(Knob); 2], vec![], 1.2),
        2 => (vec![Drawer(Bar); 3], vec![], 1.4),
        3 => (
            vec![Drawer(Knob)],
            vec![Row::new(1.0, &[Door(hinge, Knob)])],
            1.2,
        ),
        4 => (
            vec![Drawer(Knob)],
            (0..3).map(|_| Row::new(1.0, &[Drawer(Knob)])).collect(),
            1.3,
        ),
        5 => (vec![Drawer(Knob)], vec![], 0.9),
        6 => (
            vec![Drawer(Bar); 2],
            vec![Row::new(1.0, &[Door(hinge, Bar)])],
            1.4,
        ),
        _ => (vec![Drawer(Knob); 3], vec![], 1.3),
    };
    let width = rng.jitter(width, 0.08);
    let depth = rng.uniform(0.55, 0.8);
    let height = rng.uniform(0.72, 0.78);
    let apron_h = rng.uniform(0.13, 0.17);
    let under = height - TOP_M;
    let (y_lo, y_hi) = (-0.5 * width, 0.5 * width);
    let mut base = vec![box_between(
        "top",
        Vec3::new(-depth, y_lo, under),
        Vec3::new(0.0, y_hi, height),
    )];
    let pedestal_w = if pedestal.is_empty() {
        0.0
    } else {
        rng.uniform(0.4, 0.5)
    };
    // Legs at the low-y end always, at the high-y end unless a pedestal stands there.
    let mut leg_ys = vec![y_lo + 0.02];
    if pedestal.is_empty() {
        leg_ys.push(y_hi - 0.02 - LEG_M);
    }
    for y in leg_ys {
        for x in [-depth + 0.02, -0.02 - LEG_M] {
            base.push(box_between(
                "leg",
                Vec3::new(x, y, 0.0),
                Vec3::new(x + LEG_M, y + LEG_M, under),
            ));
        }
    }
    let apron_y_hi = if pedestal.is_empty() {
        y_hi - 0.07
    } else {
        y_hi - pedestal_w - 0.01
    };
    let apron_box = Carcass::open_front(
        Vec3::new(-depth + 0.07, y_lo + 0.07, under - apron_h),
        Vec3::new(-0.03, apron_y_hi, under),
        0.015,
    );
    base.extend(apron_box.shapes());
    let pedestal_box = Carcass::open_front(
        Vec3::new(-depth + 0.02, y_hi - pedestal_w, 0.0),
        Vec3::new(-0.03, y_hi, under),
        0.018,
    );
    if !pedestal.is_empty() {
        base.extend(pedestal_box.shapes());
    }
    let mut b = ObjectBuilder::new(base);
    let style = FrontStyle::sample(&mut rng, 0.02);
    add_fronts(&mut b, &apron_box, None, &[Row::new(1.0, &apron)], style);
    if !pedestal.is_empty() {
        // Keep the lowest front off the floor so a gripper fits under it.
        add_fronts(&mut b, &pedestal_box, Some((0.08, under)), &pedestal, style);
        b.add_to_base(vec![box_between(
            "frame",
            Vec3::new(-0.03 + 0.006, y_hi - pedestal_w + 0.003, 0.0),
            Vec3::new(-0.03 + 0.026, y_hi - 0.003, 0.08 - 0.003),
        )]);
    }
    b.build(Category::Table, instance)
}
