//! The random interaction policy: the paper's round 0 of the adaptive
//! collection and the eps share of every later round.
//!
//! A random action is
//! - a point uniform over the task's visible object points,
//! - an orientation uniform among those whose approach axis (the gripper's
//!   rotated +z) goes *into* the visible surface, i.e. away from the camera:
//!   `dot(approach, point - eye) >= 0`,
//! - a direction F uniform on the unit sphere.
//!
//! "Uniform orientation conditioned on the half-space" is exact here: the
//! Haar measure on SO(3) factors into a uniform approach axis on the sphere
//! and a uniform roll about it, so conditioning on the approach's half-space
//! leaves a uniform approach on the hemisphere and a uniform roll.
//!
//! This is the coordinator's copy of the policy and is self-contained (glam
//! and rand only), so that the sampler never depends on the simulator. The
//! action is the plain 10-vector of [`crate::Action`].

use glam::{Mat3, Quat, Vec3};
use rand::Rng;

use crate::action::{Action, from_parts};

/// A unit vector uniform on the sphere (rejection from the cube: exact and
/// cheaper than trigonometry; the tiny-radius guard keeps the division sane).
pub fn uniform_unit<R: Rng + ?Sized>(rng: &mut R) -> Vec3 {
    loop {
        let v = Vec3::new(
            rng.random_range(-1.0..=1.0),
            rng.random_range(-1.0..=1.0),
            rng.random_range(-1.0..=1.0),
        );
        let n2 = v.length_squared();
        if n2 > 1e-4 && n2 <= 1.0 {
            return v / n2.sqrt();
        }
    }
}

/// A rotation uniform among those whose approach axis (rotated +z) has a
/// non-negative component along `into`; any rotation when `into` is zero.
/// The fingers close along the rotated +y, uniform in roll about the approach.
pub fn rotation_into<R: Rng + ?Sized>(into: Vec3, rng: &mut R) -> Quat {
    let mut z = uniform_unit(rng);
    if z.dot(into) < 0.0 {
        z = -z;
    }
    let roll = rng.random_range(0.0..std::f32::consts::TAU);
    let e1 = z.any_orthonormal_vector();
    let e2 = z.cross(e1);
    let y = e1 * roll.cos() + e2 * roll.sin();
    let x = y.cross(z);
    Quat::from_mat3(&Mat3::from_cols(x, y, z)).normalize()
}

/// A random action on one of `points` (world frame) seen from `eye_world`;
/// `None` when there is no point to act on.
///
/// The draw order (point, approach, roll, F) is part of the contract: the
/// same rng state gives the same action.
pub fn random_action<R: Rng + ?Sized>(
    points: &[Vec3],
    eye_world: Vec3,
    rng: &mut R,
) -> Option<Action> {
    if points.is_empty() {
        return None;
    }
    let point = points[rng.random_range(0..points.len())];
    let rotation = rotation_into(point - eye_world, rng);
    Some(from_parts(rotation, point, uniform_unit(rng)))
}

/// A standard normal variate (Box-Muller; rand 0.9 without rand_distr has
/// none). In f64 because the mixture samples in f64.
pub fn standard_normal<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    // 1 - u is in (0, 1], so the log is finite.
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::action::{approach_axis, direction, point, rotation};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn cloud() -> Vec<Vec3> {
        (0..50)
            .map(|i| {
                let t = i as f32 * 0.37;
                Vec3::new(0.3 + 0.1 * t.sin(), 0.2 * t.cos(), 0.5 + 0.01 * i as f32)
            })
            .collect()
    }

    #[test]
    fn actions_are_unit_on_points_and_face_the_surface() {
        let pts = cloud();
        let eye = Vec3::new(2.0, 0.3, 1.2);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..2000 {
            let a = random_action(&pts, eye, &mut rng).unwrap();
            assert!(a.iter().all(|v| v.is_finite()));
            assert!((rotation(&a).length() - 1.0).abs() < 1e-5);
            assert!((direction(&a).length() - 1.0).abs() < 1e-5);
            assert!(
                pts.contains(&point(&a)),
                "point not one of the visible points"
            );
            let into = (point(&a) - eye).normalize();
            assert!(
                approach_axis(&a).dot(into) >= -1e-5,
                "approach faces the camera"
            );
        }
        assert!(random_action(&[], eye, &mut rng).is_none());
    }

    #[test]
    fn same_seed_same_actions_other_seed_other_actions() {
        let pts = cloud();
        let eye = Vec3::new(2.0, 0.0, 1.0);
        let draw = |seed| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            (0..20)
                .map(|_| random_action(&pts, eye, &mut rng).unwrap())
                .collect::<Vec<_>>()
        };
        assert_eq!(draw(3), draw(3));
        assert_ne!(draw(3), draw(4));
    }

    /// Uniform on the hemisphere means E[cos] = 1/2 for the approach; a
    /// uniform roll and a uniform F average to zero.
    #[test]
    fn orientation_and_direction_are_uniform() {
        let into = Vec3::new(-1.0, 0.2, 0.1).normalize();
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let n = 20_000;
        let (mut cos, mut fingers, mut f) = (0.0, Vec3::ZERO, Vec3::ZERO);
        for _ in 0..n {
            let q = rotation_into(into, &mut rng);
            let z = q * Vec3::Z;
            cos += z.dot(into);
            // The finger axis, expressed in a frame that removes the approach,
            // averages to zero only if the roll is uniform.
            let y = q * Vec3::Y;
            let e1 = z.any_orthonormal_vector();
            fingers += Vec3::new(y.dot(e1), y.dot(z.cross(e1)), 0.0);
            f += uniform_unit(&mut rng);
        }
        let n = n as f32;
        assert!((cos / n - 0.5).abs() < 0.01, "E[cos] = {}", cos / n);
        assert!((fingers / n).length() < 0.02, "roll mean {:?}", fingers / n);
        assert!((f / n).length() < 0.02, "F mean {:?}", f / n);
    }

    #[test]
    fn standard_normal_has_unit_variance() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let xs: Vec<f64> = (0..50_000).map(|_| standard_normal(&mut rng)).collect();
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64;
        assert!(xs.iter().all(|x| x.is_finite()));
        assert!(
            mean.abs() < 0.02 && (var - 1.0).abs() < 0.03,
            "{mean} {var}"
        );
    }
}
