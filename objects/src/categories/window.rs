//! Windows: sashes in a frame above a wall stub. Sashes slide (vertically or
//! horizontally, one or both) or swing (side-hung casements, a top-hung
//! awning, double casements).

use glam::Vec3;

use super::fronts::Hinge;
use crate::parts::{
    Axis, BASE, CLEARANCE_M, HandleStyle, InstanceRng, ObjectBuilder, Part, box_between, handle,
};
use crate::{Category, ObjectSpec};

const BOARD_M: f32 = 0.05;
const FRAME_D_M: f32 = 0.08;
const SASH_M: f32 = 0.03;
/// A light (aluminium-framed) sash, averaged over its thickness.
const SASH_KG_PER_M3: f32 = 200.0;
/// The front and back sash planes (x of the sash's back face).
const FRONT_X_M: f32 = -0.006 - SASH_M;
const BACK_X_M: f32 = -0.044 - SASH_M;

enum Layout {
    /// The lower sash slides up in front of a fixed upper pane.
    SingleHung,
    /// Both sashes slide: the lower one up, the upper one down.
    DoubleHung,
    /// One sash slides sideways in front of a fixed pane.
    Slider,
    /// Both sashes slide sideways.
    DoubleSlider,
    Casement(Hinge, HandleStyle),
    DoubleCasement,
    Awning,
}

/// The opening of the frame.
#[derive(Clone, Copy)]
struct Opening {
    y0: f32,
    y1: f32,
    z0: f32,
    z1: f32,
}

