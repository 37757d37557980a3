//! Doors: a panel (or two) in a frame of two jambs and a head. Single doors
//! hinged left or right, double doors, a Dutch door (upper and lower
//! leaves), a sliding door, and a door with a top-hung cat flap.

use glam::Vec3;

use super::fronts::Hinge;
use crate::parts::{
    Axis, BASE, CLEARANCE_M, HandleStyle, InstanceRng, ObjectBuilder, Part, box_between, handle,
};
use crate::{Category, ObjectSpec, ShapeSpec};

const JAMB_W_M: f32 = 0.06;
const FRAME_D_M: f32 = 0.12;
const PANEL_M: f32 = 0.04;
/// Height of the handle above the floor.
const HANDLE_Z_M: f32 = 1.0;

/// The door's leaves.
enum Layout {
    Single(Hinge, HandleStyle, Axis),
    Double(HandleStyle),
    Dutch(Hinge, HandleStyle),
    Sliding(HandleStyle),
    CatFlap(Hinge, HandleStyle),
}

/// Instance `instance` (< 8).
pub fn generate(instance: u32) -> ObjectSpec {
    use HandleStyle::{Bar, Knob};
    let mut rng = InstanceRng::new(Category::Door, instance);
    let layout = match instance {
        0 => Layout::Single(Hinge::Left, Bar, Axis::Z),
        1 => Layout::Single(Hinge::Right, Knob, Axis::Z),
        2 => Layout::Double(Bar),
        3 => Layout::Dutch(Hinge::Left, Knob),
        4 => Layout::Sliding(Bar),
        5 => Layout::Single(Hinge::Right, Bar, Axis::Y),
        6 => Layout::CatFlap(Hinge::Left, Bar),
        _ => Layout::Double(Knob),
    };
    let double = matches!(layout, Layout::Double(_));
    let opening_w = if double {
        rng.uniform(1.2, 1.5)
    } else {
        rng.uniform(0.75, 0.95)
    };
    let opening_h = rng.uniform(1.95, 2.08);
    let open_rad = rng.uniform(1.4, 1.7);
    let (y_lo, y_hi) = (-0.5 * opening_w, 0.5 * opening_w);
    let (fx0, fx1) = (-0.5 * FRAME_D_M, 0.5 * FRAME_D_M);
    let mut b = ObjectBuilder::new(vec![
        box_between(
            "frame",
            Vec3::new(fx0, y_lo - JAMB_W_M, 0.0),
            Vec3::new(fx1, y_lo, opening_h),
        ),
        box_between(
            "frame",
            Vec3::new(fx0, y_hi, 0.0),
            Vec3::new(fx1, y_hi + JAMB_W_M, opening_h),
        ),
        box_between(
            "frame",
            Vec3::new(fx0, y_lo - JAMB_W_M, opening_h),
            Vec3::new(fx1, y_hi + JAMB_W_M, opening_h + JAMB_W_M),
        ),
    ]);
    let c = CLEARANCE_M;
    let (z_lo, z_hi) = (0.012, opening_h - c);
    let leaf = |y0: f32, y1: f32, z0: f32, z1: f32| Leaf { y0, y1, z0, z1 };
    match layout {
        Layout::Single(hinge, style, bar_axis) => {
            hinged_leaf(
                &mut b,
                leaf(y_lo + c, y_hi - c, z_lo, z_hi),
                hinge,
                style,
                bar_axis,
                open_rad,
            );
        }
        Layout::Double(style) => {
            hinged_leaf(
                &mut b,
                leaf(y_lo + c, -0.5 * c, z_lo, z_hi),
                Hinge::Left,
                style,
                Axis::Z,
                open_rad,
            );
            hinged_leaf(
                &mut b,
                leaf(0.5 * c, y_hi - c, z_lo, z_hi),
                Hinge::Right,
                style,
                Axis::Z,
                open_rad,
            );
        }
        Layout::Dutch(hinge, style) => {
            let split = HANDLE_Z_M + 0.12;
            hinged_leaf(
                &mut b,
                leaf(y_lo + c, y_hi - c, z_lo, split - 0.5 * c),
                hinge,
                style,
                Axis::Z,
                open_rad,
            );
            let upper = leaf(y_lo + c, y_hi - c, split + 0.5 * c, z_hi);
            hinged_leaf(&mut b, upper, hinge, style, Axis::Z, open_rad);
        }
        Layout::Sliding(style) => {
            // In front of the frame, sliding towards -y across the wall.
            let x0 = fx1 + c;
            let w = opening_w + JAMB_W_M;
            let panel = box_between(
                "panel",
                Vec3::new(x0, y_lo - 0.5 * JAMB_W_M, z_lo),
                Vec3::new(x0 + PANEL_M, y_hi + 0.5 * JAMB_W_M, z_hi),
            );
            let mut shapes = vec![panel];
            shapes.extend(handle(
                style,
                Vec3::new(x0 + PANEL_M, y_hi - 0.06, HANDLE_Z_M),
                Vec3::X,
                Axis::Z,
                0.3,
            ));
            let travel = rng.uniform(0.6, 0.8) * w;
            b.prismatic(BASE, Part::wood("door", shapes), Vec3::NEG_Y, (0.0, travel));
        }
        Layout::CatFlap(hinge, style) => {
            let door = hinged_leaf_with_hole(
                &mut b,
                leaf(y_lo + c, y_hi - c, z_lo, z_hi),
                hinge,
                style,
                open_rad,
            );
            // The flap hangs in the hole on a horizontal top hinge, opening outwards.
            let (hy0, hy1, hz0, hz1) = door.hole;
            let x0 = -0.5 * PANEL_M;
            let flap = vec![
                box_between(
                    "panel",
                    Vec3::new(x0 + 0.01, hy0 + c, hz0 + c),
                    Vec3::new(x0 + 0.03, hy1 - c, hz1 - c),
                ),
                box_between(
                    "handle",
                    Vec3::new(x0 + 0.03, 0.5 * (hy0 + hy1) - 0.05, hz0 + c),
                    Vec3::new(x0 + 0.07, 0.5 * (hy0 + hy1) + 0.05, hz0 + c + 0.015),
                ),
            ];
            let hinge_at = Vec3::new(x0 + 0.03, 0.5 * (hy0 + hy1), hz1 - c);
            b.revolute(
                &door.link,
                Part::new("flap", flap, 1000.0),
                hinge_at,
                Vec3::NEG_Y,
                (0.0, 1.2),
            );
        }
    }
    b.build(Category::Door, instance)
}

