//! Helpers shared by the camera tests.
#![allow(dead_code)]

use glam::{Quat, Vec3};
use parry3d::math::Pose;
use parry3d::shape::SharedShape;

use actaim_camera::{RenderItem, RenderScene};

/// A tiny deterministic generator (no rand dependency).
pub struct Lcg(pub u64);

impl Lcg {
    /// A float in `[0, 1)`.
    pub fn unit(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((self.0 >> 40) as f32) / ((1u64 << 24) as f32)
    }

    /// A float in `[lo, hi)`.
    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.unit()
    }

    /// A random rotation.
    pub fn rotation(&mut self) -> Quat {
        let axis = Vec3::new(
            self.range(-1.0, 1.0),
            self.range(-1.0, 1.0),
            self.range(-1.0, 1.0),
        )
        .normalize_or(Vec3::X);
        Quat::from_axis_angle(axis, self.range(0.0, std::f32::consts::TAU))
    }
}

/// A random-ish scene of rotated boxes, cylinders and balls in a 1.6 m cube
/// around the origin, labels 1..=count.
pub fn random_scene(seed: u64, count: usize) -> RenderScene {
    let mut rng = Lcg(seed);
    let items = (0..count)
        .map(|i| {
            let shape = match i % 3 {
                0 => SharedShape::cuboid(
                    rng.range(0.02, 0.3),
                    rng.range(0.02, 0.3),
                    rng.range(0.02, 0.3),
                ),
                1 => SharedShape::cylinder(rng.range(0.02, 0.3), rng.range(0.02, 0.2)),
                _ => SharedShape::ball(rng.range(0.02, 0.25)),
            };
            let center = Vec3::new(
                rng.range(-0.8, 0.8),
                rng.range(-0.8, 0.8),
                rng.range(-0.8, 0.8),
            );
            RenderItem {
                shape,
                world_from_shape: Pose::from_parts(center, rng.rotation()),
                label: (i + 1) as u16,
            }
        })
        .collect();
    RenderScene { items }
}

/// The distance from a world point to the nearest item with a label `keep`
/// accepts (0 inside).
pub fn distance_to_scene(
    scene: &RenderScene,
    point_world: Vec3,
    keep: impl Fn(u16) -> bool,
) -> f32 {
    scene
        .items
        .iter()
        .filter(|item| keep(item.label))
        .map(|item| {
            item.shape
                .distance_to_point(&item.world_from_shape, point_world, true)
        })
        .fold(f32::INFINITY, f32::min)
}
