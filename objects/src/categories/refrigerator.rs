//! Refrigerators: a thick-walled carcass on feet with one or two doors
//! (single, top freezer, side by side, French doors) and optional freezer
//! drawers; one minibar.

use glam::Vec3;

use super::fronts::{Front, FrontStyle, Hinge, Row, add_fronts};
use crate::parts::{Carcass, HandleStyle, InstanceRng, ObjectBuilder, box_between};
use crate::{Category, ObjectSpec};

/// Instance `instance` (< 8).
pub fn generate(instance: u32) -> ObjectSpec {
    use Front::{Door, Drawer};
    use HandleStyle::{Bar, Knob};
    let mut rng = InstanceRng::new(Category::Refrigerator, instance);
    let hinge = if rng.chance(0.5) {
        Hinge::Left
    } else {
        Hinge::Right
    };
    let (width, height, rows): (f32, f32, Vec<Row>) = match instance {
        0 => (0.6, 1.5, vec![Row::new(1.0, &[Door(Hinge::Left, Bar)])]),
        1 => (0.65, 1.7, vec![Row::new(1.0, &[Door(Hinge::Right, Bar)])]),
        2 => (
            0.7,
            1.75,
            vec![
                Row::new(3.0, &[Door(hinge, Bar)]),
                Row::new(1.2, &[Door(hinge, Bar)]),
            ],
        ),
        3 => (
            0.9,
            1.8,
            vec![Row::new(
                1.0,
                &[Door(Hinge::Left, Bar), Door(Hinge::Right, Bar)],
            )],
        ),
        4 => (
            0.7,
            1.8,
            vec![
                Row::new(1.0, &[Drawer(Bar)]),
                Row::new(2.5, &[Door(hinge, Bar)]),
            ],
        ),
        5 => (
            0.9,
            1.8,
            vec![
                Row::new(1.0, &[Drawer(Bar)]),
                Row::new(2.2, &[Door(Hinge::Left, Bar), Door(Hinge::Right, Bar)]),
            ],
        ),
        6 => (0.5, 0.8, vec![Row::new(1.0, &[Door(hinge, Knob)])]),
        _ => (
            0.7,
            1.85,
            vec![
                Row::new(1.0, &[Drawer(Bar)]),
                Row::new(0.8, &[Drawer(Bar)]),
                Row::new(2.4, &[Door(hinge, Bar)]),
            ],
        ),
    };
    let width = rng.jitter(width, 0.06);
    let height = rng.jitter(height, 0.05);
    let depth = rng.uniform(0.6, 0.7);
    let feet = 0.05;
    let carcass = Carcass::open_front(
        Vec3::new(-depth, -0.5 * width, feet),
        Vec3::new(0.0, 0.5 * width, feet + height),
        0.04,
    );
    let mut base = carcass.shapes();
    base.push(box_between(
        "frame",
        Vec3::new(-depth + 0.02, -0.5 * width + 0.03, 0.0),
        Vec3::new(-0.06, 0.5 * width - 0.03, feet),
    ));
    let mut b = ObjectBuilder::new(base);
    let style = FrontStyle::sample(&mut rng, 0.05);
    add_fronts(&mut b, &carcass, None, &rows, style);
    b.build(Category::Refrigerator, instance)
}