/// The y-z extent of one leaf; its thickness is [`PANEL_M`] around x = 0.
#[derive(Clone, Copy)]
struct Leaf {
    y0: f32,
    y1: f32,
    z0: f32,
    z1: f32,
}

/// Hinge y, free-edge y and the direction from the free edge inwards.
fn edges(l: Leaf, hinge: Hinge) -> (f32, f32, f32) {
    match hinge {
        Hinge::Left => (l.y0, l.y1, -1.0),
        Hinge::Right => (l.y1, l.y0, 1.0),
    }
}

fn leaf_handle(l: Leaf, hinge: Hinge, style: HandleStyle, bar_axis: Axis) -> Vec<ShapeSpec> {
    let (_, free_y, inward) = edges(l, hinge);
    let inset = match (style, bar_axis) {
        (HandleStyle::Bar, Axis::Y) => 0.2,
        (HandleStyle::Bar, _) => 0.05,
        _ => 0.06,
    };
    let z = HANDLE_Z_M.clamp(l.z0 + 0.15, l.z1 - 0.15);
    let mount = Vec3::new(0.5 * PANEL_M, free_y + inward * inset, z);
    handle(style, mount, Vec3::X, bar_axis, 0.3)
}

fn hinged_leaf(
    b: &mut ObjectBuilder,
    l: Leaf,
    hinge: Hinge,
    style: HandleStyle,
    bar_axis: Axis,
    open_rad: f32,
) -> String {
    let mut shapes = vec![box_between(
        "panel",
        Vec3::new(-0.5 * PANEL_M, l.y0, l.z0),
        Vec3::new(0.5 * PANEL_M, l.y1, l.z1),
    )];
    shapes.extend(leaf_handle(l, hinge, style, bar_axis));
    let (hinge_y, _, _) = edges(l, hinge);
    let at = Vec3::new(0.5 * PANEL_M, hinge_y, 0.5 * (l.z0 + l.z1));
    b.revolute(
        BASE,
        Part::wood("door", shapes),
        at,
        hinge.door_axis(),
        (0.0, open_rad),
    )
}

struct HoledLeaf {
    link: String,
    /// (y0, y1, z0, z1) of the hole.
    hole: (f32, f32, f32, f32),
}

/// A leaf with a square hole low in its middle, built from four panels.
fn hinged_leaf_with_hole(
    b: &mut ObjectBuilder,
    l: Leaf,
    hinge: Hinge,
    style: HandleStyle,
    open_rad: f32,
) -> HoledLeaf {
    let yc = 0.5 * (l.y0 + l.y1);
    let hole = (yc - 0.14, yc + 0.14, 0.12, 0.4);
    let (x0, x1) = (-0.5 * PANEL_M, 0.5 * PANEL_M);
    let p = |y0: f32, y1: f32, z0: f32, z1: f32| {
        box_between("panel", Vec3::new(x0, y0, z0), Vec3::new(x1, y1, z1))
    };
    let mut shapes = vec![
        p(l.y0, l.y1, l.z0, hole.2),
        p(l.y0, l.y1, hole.3, l.z1),
        p(l.y0, hole.0, hole.2, hole.3),
        p(hole.1, l.y1, hole.2, hole.3),
    ];
    shapes.extend(leaf_handle(l, hinge, style, Axis::Z));
    let (hinge_y, _, _) = edges(l, hinge);
    let at = Vec3::new(x1, hinge_y, 0.5 * (l.z0 + l.z1));
    let link = b.revolute(
        BASE,
        Part::wood("door", shapes),
        at,
        hinge.door_axis(),
        (0.0, open_rad),
    );
    HoledLeaf { link, hole }
}
