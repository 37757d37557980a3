//! Switches: a wall plate on a housing with one to three toggles (revolute,
//! small range, up-down or sideways) or sliders (prismatic, vertical or
//! horizontal). Each toggle or slider is itself a small bar to pinch.

use glam::Vec3;

use crate::parts::{
    BASE, CLEARANCE_M, InstanceRng, ObjectBuilder, PLASTIC_KG_PER_M3, Part, box_between,
};
use crate::{Category, ObjectSpec};

const PLATE_M: f32 = 0.008;
/// How far a toggle or slider sticks out of the plate.
const STICK_OUT_M: f32 = 0.034;

#[derive(Clone, Copy)]
enum Control {
    /// Toggle rocking up and down (about y).
    ToggleUpDown,
    /// Toggle rocking sideways (about z).
    ToggleSideways,
    /// Slider moving up.
    SliderUp,
    /// Slider moving sideways (+y).
    SliderSideways,
}

/// Instance `instance` (< 8).
pub fn generate(instance: u32) -> ObjectSpec {
    use Control::{SliderSideways, SliderUp, ToggleSideways, ToggleUpDown};
    let mut rng = InstanceRng::new(Category::Switch, instance);
    let controls: &[Control] = match instance {
        0 => &[ToggleUpDown],
        1 => &[ToggleUpDown; 2],
        2 => &[ToggleUpDown; 3],
        3 => &[SliderUp],
        4 => &[SliderSideways; 2],
        5 => &[ToggleUpDown, SliderUp],
        6 => &[ToggleSideways],
        _ => &[SliderUp; 3],
    };
    let pitch = rng.uniform(0.055, 0.07);
    let n = controls.len() as f32;
    let plate_w = n * pitch + rng.uniform(0.03, 0.05);
    let plate_h = rng.uniform(0.11, 0.13);
    let housing_h = rng.uniform(0.24, 0.3);
    let zc = housing_h - 0.5 * plate_h - 0.02;
    let half_w = 0.5 * plate_w + 0.02;
    let mut b = ObjectBuilder::new(vec![
        box_between(
            "housing",
            Vec3::new(-0.06, -half_w, 0.0),
            Vec3::new(0.0, half_w, housing_h),
        ),
        box_between(
            "frame",
            Vec3::new(0.0, -0.5 * plate_w, zc - 0.5 * plate_h),
            Vec3::new(PLATE_M, 0.5 * plate_w, zc + 0.5 * plate_h),
        ),
    ]);
    let c = CLEARANCE_M;
    let x0 = PLATE_M + c;
    let x1 = PLATE_M + STICK_OUT_M;
    for (i, control) in controls.iter().enumerate() {
        let y = (i as f32 - 0.5 * (n - 1.0)) * pitch;
        match control {
            ToggleUpDown | ToggleSideways => {
                let bat = vec![box_between(
                    "handle",
                    Vec3::new(x0, y - 0.006, zc - 0.006),
                    Vec3::new(x1, y + 0.006, zc + 0.006),
                )];
                let (axis, swing) = match control {
                    ToggleSideways => (Vec3::Z, rng.uniform(0.3, 0.4)),
                    _ => (Vec3::NEG_Y, rng.uniform(0.3, 0.45)),
                };
                let pivot = Vec3::new(PLATE_M, y, zc);
                b.revolute(
                    BASE,
                    Part::new("toggle", bat, PLASTIC_KG_PER_M3),
                    pivot,
                    axis,
                    (-swing, swing),
                );
            }
            SliderUp | SliderSideways => {
                let travel = rng.uniform(0.025, 0.04);
                let (axis, offset) = match control {
                    SliderSideways => (Vec3::Y, Vec3::new(0.0, -0.5 * travel, 0.0)),
                    _ => (Vec3::Z, Vec3::new(0.0, 0.0, -0.5 * travel)),
                };
                let at = Vec3::new(0.0, y, zc) + offset;
                let knob = vec![box_between(
                    "handle",
                    at + Vec3::new(x0, -0.008, -0.01),
                    at + Vec3::new(x1 + 0.004, 0.008, 0.01),
                )];
                b.prismatic(
                    BASE,
                    Part::new("slider", knob, PLASTIC_KG_PER_M3),
                    axis,
                    (0.0, travel),
                );
            }
        }
    }
    b.build(Category::Switch, instance)
}
