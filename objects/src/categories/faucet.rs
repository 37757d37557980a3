//! Faucets: a column on a deck plate with a spout, and one or two levers
//! that swivel (about z) or lift (about a horizontal axis); some with a
//! swivelling spout or a pull-out spray head. Levers are bars to pinch.

use glam::Vec3;

use crate::parts::{
    Axis, BASE, CLEARANCE_M, InstanceRng, METAL_KG_PER_M3, ObjectBuilder, Part, box_between,
    cylinder,
};
use crate::{Category, ObjectSpec, ShapeSpec};

const COL_R_M: f32 = 0.025;
const CAP_R_M: f32 = 0.022;
const CAP_H_M: f32 = 0.02;
const LEVER_W_M: f32 = 0.02;
const LEVER_T_M: f32 = 0.015;
const SPOUT_M: f32 = 0.025;

/// How a lever moves.
#[derive(Clone, Copy, PartialEq)]
enum Lever {
    /// Swivels about z.
    Swivel,
    /// Points forwards, lifts about -y.
    Lift,
    /// Swivels, and lifts on the swivel.
    SwivelLift,
    /// Points sideways (outwards), lifts about +-x.
    SideLift,
}

/// Instance `instance` (< 8).
pub fn generate(instance: u32) -> ObjectSpec {
    let mut rng = InstanceRng::new(Category::Faucet, instance);
    // (lever kind, two levers, spout swivels, pull-out spray head)
    let (lever, two, spout_swivel, spray) = match instance {
        0 => (Lever::Swivel, false, false, false),
        1 => (Lever::Lift, false, false, false),
        2 => (Lever::SwivelLift, false, false, false),
        3 => (Lever::Swivel, true, false, false),
        4 => (Lever::SideLift, true, false, false),
        5 => (Lever::Lift, false, false, true),
        6 => (Lever::Swivel, false, true, false),
        _ => (Lever::Lift, true, false, false),
    };
    let c = CLEARANCE_M;
    let deck_t = 0.03;
    let col_x = -0.14;
    let col_h = rng.uniform(0.15, 0.22);
    let top = deck_t + col_h;
    let spout_z = deck_t + 0.75 * col_h;
    let spout_len = rng.uniform(0.13, 0.17);
    let lever_len = rng.uniform(0.09, 0.12);
    let side = rng.uniform(0.09, 0.12);
    let deck_half_w = if two { side + 0.06 } else { 0.1 };
    let mut base = vec![box_between(
        "frame",
        Vec3::new(-0.22, -deck_half_w, 0.0),
        Vec3::new(-0.04, deck_half_w, deck_t),
    )];
    // The column, split around a swivelling spout's collar.
    let collar = (spout_z - 0.02, spout_z + 0.02);
    if spout_swivel {
        base.push(column(col_x, 0.0, deck_t, collar.0 - c, COL_R_M));
        base.push(column(col_x, 0.0, collar.1 + c, top, COL_R_M));
    } else {
        base.push(column(col_x, 0.0, deck_t, top, COL_R_M));
    }
    let spout_end = col_x + spout_len;
    let spout_shapes = |name: &str, from_x: f32, to_x: f32| {
        vec![
            box_between(
                name,
                Vec3::new(from_x, -0.5 * SPOUT_M, spout_z - 0.5 * SPOUT_M),
                Vec3::new(to_x, 0.5 * SPOUT_M, spout_z + 0.5 * SPOUT_M),
            ),
            box_between(
                name,
                Vec3::new(
                    to_x - SPOUT_M,
                    -0.5 * SPOUT_M,
                    spout_z - 0.5 * SPOUT_M - 0.04,
                ),
                Vec3::new(to_x, 0.5 * SPOUT_M, spout_z - 0.5 * SPOUT_M),
            ),
        ]
    };
    if !spout_swivel && !spray {
        base.extend(spout_shapes("spout", col_x, spout_end));
    }
    if spray {
        base.push(box_between(
            "spout",
            Vec3::new(col_x, -0.5 * SPOUT_M, spout_z - 0.5 * SPOUT_M),
            Vec3::new(spout_end - 0.06, 0.5 * SPOUT_M, spout_z + 0.5 * SPOUT_M),
        ));
    }
    // Side columns for two-lever faucets.
    let lever_ys: Vec<f32> = if two { vec![-side, side] } else { vec![0.0] };
    let lever_top = if two {
        deck_t + rng.uniform(0.05, 0.07)
    } else {
        top
    };
    if two {
        for &y in &lever_ys {
            base.push(column(col_x, y, deck_t, lever_top, 0.02));
        }
    }
    let mut b = ObjectBuilder::new(base);
    let density = 0.5 * METAL_KG_PER_M3;
    let swivel = rng.uniform(0.6, 0.9);
    let lift = rng.uniform(0.6, 1.0);
    for &y in &lever_ys {
        let z0 = lever_top + c;
        let cap = cylinder(
            "cap",
            Vec3::new(col_x, y, z0 + 0.5 * CAP_H_M),
            CAP_R_M,
            CAP_H_M,
            Axis::Z,
        );
        let zl = z0 + 0.5 * CAP_H_M;
        match lever {
            Lever::Swivel => {
                let shapes = vec![cap, forward_bar(col_x, y, zl, lever_len)];
                b.revolute(
                    BASE,
                    Part::new("lever", shapes, density),
                    Vec3::new(col_x, y, z0),
                    Vec3::Z,
                    (-swivel, swivel),
                );
            }
            Lever::Lift => {
                let shapes = vec![cap, forward_bar(col_x, y, zl, lever_len)];
                let pivot = Vec3::new(col_x - CAP_R_M, y, z0);
                b.revolute(
                    BASE,
                    Part::new("lever", shapes, density),
                    pivot,
                    Vec3::NEG_Y,
                    (0.0, lift),
                );
            }
            Lever::SwivelLift => {
                let hub = b.revolute(
                    BASE,
                    Part::new("hub", vec![cap], density),
                    Vec3::new(col_x, y, z0),
                    Vec3::Z,
                    (-swivel, swivel),
                );
                let z1 = z0 + CAP_H_M + c;
                let bar = box_between(
                    "handle",
                    Vec3::new(col_x - 0.01, y - 0.5 * LEVER_W_M, z1),
                    Vec3::new(col_x + lever_len, y + 0.5 * LEVER_W_M, z1 + LEVER_T_M),
                );
                b.revolute(
                    &hub,
                    Part::new("lever", vec![bar], density),
                    Vec3::new(col_x - 0.01, y, z1),
                    Vec3::NEG_Y,
                    (0.0, lift),
                );
            }
            Lever::SideLift => {
                let s = y.signum();
                let bar = box_between(
                    "handle",
                    Vec3::new(col_x - 0.5 * LEVER_W_M, y, zl - 0.5 * LEVER_T_M),
                    Vec3::new(
                        col_x + 0.5 * LEVER_W_M,
                        y + s * lever_len,
                        zl + 0.5 * LEVER_T_M,
                    ),
                );
                let pivot = Vec3::new(col_x, y - s * CAP_R_M, z0);
                b.revolute(
                    BASE,
                    Part::new("lever", vec![cap, bar], density),
                    pivot,
                    Vec3::X * s,
                    (0.0, lift),
                );
            }
        }
    }
    if spout_swivel {
        let mut shapes = spout_shapes("handle", col_x + COL_R_M + c, spout_end);
        shapes.push(cylinder(
            "collar",
            Vec3::new(col_x, 0.0, spout_z),
            COL_R_M + 0.004,
            collar.1 - collar.0,
            Axis::Z,
        ));
        shapes.push(box_between(
            "collar",
            Vec3::new(col_x, -0.5 * SPOUT_M, spout_z - 0.5 * SPOUT_M),
            Vec3::new(col_x + COL_R_M + c, 0.5 * SPOUT_M, spout_z + 0.5 * SPOUT_M),
        ));
        let range = rng.uniform(0.8, 1.2);
        b.revolute(
            BASE,
            Part::new("spout", shapes, density),
            Vec3::new(col_x, 0.0, spout_z),
            Vec3::Z,
            (-range, range),
        );
    }
    if spray {
        let head = cylinder(
            "handle",
            Vec3::new(spout_end - 0.03 + c, 0.0, spout_z),
            0.018,
            0.06,
            Axis::X,
        );
        b.prismatic(
            BASE,
            Part::new("spray_head", vec![head], density),
            Vec3::X,
            (0.0, rng.uniform(0.12, 0.18)),
        );
    }
    b.build(Category::Faucet, instance)
}

/// A vertical cylinder from `z0` to `z1`.
fn column(x: f32, y: f32, z0: f32, z1: f32, radius: f32) -> ShapeSpec {
    cylinder(
        "frame",
        Vec3::new(x, y, 0.5 * (z0 + z1)),
        radius,
        z1 - z0,
        Axis::Z,
    )
}

/// A lever bar from the pivot column forwards (+x), centred at height `z`.
fn forward_bar(x: f32, y: f32, z: f32, len: f32) -> ShapeSpec {
    box_between(
        "handle",
        Vec3::new(x, y - 0.5 * LEVER_W_M, z - 0.5 * LEVER_T_M),
        Vec3::new(x + len, y + 0.5 * LEVER_W_M, z + 0.5 * LEVER_T_M),
    )
}