/// Instance `instance` (< 8).
pub fn generate(instance: u32) -> ObjectSpec {
    let mut rng = InstanceRng::new(Category::Window, instance);
    let layout = match instance {
        0 => Layout::SingleHung,
        1 => Layout::Slider,
        2 => Layout::Casement(Hinge::Left, HandleStyle::Bar),
        3 => Layout::Awning,
        4 => Layout::DoubleCasement,
        5 => Layout::DoubleHung,
        6 => Layout::Casement(Hinge::Right, HandleStyle::Knob),
        _ => Layout::DoubleSlider,
    };
    let w = rng.uniform(0.6, 1.1);
    let h = rng.uniform(0.6, 1.1);
    let sill = rng.uniform(0.45, 0.6);
    let o = Opening {
        y0: -0.5 * w,
        y1: 0.5 * w,
        z0: sill + BOARD_M,
        z1: sill + BOARD_M + h,
    };
    let (fx0, fx1) = (-FRAME_D_M, 0.0);
    let mut b = ObjectBuilder::new(vec![
        box_between(
            "wall",
            Vec3::new(fx0, o.y0 - BOARD_M, 0.0),
            Vec3::new(fx1, o.y1 + BOARD_M, sill),
        ),
        box_between(
            "frame",
            Vec3::new(fx0, o.y0 - BOARD_M, sill),
            Vec3::new(fx1, o.y1 + BOARD_M, o.z0),
        ),
        box_between(
            "frame",
            Vec3::new(fx0, o.y0 - BOARD_M, o.z1),
            Vec3::new(fx1, o.y1 + BOARD_M, o.z1 + BOARD_M),
        ),
        box_between(
            "frame",
            Vec3::new(fx0, o.y0 - BOARD_M, o.z0),
            Vec3::new(fx1, o.y0, o.z1),
        ),
        box_between(
            "frame",
            Vec3::new(fx0, o.y1, o.z0),
            Vec3::new(fx1, o.y1 + BOARD_M, o.z1),
        ),
    ]);
    let c = CLEARANCE_M;
    let zm = 0.5 * (o.z0 + o.z1);
    let ym = 0.5 * (o.y0 + o.y1);
    let open_rad = rng.uniform(1.0, 1.4);
    match layout {
        Layout::SingleHung | Layout::DoubleHung => {
            let lower = sash(FRONT_X_M, o.y0 + c, o.y1 - c, o.z0 + c, zm + 0.02);
            let upper = sash(BACK_X_M, o.y0 + c, o.y1 - c, zm - 0.02, o.z1 - c);
            let mut lower_shapes = vec![lower];
            lower_shapes.extend(handle(
                HandleStyle::Bar,
                Vec3::new(FRONT_X_M + SASH_M, ym, o.z0 + c + 0.06),
                Vec3::X,
                Axis::Y,
                0.4 * w,
            ));
            b.prismatic(
                BASE,
                Part::new("sash", lower_shapes, SASH_KG_PER_M3),
                Vec3::Z,
                (0.0, 0.3 * h),
            );
            if matches!(layout, Layout::DoubleHung) {
                let mut upper_shapes = vec![upper];
                upper_shapes.extend(handle(
                    HandleStyle::Knob,
                    Vec3::new(BACK_X_M + SASH_M, ym, o.z1 - c - 0.04),
                    Vec3::X,
                    Axis::Y,
                    0.0,
                ));
                b.prismatic(
                    BASE,
                    Part::new("sash", upper_shapes, SASH_KG_PER_M3),
                    Vec3::NEG_Z,
                    (0.0, 0.3 * h),
                );
            } else {
                b.add_to_base(vec![box_between(
                    "frame",
                    Vec3::new(BACK_X_M, o.y0, zm - 0.02),
                    Vec3::new(BACK_X_M + SASH_M, o.y1, o.z1),
                )]);
            }
        }
        Layout::Slider | Layout::DoubleSlider => {
            let right = sash(FRONT_X_M, ym - 0.02, o.y1 - c, o.z0 + c, o.z1 - c);
            let mut right_shapes = vec![right];
            right_shapes.extend(handle(
                HandleStyle::Bar,
                Vec3::new(FRONT_X_M + SASH_M, o.y1 - c - 0.05, zm),
                Vec3::X,
                Axis::Z,
                0.4 * h,
            ));
            // Far enough to open, short of the other sash's handle.
            let travel = 0.5 * w - 0.12;
            b.prismatic(
                BASE,
                Part::new("sash", right_shapes, SASH_KG_PER_M3),
                Vec3::NEG_Y,
                (0.0, travel),
            );
            if matches!(layout, Layout::DoubleSlider) {
                let left = sash(BACK_X_M, o.y0 + c, ym + 0.02, o.z0 + c, o.z1 - c);
                let mut left_shapes = vec![left];
                left_shapes.extend(handle(
                    HandleStyle::Knob,
                    Vec3::new(BACK_X_M + SASH_M, o.y0 + c + 0.04, zm),
                    Vec3::X,
                    Axis::Z,
                    0.0,
                ));
                b.prismatic(
                    BASE,
                    Part::new("sash", left_shapes, SASH_KG_PER_M3),
                    Vec3::Y,
                    (0.0, travel),
                );
            } else {
                b.add_to_base(vec![box_between(
                    "frame",
                    Vec3::new(BACK_X_M, o.y0, o.z0),
                    Vec3::new(BACK_X_M + SASH_M, ym + 0.02, o.z1),
                )]);
            }
        }
        Layout::Casement(hinge, style) => {
            casement(&mut b, o, hinge, style, open_rad);
        }
        Layout::DoubleCasement => {
            let left = Opening { y1: ym, ..o };
            let right = Opening { y0: ym, ..o };
            casement(&mut b, left, Hinge::Left, HandleStyle::Knob, open_rad);
            casement(&mut b, right, Hinge::Right, HandleStyle::Knob, open_rad);
        }
        Layout::Awning => {
            let x1 = FRONT_X_M + SASH_M;
            let mut shapes = vec![sash(FRONT_X_M, o.y0 + c, o.y1 - c, o.z0 + c, o.z1 - c)];
            shapes.extend(handle(
                HandleStyle::Bar,
                Vec3::new(x1, ym, o.z0 + c + 0.05),
                Vec3::X,
                Axis::Y,
                0.4 * w,
            ));
            b.revolute(
                BASE,
                Part::new("sash", shapes, SASH_KG_PER_M3),
                Vec3::new(x1, ym, o.z1 - c),
                Vec3::NEG_Y,
                (0.0, 0.8 * open_rad),
            );
        }
    }
    b.build(Category::Window, instance)
}

/// A sash panel with its back face at `x0`.
fn sash(x0: f32, y0: f32, y1: f32, z0: f32, z1: f32) -> crate::ShapeSpec {
    box_between(
        "panel",
        Vec3::new(x0, y0, z0),
        Vec3::new(x0 + SASH_M, y1, z1),
    )
}

/// A side-hung sash filling `o` (minus clearance), swinging outwards.
fn casement(b: &mut ObjectBuilder, o: Opening, hinge: Hinge, style: HandleStyle, open_rad: f32) {
    let c = CLEARANCE_M;
    let x1 = FRONT_X_M + SASH_M;
    let (y0, y1) = (o.y0 + c, o.y1 - c);
    let (hinge_y, free_y, inward) = match hinge {
        Hinge::Left => (y0, y1, -1.0),
        Hinge::Right => (y1, y0, 1.0),
    };
    let zm = 0.5 * (o.z0 + o.z1);
    let mut shapes = vec![sash(FRONT_X_M, y0, y1, o.z0 + c, o.z1 - c)];
    shapes.extend(handle(
        style,
        Vec3::new(x1, free_y + inward * 0.05, zm),
        Vec3::X,
        Axis::Z,
        0.3 * (o.z1 - o.z0),
    ));
    b.revolute(
        BASE,
        Part::new("sash", shapes, SASH_KG_PER_M3),
        Vec3::new(x1, hinge_y, zm),
        hinge.door_axis(),
        (0.0, open_rad),
    );
}
