//! Storage furniture: a carcass on a plinth with drawers and doors in eight
//! layouts (a column of drawers, double doors, drawers under doors, a grid of
//! drawers, a writing desk with a drop-down flap...).

use glam::Vec3;

use super::fronts::{Front, FrontStyle, Hinge, Row, add_fronts};
use crate::parts::{Carcass, HandleStyle, InstanceRng, ObjectBuilder, box_between};
use crate::{Category, ObjectSpec};

/// Instance `instance` (< 8).
pub fn generate(instance: u32) -> ObjectSpec {
    use Front::{Door, Drawer};
    use HandleStyle::{Bar, Knob};
    let mut rng = InstanceRng::new(Category::StorageFurniture, instance);
    let side = if rng.chance(0.5) {
        Hinge::Left
    } else {
        Hinge::Right
    };
    // (width, height, rows bottom-up)
    let (width, height, rows): (f32, f32, Vec<Row>) = match instance {
        0 => (
            0.6,
            0.8,
            (0..3).map(|_| Row::new(1.0, &[Drawer(Bar)])).collect(),
        ),
        1 => (
            0.8,
            1.0,
            vec![Row::new(
                1.0,
                &[Door(Hinge::Left, Bar), Door(Hinge::Right, Bar)],
            )],
        ),
        2 => (
            0.8,
            0.9,
            vec![
                Row::new(2.0, &[Door(Hinge::Left, Knob), Door(Hinge::Right, Knob)]),
                Row::new(1.0, &[Drawer(Knob), Drawer(Knob)]),
            ],
        ),
        3 => (0.45, 0.7, vec![Row::new(1.0, &[Door(side, Knob)])]),
        4 => (
            0.9,
            0.75,
            (0..3)
                .map(|_| Row::new(1.0, &[Drawer(Knob), Drawer(Knob)]))
                .collect(),
        ),
        5 => (
            0.5,
            0.85,
            vec![
                Row::new(2.5, &[Door(side, Bar)]),
                Row::new(1.0, &[Drawer(Bar)]),
            ],
        ),
        6 => (
            0.6,
            1.1,
            vec![
                Row::new(1.0, &[Drawer(Bar)]),
                Row::new(1.0, &[Drawer(Bar)]),
                Row::new(1.0, &[Drawer(Bar)]),
                Row::new(1.6, &[Front::Flap(Bar)]),
            ],
        ),
        _ => (
            0.8,
            1.7,
            vec![
                Row::new(1.0, &[Drawer(Bar)]),
                Row::new(1.0, &[Drawer(Bar)]),
                Row::new(3.0, &[Door(Hinge::Left, Bar), Door(Hinge::Right, Bar)]),
            ],
        ),
    };
    let width = rng.jitter(width, 0.08);
    let height = rng.jitter(height, 0.08);
    let depth = rng.uniform(0.4, 0.55);
    let plinth = rng.uniform(0.06, 0.1);
    let carcass = Carcass::open_front(
        Vec3::new(-depth, -0.5 * width, plinth),
        Vec3::new(0.0, 0.5 * width, plinth + height),
        0.018,
    );
    let mut base = carcass.shapes();
    base.push(box_between(
        "frame",
        Vec3::new(-depth + 0.02, -0.5 * width + 0.03, 0.0),
        Vec3::new(-0.04, 0.5 * width - 0.03, plinth),
    ));
    let mut b = ObjectBuilder::new(base);
    let style = FrontStyle::sample(&mut rng, 0.02);
    add_fronts(&mut b, &carcass, None, &rows, style);
    b.build(Category::StorageFurniture, instance)
}
