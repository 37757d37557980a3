//! The paper's per-task adaptive schedule, as pure functions.
//!
//! Round 0 draws M random actions. Every later round draws `round(eps * M)`
//! random ones and the rest from the task's mixture, fitted on the task's
//! successful actions so far; with no mixture yet (no success) the round is
//! all random. After each round the caller refits with [`refit`] and stores
//! the mixture; the next batch is then a function of (config, surface, task,
//! round, stored mixture) alone, so a restarted coordinator re-derives
//! exactly the batch it had leased.
//!
//! A raw mixture draw is a Gaussian 10-vector; it becomes an action by
//! snapping its point to the nearest visible point, renormalizing its
//! quaternion and its F (the public ActAIM code snaps to the nearest
//! candidate point too). A draw whose quaternion or F is ~0 cannot be
//! normalized and is redrawn.

use glam::{Quat, Vec3};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::action::{Action, direction, from_parts, point, rotation};
use crate::config::SamplerConfig;
use crate::error::{Error, Result};
use crate::gmm::Gmm;
use crate::kdtree::PointIndex;
use crate::random::{random_action, rotation_into, uniform_unit};

/// Below this norm a drawn quaternion or F is too close to zero for its
/// direction to mean anything.
const MIN_NORM: f32 = 1e-3;

/// Mixture draws tried for one action before its rotation and F fall back to
/// the random policy's (the point still comes from the mixture).
const MAX_REDRAWS: usize = 16;

/// Where an action of a batch came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Origin {
    /// The random policy.
    Random,
    /// The task's mixture, component `component`.
    Gmm {
        /// The index of the mixture component drawn from.
        component: usize,
    },
}

/// One action of a round's batch with its origin.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlannedAction {
    /// `(q, p, F)`, unit q and F, p one of the visible points.
    pub action: Action,
    /// Random or which mixture component.
    pub origin: Origin,
}

/// A task's visible object points (world frame), the camera eye they were
/// seen from, and a nearest-point index over them. Build it once per task.
#[derive(Clone, Debug)]
pub struct VisibleSurface {
    points: Vec<Vec3>,
    eye: Vec3,
    index: PointIndex,
}

impl VisibleSurface {
    /// # Errors
    /// [`Error::NoVisiblePoints`] for an empty cloud, [`Error::NotFinite`]
    /// for a NaN/inf point or eye.
    pub fn new(points: Vec<Vec3>, eye: Vec3) -> Result<Self> {
        if points.is_empty() {
            return Err(Error::NoVisiblePoints);
        }
        if let Some(index) = points.iter().position(|p| !p.is_finite()) {
            return Err(Error::NotFinite {
                what: "visible point",
                index,
            });
        }
        if !eye.is_finite() {
            return Err(Error::NotFinite {
                what: "eye",
                index: 0,
            });
        }
        let index = PointIndex::new(&points);
        Ok(Self { points, eye, index })
    }

    /// The visible points.
    pub fn points(&self) -> &[Vec3] {
        &self.points
    }

    /// The camera eye.
    pub fn eye(&self) -> Vec3 {
        self.eye
    }

    /// The visible point nearest to `p` (the first one when `p` is NaN).
    pub fn snap(&self, p: Vec3) -> Vec3 {
        self.points[self.index.nearest(p).unwrap_or(0)]
    }
}

/// The splitmix64 finalizer: a cheap bijective mix of 64 bits.
pub fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of task `task_id`'s batch in round `round` of a campaign.
pub fn round_seed(campaign_seed: u64, task_id: u64, round: u32) -> u64 {
    mix(mix(mix(campaign_seed) ^ task_id) ^ u64::from(round))
}

/// The seed of the mixture refit after round `round` (a stream distinct from
/// the batch's).
pub fn fit_seed(campaign_seed: u64, task_id: u64, round: u32) -> u64 {
    mix(round_seed(campaign_seed, task_id, round) ^ 0x6A09_E667_F3BC_C908)
}

