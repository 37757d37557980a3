//! The random interaction policy in the simulator: the "random" baseline and
//! the main job's interactions. The draw itself (a point uniform over the
//! visible object points, an orientation uniform among those whose approach
//! goes into the visible surface, F uniform on the sphere) lives in
//! `actaim_sampler`; this module executes it, redrawing start poses inside
//! the object.

use glam::Vec3;
use rand::Rng;

use crate::action::{Action, ActionError};
use crate::config::SimConfig;
use crate::episode::{Outcome, execute};
use crate::error::{Error, Result};
use crate::model::ObjectModel;
use crate::scene::Scene;

/// How often a random action whose start pose lies inside the object is
/// redrawn before giving up (the public ActAIM code rejects such samples too).
pub const MAX_REDRAWS: usize = 10;

/// One random trial: the action executed (if any) and how many were redrawn.
#[derive(Clone, Debug)]
pub struct RandomTrial {
    /// The executed action and its outcome; `None` when every draw started
    /// inside the object or nothing was visible.
    pub executed: Option<(Action, Outcome)>,
    /// Draws rejected because the gripper would have started inside the object.
    pub rejected: usize,
}

/// Draws random actions on `points_world` until one can start outside the
/// object (at most [`MAX_REDRAWS`] + 1 draws) and executes it in a fresh
/// scene of `model` in `state`.
pub fn random_trial<R: Rng + ?Sized>(
    model: &ObjectModel,
    state: u32,
    config: &SimConfig,
    points_world: &[Vec3],
    eye_world: Vec3,
    rng: &mut R,
) -> Result<RandomTrial> {
    let mut rejected = 0;
    for _ in 0..=MAX_REDRAWS {
        let Some(action) = random_action(points_world, eye_world, rng) else {
            break;
        };
        let mut scene = Scene::new(model, state, config)?;
        match execute(&mut scene, &action) {
            Ok(outcome) => {
                return Ok(RandomTrial {
                    executed: Some((action, outcome)),
                    rejected,
                });
            }
            Err(
                Error::InvalidAction(ActionError::StartInsideObject(_)) | Error::Diverged { .. },
            ) => rejected += 1,
            Err(e) => return Err(e),
        }
    }
    Ok(RandomTrial {
        executed: None,
        rejected,
    })
}

/// A random action on `points_world` seen from `eye_world` (the policy's one
/// home is `actaim_sampler::random_action`, which the coordinator uses too);
/// `None` when there is no point to act on.
pub fn random_action<R: Rng + ?Sized>(
    points_world: &[Vec3],
    eye_world: Vec3,
    rng: &mut R,
) -> Option<Action> {
    actaim_sampler::random_action(points_world, eye_world, rng).map(|v| Action::from_vector(&v))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn samples_are_valid_seeded_and_face_the_surface() {
        let pts = [Vec3::new(0.3, 0.0, 0.5), Vec3::new(0.3, 0.2, 0.4)];
        let eye = Vec3::new(2.0, 0.0, 1.0);
        let mut a = ChaCha8Rng::seed_from_u64(7);
        let mut b = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..100 {
            let x = random_action(&pts, eye, &mut a).unwrap();
            assert_eq!(Some(x), random_action(&pts, eye, &mut b));
            assert!(x.validate().is_ok());
            assert!(pts.contains(&x.point));
            assert!(x.approach_axis().dot(x.point - eye) >= 0.0);
        }
        assert!(random_action(&[], eye, &mut a).is_none());
    }
}
