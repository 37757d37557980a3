//! The Where2Act-style baseline (Mo et al. 2021, as the ActAIM paper runs
//! it): per-primitive actionability (Q_p), action proposal (pi) and action
//! scoring (Q) networks, trained on the same collected interactions with
//! success labels from ground-truth motion.
//!
//! It shares the ActAIM model's geometry encoder and heads; only the latent
//! differs: instead of a learned mode z, each primitive has a fixed code, so
//! the three heads become "actionability / proposal / critic for pushing"
//! and "... for pulling". The primitive of an action is read off the action
//! itself: F along the approach axis (into the surface) is a push, F against
//! it (back out) a pull.

use tch::{Device, Kind, Tensor};

use crate::model::LATENT_DIM;

/// Where2Act's primitives that our continuous action space covers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Primitive {
    /// Move along the approach axis, into the surface.
    Push,
    /// Grasp and move back against the approach axis.
    Pull,
}

impl Primitive {
    /// Both, in the order proposals are split.
    pub const ALL: [Primitive; 2] = [Primitive::Push, Primitive::Pull];

    /// The name used in files and tables.
    pub fn name(self) -> &'static str {
        match self {
            Primitive::Push => "push",
            Primitive::Pull => "pull",
        }
    }

    /// The primitive of an action `(quaternion xyzw, p, F)`.
    pub fn of_action(a: &[f32; 10]) -> Self {
        let (x, y, z, w) = (a[0], a[1], a[2], a[3]);
        // The rotated +z axis of a unit quaternion.
        let approach = [
            2.0 * (x * z + w * y),
            2.0 * (y * z - w * x),
            1.0 - 2.0 * (x * x + y * y),
        ];
        let along = approach[0] * a[7] + approach[1] * a[8] + approach[2] * a[9];
        if along > 0.0 {
            Primitive::Push
        } else {
            Primitive::Pull
        }
    }

    /// The fixed latent that stands for the primitive: +1 (push) or -1
    /// (pull) in every dimension, `[n, LATENT_DIM]`.
    pub fn code(self, n: i64, device: Device) -> Tensor {
        let sign = match self {
            Primitive::Push => 1.0,
            Primitive::Pull => -1.0,
        };
        Tensor::ones([n, LATENT_DIM], (Kind::Float, device)) * sign
    }
}

/// The primitive codes of a batch of actions `[B, 10]` (CPU or not).
pub fn codes_of_actions(actions: &Tensor) -> Tensor {
    let device = actions.device();
    let rows: Vec<Vec<f32>> =
        Vec::<Vec<f32>>::try_from(actions.to_device(Device::Cpu)).unwrap_or_default();
    let signs: Vec<f32> = rows
        .iter()
        .map(|r| {
            let mut a = [0f32; 10];
            a.copy_from_slice(&r[..10.min(r.len())]);
            match Primitive::of_action(&a) {
                Primitive::Push => 1.0,
                Primitive::Pull => -1.0,
            }
        })
        .collect();
    let n = signs.len() as i64;
    Tensor::from_slice(&signs)
        .view([n, 1])
        .to_device(device)
        .expand([n, LATENT_DIM], false)
        .contiguous()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn primitives_follow_f_along_the_approach_axis() {
        // Identity rotation: approach is +z.
        let push = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0];
        let pull = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0];
        assert_eq!(Primitive::of_action(&push), Primitive::Push);
        assert_eq!(Primitive::of_action(&pull), Primitive::Pull);
        // 180 degrees about x: approach is -z, so F = -z pushes.
        let flipped = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0];
        assert_eq!(Primitive::of_action(&flipped), Primitive::Push);
        let codes = codes_of_actions(&Tensor::from_slice(&[push, pull].concat()).view([2, 10]));
        assert_eq!(codes.size(), vec![2, LATENT_DIM]);
        assert_eq!(codes.double_value(&[0, 0]), 1.0);
        assert_eq!(codes.double_value(&[1, 5]), -1.0);
    }
}