/// The batch of task `task_id` in round `round`: `M` actions, random and
/// mixture ones in [`SamplerConfig::random_count`] proportions (all random in
/// round 0 or when `gmm` is `None`), in a seeded random order so that any
/// prefix of the batch holds both kinds. Deterministic in its arguments.
///
/// # Errors
/// [`Error::InvalidConfig`] when `config` does not validate.
pub fn round_batch(
    config: &SamplerConfig,
    surface: &VisibleSurface,
    task_id: u64,
    round: u32,
    gmm: Option<&Gmm>,
) -> Result<Vec<PlannedAction>> {
    config.validate()?;
    let m = config.actions_per_round;
    let n_random = match gmm {
        Some(_) => config.random_count(round),
        None => m,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(round_seed(config.seed, task_id, round));
    let mut batch = Vec::with_capacity(m);
    for _ in 0..n_random {
        let action =
            random_action(&surface.points, surface.eye, &mut rng).ok_or(Error::NoVisiblePoints)?;
        batch.push(PlannedAction {
            action,
            origin: Origin::Random,
        });
    }
    if let Some(gmm) = gmm {
        for i in 0..m.saturating_sub(n_random) {
            let component = config.equal_split.then_some(i % gmm.k());
            batch.push(gmm_action(gmm, component, surface, &mut rng));
        }
    }
    batch.shuffle(&mut rng);
    Ok(batch)
}

/// Refits task `task_id`'s mixture after round `round` on all its successful
/// actions so far; `Ok(None)` when there is none (the next round is then all
/// random). `dof` sets the default `k_max = 2 * dof + 1`.
///
/// The mixture depends on the set of successes, not on their order: the
/// order a coordinator counts them in follows commit timing across workers,
/// while EM's seeded initialisation and subset pick by position. So they
/// are put in one canonical order (by value) first.
///
/// # Errors
/// [`Error::NotFinite`] for a NaN/inf action, [`Error::InvalidConfig`].
pub fn refit(
    config: &SamplerConfig,
    dof: usize,
    task_id: u64,
    round: u32,
    successes: &[Action],
) -> Result<Option<Gmm>> {
    config.validate()?;
    if successes.is_empty() {
        return Ok(None);
    }
    let options = config.fit_options(dof, fit_seed(config.seed, task_id, round));
    let mut canonical = successes.to_vec();
    canonical.sort_by(|a, b| {
        a.iter()
            .zip(b)
            .map(|(x, y)| x.total_cmp(y))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    Gmm::fit(&canonical, &options).map(Some)
}

/// Turns a raw mixture draw into an action: point snapped onto the surface,
/// unit quaternion, unit F; `None` when q or F is too close to zero.
pub fn clean_draw(raw: &Action, surface: &VisibleSurface) -> Option<Action> {
    let q = rotation(raw);
    let f = direction(raw);
    if !(q.is_finite() && f.is_finite()) || q.length() < MIN_NORM || f.length() < MIN_NORM {
        return None;
    }
    Some(from_parts(
        q.normalize(),
        surface.snap(point(raw)),
        f.normalize(),
    ))
}

fn gmm_action<R: Rng + ?Sized>(
    gmm: &Gmm,
    component: Option<usize>,
    surface: &VisibleSurface,
    rng: &mut R,
) -> PlannedAction {
    let draw = |rng: &mut R| match component {
        Some(k) => (k, gmm.sample_component(k, rng)),
        None => gmm.sample_one(rng),
    };
    let mut last = None;
    for _ in 0..MAX_REDRAWS {
        let (component, raw) = draw(rng);
        if let Some(action) = clean_draw(&raw, surface) {
            return PlannedAction {
                action,
                origin: Origin::Gmm { component },
            };
        }
        last = Some((component, raw));
    }
    // Practically unreachable (it needs 16 draws in a row with |q| or |F|
    // below 1e-3); keep the mixture's point, take the rest from the random
    // policy so the batch is still full and valid.
    let (component, raw) = last.unwrap_or_else(|| draw(rng));
    let p = surface.snap(point(&raw));
    let q: Quat = rotation_into(p - surface.eye, rng);
    PlannedAction {
        action: from_parts(q, p, uniform_unit(rng)),
        origin: Origin::Gmm { component },
    }
}
