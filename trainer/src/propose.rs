//! Inference: what a trained model proposes for one observation.
//!
//! ActAIM proposes by drawing a mode z (from the prior N(0, I), from the
//! goal-conditional net, or, for the Where2Act-style baseline, a
//! primitive's code), scoring every visible point with Q_p, drawing a point
//! among the best-scored ones, and taking (R, F) from the policy there.

use std::sync::Arc;

use rand::Rng;
use serde::{Deserialize, Serialize};
use tch::{Device, Kind, Tensor};

use crate::data::TaskData;
use crate::goal_cue::{CUE_DIM, cues};
use crate::model::{Inputs, LATENT_DIM};
use crate::train::LoadedModel;
use crate::where2act::Primitive;

/// How proposals are drawn from a trained model: inference settings, chosen
/// on the validation split (`actaim tune`), never on the test splits.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ProposalSettings {
    /// The share of the visible points, best Q_p first, that a proposal's
    /// point is drawn from (weighted by Q_p): sharp enough to follow the
    /// model, broad enough that one z does not give one point only.
    pub top_fraction: f64,
    /// The standard deviation of the prior's latents (the prior is
    /// N(0, I); below 1 draws modes nearer its centre, as a CVAE's
    /// "temperature").
    pub latent_scale: f32,
    /// Prior latents drawn per proposal, of which one is kept (1: every
    /// drawn latent is used). With k > 1, `n * k` latents are drawn and
    /// `n` kept without replacement, each with a weight equal to the mean
    /// Q_p of its top-fraction points: the model's own estimate that a
    /// proposal under that mode succeeds. The kept latents then follow
    /// p(z | o, success), proportional to p(z) P(success | z, o) (sampling
    /// importance resampling), the paper's mode selector P(z | o) that
    /// leaves out the modes infeasible in this state.
    #[serde(default = "one")]
    pub latent_candidates: usize,
    /// (R, F) candidates per proposal, of which the one the critic Q
    /// scores best is kept (1: the policy's own). The first candidate is
    /// the policy's; the others perturb it at several spreads (see
    /// [`ACTION_SPREADS`]) and keep its primitive (F into or out of the
    /// surface), so the critic refines the action without changing what
    /// kind of motion the mode asked for. Where2Act's inference does the
    /// same with its actor and critic. Tried on the validation split, it
    /// lowered every model's ssr (README, Evaluation): the critic does not
    /// rank actions well enough, so the default is 1.
    #[serde(default = "one")]
    pub action_candidates: usize,
}

fn one() -> usize {
    1
}

/// ActAIM's settings: the best validation ssr of `actaim tune` (README,
/// Evaluation, on all 324 validation observations). The top fraction 0.2:
/// on the heads that read the posterior's mean (seed 0's models, AVX2),
/// top fractions 0.01 / 0.2 / 0.4 gave 53.9 / 53.9 / 50.9 % ssr, with eta
/// 36.0 / 42.5 / 42.7 and H 21.0 / 28.0 / 28.4: 0.2 gains the successes
/// of 0.01 at nearly the modes of 0.4 (docs/results/tune/
/// validation-avx2-goal-region.md). On the PointNet++ model before it,
/// 0.4 was best of 0.05 to 1. The latent scale 0.1: since the heads train
/// on the posterior's mean (`model.rs`), whose spread is far below the
/// prior's, draws near the prior's centre are the latents they know
/// (scales 1 / 0.5 / 0.25 / 0.1 at top fraction 0.4: 43.7 / 47.9 / 49.9 /
/// 50.9 % ssr).
impl Default for ProposalSettings {
    fn default() -> Self {
        Self {
            top_fraction: 0.2,
            latent_scale: 0.1,
            latent_candidates: 1,
            action_candidates: 1,
        }
    }
}

impl ProposalSettings {
    /// The Where2Act-style baseline's settings, its own best validation
    /// ssr (its primitives' codes are fixed, so only the top fraction
    /// applies). 0.2 since it trains four epochs: over 0.01 / 0.05 / 0.1 /
    /// 0.2 / 0.4, at seeds 0 to 2, the mean was 34.4 / 35.3 / 35.1 / 37.9 /
    /// 35.5 %, and 0.2 beat 0.01 at every seed (docs/results/tune/
    /// validation-avx512-where2act-top-fraction.md). 0.01 was chosen on
    /// the two-epoch models of 0c5e6a3.
    pub fn where2act() -> Self {
        Self {
            top_fraction: 0.2,
            latent_scale: 1.0,
            latent_candidates: 1,
            action_candidates: 1,
        }
    }

    /// These settings with another top fraction and action candidates:
    /// the two that apply to every model, whose latents are fixed (the
    /// goal model's, Where2Act's) or not.
    pub fn drawing(self, top_fraction: f64, action_candidates: usize) -> Self {
        Self {
            top_fraction,
            action_candidates,
            ..self
        }
    }

    /// The goal model's settings (Table II): its latent is the goal's own,
    /// one z for all of an observation's proposals, so only the top
    /// fraction applies. 0.4: with the goal region, the validation split's
    /// mean goal success over both tasks is 39.7 % at 0.4, 39.3 at 0.2 and
    /// 38.1 at 0.01 (README, Evaluation).
    pub fn goal() -> Self {
        Self {
            top_fraction: 0.4,
            latent_scale: 1.0,
            latent_candidates: 1,
            action_candidates: 1,
        }
    }

    /// `Ok` if both settings are usable: a share in (0, 1], a finite scale
    /// above 0.
    ///
    /// # Errors
    /// A message naming the bad setting.
    pub fn check(&self) -> std::result::Result<(), String> {
        let share = self.top_fraction > 0.0 && self.top_fraction <= 1.0;
        if !share {
            return Err(format!(
                "top fraction must be in (0, 1], got {}",
                self.top_fraction
            ));
        }
        let scale = self.latent_scale.is_finite() && self.latent_scale > 0.0;
        if !scale {
            return Err(format!(
                "latent scale must be finite and above 0, got {}",
                self.latent_scale
            ));
        }
        if !(1..=64).contains(&self.latent_candidates) {
            return Err(format!(
                "latent candidates must be 1 to 64, got {}",
                self.latent_candidates
            ));
        }
        if !(1..=256).contains(&self.action_candidates) {
            return Err(format!(
                "action candidates must be 1 to 256, got {}",
                self.action_candidates
            ));
        }
        Ok(())
    }
}

/// Rows of (point, z) pairs scored at once: bounds memory, and keeps each
/// layer's activations (rows x 64 floats, 2 MB) in the cache between
/// layers. On 42 observations (2 cores, AMD EPYC) the evaluation's
/// proposals took 46 s at 65,536 rows and 42 s at 2,048; 8,192 took 38-41 s
/// in runs with twice the goal proposals (a rough comparison).
const CHUNK_ROWS: i64 = 8_192;

/// Points a candidate latent is weighed on (evenly spaced over the
/// visible ones): the mean of the best 20 % of 256 points estimates that
/// of all of them closely enough to tell feasible modes from infeasible
/// ones, at a quarter or less of the cost of scoring every point.
const CANDIDATE_POINTS: usize = 256;

/// The standard deviations of the Gaussian noise added to the policy's
/// unit quaternion and unit F (each then normalised again) for the action
/// candidates after the first, in turn: from a nudge of a few degrees to
/// nearly a fresh direction, so that neither a near-miss of the policy nor
/// an action far from its average is out of reach.
pub const ACTION_SPREADS: [f32; 4] = [0.1, 0.3, 1.0, 3.0];

/// One observation's tensors and per-point features, computed once.
pub struct Prepared {
    inputs: Inputs,
    /// `[P, 3]` visible points (world).
    points: Tensor,
    /// `[P, F]` their features.
    features: Tensor,
    /// The points, on the CPU.
    pub cloud: Vec<[f32; 3]>,
}

impl Prepared {
    /// Visible points.
    pub fn len(&self) -> usize {
        self.cloud.len()
    }

    /// Whether nothing of the object is visible.
    pub fn is_empty(&self) -> bool {
        self.cloud.is_empty()
    }

    /// The observation with only the visible points `keep` (indices into
    /// [`Prepared::cloud`]) as candidate contact points; their features
    /// are the ones computed for the whole observation.
    pub fn subset(&self, keep: &[usize]) -> Prepared {
        let idx: Vec<i64> = keep.iter().map(|&i| i as i64).collect();
        let idx = Tensor::from_slice(&idx).to_device(self.points.device());
        Prepared {
            inputs: self.inputs.shallow_clone(),
            points: self.points.index_select(0, &idx),
            features: self.features.index_select(0, &idx),
            cloud: keep.iter().map(|&i| self.cloud[i]).collect(),
        }
    }
}

impl LoadedModel {
    /// The device the model lives on.
    pub fn device(&self) -> Device {
        self.vs.device()
    }

    /// Prepares one observation: its tensors and every visible point's
    /// features.
    pub fn prepare(&self, task: Arc<TaskData>) -> Prepared {
        let device = self.device();
        let cloud = task.cloud.clone();
        let inputs = Inputs::of_tasks(vec![task], device);
        let flat: Vec<f32> = cloud.iter().flatten().copied().collect();
        let points = Tensor::from_slice(&flat)
            .view([cloud.len() as i64, 3])
            .to_device(device);
        let features = tch::no_grad(|| {
            let index = Tensor::zeros([cloud.len() as i64], (Kind::Int64, device));
            self.model.point_features(&inputs, &index, &points)
        });
        Prepared {
            inputs,
            points,
            features,
            cloud,
        }
    }

    /// `n` modes from the prior N(0, scale^2 I), drawn from `rng`
    /// (deterministic whatever libtorch's own generator did before).
    pub fn prior_latents<R: Rng + ?Sized>(&self, n: usize, scale: f32, rng: &mut R) -> Tensor {
        let values: Vec<f32> = (0..n * LATENT_DIM as usize)
            .map(|_| scale * standard_normal(rng))
            .collect();
        Tensor::from_slice(&values)
            .view([n as i64, LATENT_DIM])
            .to_device(self.device())
    }

    /// The goal-conditional mode for reaching `goal_depth` (normalised for
    /// the encoder, `H*W`) from the prepared observation, `[1, LATENT_DIM]`;
    /// `None` if the model was not fine-tuned for goals.
    pub fn goal_latent(&self, prepared: &Prepared, goal_depth: &[f32]) -> Option<Tensor> {
        let goal = self.goal.as_ref()?;
        let side = (goal_depth.len() as f64).sqrt().round() as i64;
        Some(tch::no_grad(|| {
            let e0 = self.encoder.forward(&prepared.inputs.depth_before);
            let g = Tensor::from_slice(goal_depth)
                .view([1, 1, side, side])
                .to_device(self.device());
            let e1 = self.encoder.forward(&g);
            goal.forward(&e0, &e1)
        }))
    }

    /// Q_p in (0, 1) of every visible point under each latent: `[n, P]`.
    /// Each distinct latent is scored once: a primitive's code or a goal's
    /// latent is the same for every proposal, and its scores with it.
    pub fn point_scores(&self, prepared: &Prepared, z: &Tensor) -> Tensor {
        let n = z.size()[0];
        let p = prepared.len() as i64;
        if p == 0 || n == 0 {
            return Tensor::zeros([n, p], (Kind::Float, self.device()));
        }
        let (distinct, of_row) = distinct_rows(z);
        if distinct.len() < n as usize {
            let device = z.device();
            let pick = Tensor::from_slice(&distinct).to_device(device);
            let scores = self.score_points(prepared, &z.index_select(0, &pick));
            return scores.index_select(0, &Tensor::from_slice(&of_row).to_device(device));
        }
        self.score_points(prepared, z)
    }

    fn score_points(&self, prepared: &Prepared, z: &Tensor) -> Tensor {
        self.score_features(&prepared.features, z)
    }

    /// Q_p in (0, 1) of the points with features `features` (`[P, F]`)
    /// under each latent: `[n, P]`, in chunks of about `CHUNK_ROWS` pairs.
    fn score_features(&self, features: &Tensor, z: &Tensor) -> Tensor {
        let n = z.size()[0];
        let p = features.size()[0];
        let per_chunk = (CHUNK_ROWS / p).max(1);
        tch::no_grad(|| {
            let mut rows = Vec::new();
            let mut start = 0;
            while start < n {
                let m = per_chunk.min(n - start);
                let zs = z.narrow(0, start, m);
                rows.push(self.model.q_point_logits_grid(features, &zs).sigmoid());
                start += m;
            }
            Tensor::cat(&rows, 0)
        })
    }

    /// One proposal per latent row of `z`: a point drawn among the
    /// `settings.top_fraction` best by Q_p (weighted by Q_p), then the
    /// policy's (R, F) there, or the best by Q of
    /// `settings.action_candidates` around it. Actions are
    /// `(quaternion xyzw, p, F)`; none when no point is visible.
    pub fn propose<R: Rng + ?Sized>(
        &self,
        prepared: &Prepared,
        z: &Tensor,
        settings: &ProposalSettings,
        rng: &mut R,
    ) -> Vec<[f32; 10]> {
        let top_fraction = settings.top_fraction;
        if prepared.is_empty() {
            return Vec::new();
        }
        let scores = self.point_scores(prepared, z).to_device(Device::Cpu);
        let scores: Vec<Vec<f32>> = Vec::<Vec<f32>>::try_from(scores).unwrap_or_default();
        let chosen: Vec<i64> = scores
            .iter()
            .map(|row| draw_top_point(row, top_fraction, rng) as i64)
            .collect();
        let device = self.device();
        let idx = Tensor::from_slice(&chosen).to_device(device);
        let (quat, f) = tch::no_grad(|| {
            let vp = prepared.features.index_select(0, &idx);
            let p = prepared.points.index_select(0, &idx);
            self.model.policy(&vp, z, &p)
        });
        let actions = actions_at(prepared, &chosen, &quat, &f);
        if settings.action_candidates <= 1 {
            return actions;
        }
        self.best_by_critic(prepared, z, &idx, &actions, settings.action_candidates, rng)
    }

    /// One proposal per row of `z` (the goal's latent) toward the goal image
    /// `goal_depth` (normalised for the encoder, `H*W`). With the goal-cue
    /// heads ([`crate::goal_cue`]): a point drawn among the
    /// `settings.top_fraction` best by their Q_p, weighted by it, then
    /// their policy's (R, F) there, both reading what the goal image shows
    /// at the point. Without them, [`LoadedModel::propose`]. Either way one
    /// draw of `rng` per proposal.
    pub fn propose_toward<R: Rng + ?Sized>(
        &self,
        prepared: &Prepared,
        z: &Tensor,
        goal_depth: &[f32],
        settings: &ProposalSettings,
        rng: &mut R,
    ) -> Vec<[f32; 10]> {
        let (Some(heads), Some(task)) = (&self.cue, prepared.inputs.tasks.first()) else {
            return self.propose(prepared, z, settings, rng);
        };
        if prepared.is_empty() {
            return Vec::new();
        }
        let device = self.device();
        let p = prepared.len() as i64;
        let cue = Tensor::from_slice(&cues(task, goal_depth, &prepared.cloud))
            .view([p, CUE_DIM])
            .to_device(device);
        let (distinct, of_row) = distinct_rows(z);
        let scores: Vec<Vec<f32>> = distinct
            .iter()
            .map(|&d| {
                let zd = z.narrow(0, d, 1).expand([p, LATENT_DIM], false);
                let s =
                    tch::no_grad(|| heads.q_point_logit(&prepared.features, &zd, &cue).sigmoid());
                Vec::<f32>::try_from(s.to_device(Device::Cpu)).unwrap_or_default()
            })
            .collect();
        let chosen: Vec<i64> = of_row
            .iter()
            .map(|&k| draw_top_point(&scores[k as usize], settings.top_fraction, rng) as i64)
            .collect();
        let idx = Tensor::from_slice(&chosen).to_device(device);
        let (quat, f) = tch::no_grad(|| {
            heads.policy(
                &prepared.features.index_select(0, &idx),
                z,
                &cue.index_select(0, &idx),
                &prepared.points.index_select(0, &idx),
            )
        });
        actions_at(prepared, &chosen, &quat, &f)
    }

    /// Each of `actions` (the policy's, at the points `idx` under the rows
    /// of `z`) replaced by the best by Q of `k` candidates: itself and
    /// `k - 1` perturbations of it that keep its primitive.
    fn best_by_critic<R: Rng + ?Sized>(
        &self,
        prepared: &Prepared,
        z: &Tensor,
        idx: &Tensor,
        actions: &[[f32; 10]],
        k: usize,
        rng: &mut R,
    ) -> Vec<[f32; 10]> {
        let candidates: Vec<[f32; 10]> = actions
            .iter()
            .flat_map(|a| {
                let mut out = vec![*a];
                out.extend(
                    (1..k)
                        .map(|j| perturbed(a, ACTION_SPREADS[(j - 1) % ACTION_SPREADS.len()], rng)),
                );
                out
            })
            .collect();
        let n = actions.len() as i64;
        let kk = k as i64;
        let quat: Vec<f32> = candidates.iter().flat_map(|c| c[0..4].to_vec()).collect();
        let f: Vec<f32> = candidates.iter().flat_map(|c| c[7..10].to_vec()).collect();
        let device = self.device();
        let q = tch::no_grad(|| {
            let vp = prepared
                .features
                .index_select(0, idx)
                .repeat_interleave_self_int(kk, 0, None);
            let zr = z.repeat_interleave_self_int(kk, 0, None);
            let quat = Tensor::from_slice(&quat)
                .view([n * kk, 4])
                .to_device(device);
            let f = Tensor::from_slice(&f).view([n * kk, 3]).to_device(device);
            self.model.q_logit(&vp, &zr, &quat, &f)
        });
        let q: Vec<f32> = Vec::<f32>::try_from(q.to_device(Device::Cpu)).unwrap_or_default();
        if q.len() != candidates.len() {
            return actions.to_vec();
        }
        candidates
            .chunks(k)
            .zip(q.chunks(k))
            .map(|(cands, scores)| cands[first_best(scores)])
            .collect()
    }

    /// `n` proposals under modes from the prior, `settings.latent_candidates`
    /// drawn per kept mode (see [`ProposalSettings::latent_candidates`]):
    /// the kept latents `[n, LATENT_DIM]` and one proposal per latent. With
    /// one candidate it draws exactly what `prior_latents` then `propose`
    /// draw.
    pub fn propose_from_prior<R: Rng + ?Sized>(
        &self,
        prepared: &Prepared,
        n: usize,
        settings: &ProposalSettings,
        rng: &mut R,
    ) -> (Tensor, Vec<[f32; 10]>) {
        let k = settings.latent_candidates.max(1);
        let drawn = self.prior_latents(n * k, settings.latent_scale, rng);
        if k == 1 || prepared.is_empty() {
            let z = drawn.narrow(0, 0, n as i64);
            let proposals = self.propose(prepared, &z, settings, rng);
            return (z, proposals);
        }
        // Each candidate is weighed on an evenly spaced subset of the
        // points: scoring every point under every candidate would cost k
        // times the proposals' scoring, the evaluation's largest part.
        let device = self.device();
        let step = prepared.len().div_ceil(CANDIDATE_POINTS);
        let subset: Vec<i64> = (0..prepared.len())
            .step_by(step)
            .map(|i| i as i64)
            .collect();
        let features = prepared
            .features
            .index_select(0, &Tensor::from_slice(&subset).to_device(device));
        let scores = self
            .score_features(&features, &drawn)
            .to_device(Device::Cpu);
        let scores: Vec<Vec<f32>> = Vec::<Vec<f32>>::try_from(scores).unwrap_or_default();
        let weights: Vec<f64> = scores
            .iter()
            .map(|row| top_share_mean(row, settings.top_fraction))
            .collect();
        let kept = weighted_without_replacement(&weights, n, rng);
        let idx: Vec<i64> = kept.iter().map(|&i| i as i64).collect();
        let z = drawn.index_select(0, &Tensor::from_slice(&idx).to_device(device));
        let proposals = self.propose(prepared, &z, settings, rng);
        (z, proposals)
    }
}

/// The actions `(quaternion xyzw, p, F)` at the visible points `chosen`
/// (indices into `prepared.cloud`) with the policy's rows `quat` and `f`.
fn actions_at(prepared: &Prepared, chosen: &[i64], quat: &Tensor, f: &Tensor) -> Vec<[f32; 10]> {
    let rows = |t: &Tensor| Vec::<Vec<f32>>::try_from(t.to_device(Device::Cpu)).unwrap_or_default();
    let (quat, f) = (rows(quat), rows(f));
    chosen
        .iter()
        .zip(quat.iter().zip(&f))
        .map(|(&i, (q, f))| {
            let p = prepared.cloud[i as usize];
            [q[0], q[1], q[2], q[3], p[0], p[1], p[2], f[0], f[1], f[2]]
        })
        .collect()
}

/// The index of the first highest of `scores` (ties keep the earliest, the
/// policy's own action; NaN never wins).
fn first_best(scores: &[f32]) -> usize {
    let mut best = 0;
    for (j, s) in scores.iter().enumerate() {
        if *s > scores[best] || scores[best].is_nan() {
            best = j;
        }
    }
    best
}

/// `a` with Gaussian noise of standard deviation `spread` added to its
/// unit quaternion and to its unit F, both normalised again, and F turned
/// back if the noise changed its primitive (into or out of the surface).
fn perturbed<R: Rng + ?Sized>(a: &[f32; 10], spread: f32, rng: &mut R) -> [f32; 10] {
    let mut out = *a;
    for i in [0, 1, 2, 3, 7, 8, 9] {
        out[i] += spread * standard_normal(rng);
    }
    let unit = |v: &mut [f32]| {
        let norm = v.iter().map(|x| x * x).sum::<f32>().sqrt().max(1e-8);
        v.iter_mut().for_each(|x| *x /= norm);
    };
    unit(&mut out[0..4]);
    unit(&mut out[7..10]);
    if Primitive::of_action(&out) != Primitive::of_action(a) {
        out[7..10].iter_mut().for_each(|x| *x = -*x);
    }
    out
}

/// The first row index of each distinct row of `z` (bit-equal rows are
/// the same), and each row's position among those.
fn distinct_rows(z: &Tensor) -> (Vec<i64>, Vec<i64>) {
    let rows: Vec<Vec<f32>> =
        Vec::<Vec<f32>>::try_from(z.to_device(Device::Cpu)).unwrap_or_default();
    let mut first: std::collections::HashMap<Vec<u32>, i64> = std::collections::HashMap::new();
    let mut distinct = Vec::new();
    let mut of_row = Vec::with_capacity(rows.len());
    for (i, row) in rows.iter().enumerate() {
        let bits: Vec<u32> = row.iter().map(|x| x.to_bits()).collect();
        let k = *first.entry(bits).or_insert_with(|| {
            distinct.push(i as i64);
            distinct.len() as i64 - 1
        });
        of_row.push(k);
    }
    (distinct, of_row)
}

/// A point index drawn among the best `top_fraction` of `scores`,
/// weighted by score.
fn draw_top_point<R: Rng + ?Sized>(scores: &[f32], top_fraction: f64, rng: &mut R) -> usize {
    let order = top_share(scores, top_fraction);
    let top = &order[..];
    let total: f64 = top.iter().map(|&i| f64::from(scores[i].max(1e-6))).sum();
    let mut r = rng.random::<f64>() * total;
    for &i in top {
        r -= f64::from(scores[i].max(1e-6));
        if r <= 0.0 {
            return i;
        }
    }
    top.last().copied().unwrap_or(0)
}

/// The best `top_fraction` of `scores`, best first (a total order: ties by
/// index).
fn top_share(scores: &[f32], top_fraction: f64) -> Vec<usize> {
    let mut order: Vec<usize> = (0..scores.len()).collect();
    let best_first = |a: &usize, b: &usize| scores[*b].total_cmp(&scores[*a]).then(a.cmp(b));
    let k = ((scores.len() as f64 * top_fraction).ceil() as usize).clamp(1, scores.len().max(1));
    let k = k.min(order.len());
    // The best k in order, without sorting the rest.
    if k < order.len() {
        order.select_nth_unstable_by(k, best_first);
    }
    order.truncate(k);
    order.sort_by(best_first);
    order
}

/// The mean of the best `top_fraction` of `scores` (0 when empty).
fn top_share_mean(scores: &[f32], top_fraction: f64) -> f64 {
    let top = top_share(scores, top_fraction);
    if top.is_empty() {
        return 0.0;
    }
    top.iter().map(|&i| f64::from(scores[i])).sum::<f64>() / top.len() as f64
}

/// `n` distinct indices of `weights` drawn without replacement, each with
/// probability proportional to its weight among those left (Efraimidis and
/// Spirakis: the `n` largest keys `ln(u) / w`), in increasing order. A
/// weight at or below zero (or not finite) counts as a tiny one, so that
/// every index can still be drawn.
fn weighted_without_replacement<R: Rng + ?Sized>(
    weights: &[f64],
    n: usize,
    rng: &mut R,
) -> Vec<usize> {
    let mut keyed: Vec<(f64, usize)> = weights
        .iter()
        .enumerate()
        .map(|(i, &w)| {
            let w = if w.is_finite() && w > 1e-9 { w } else { 1e-9 };
            let u: f64 = rng.random::<f64>().max(1e-300);
            (u.ln() / w, i)
        })
        .collect();
    keyed.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    let mut kept: Vec<usize> = keyed.iter().take(n).map(|&(_, i)| i).collect();
    kept.sort_unstable();
    kept
}

/// One draw of N(0, 1) (Box-Muller).
/// One draw of N(0, 1) from `rng` (Box-Muller).
pub(crate) fn standard_normal<R: Rng + ?Sized>(rng: &mut R) -> f32 {
    let u1: f64 = rng.random::<f64>().max(1e-12);
    let u2: f64 = rng.random();
    ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()) as f32
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn points_come_from_the_best_scored_share() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let scores: Vec<f32> = (0..100).map(|i| i as f32 / 100.0).collect();
        for _ in 0..200 {
            // Top 5 % of 100 points: indices 95..100.
            assert!(draw_top_point(&scores, 0.05, &mut rng) >= 95);
            assert!(draw_top_point(&scores, 0.01, &mut rng) == 99);
        }
        assert_eq!(draw_top_point(&[0.3], 0.05, &mut rng), 0);
    }

    #[test]
    fn bad_settings_are_refused_with_their_name() {
        assert!(ProposalSettings::default().check().is_ok());
        let zero = ProposalSettings {
            top_fraction: 0.0,
            ..ProposalSettings::default()
        };
        assert!(zero.check().unwrap_err().contains("top fraction"));
        let nan = ProposalSettings {
            latent_scale: f32::NAN,
            ..ProposalSettings::default()
        };
        assert!(nan.check().unwrap_err().contains("latent scale"));
    }

    #[test]
    fn kept_latents_are_distinct_and_follow_their_weights() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        // Four candidates: weights 0 (an infeasible mode), 0.1, 0.3, 0.6.
        let weights = [0.0, 0.1, 0.3, 0.6];
        let mut counts = [0usize; 4];
        for _ in 0..4_000 {
            let kept = weighted_without_replacement(&weights, 1, &mut rng);
            assert_eq!(kept.len(), 1);
            counts[kept[0]] += 1;
        }
        assert!(counts[0] < 10, "{counts:?}");
        // Drawn about in proportion: 10 / 30 / 60 %.
        for (c, want) in counts[1..].iter().zip([0.1, 0.3, 0.6]) {
            let got = *c as f64 / 4_000.0;
            assert!((got - want).abs() < 0.03, "{counts:?}");
        }
        // Several kept: distinct, in increasing order, all when n >= len.
        let kept = weighted_without_replacement(&[0.5; 8], 3, &mut rng);
        assert_eq!(kept.len(), 3);
        assert!(kept.windows(2).all(|w| w[0] < w[1]), "{kept:?}");
        assert_eq!(
            weighted_without_replacement(&[0.0, 0.2, f64::NAN], 5, &mut rng),
            vec![0, 1, 2]
        );
    }

    #[test]
    fn a_modes_weight_is_the_mean_of_its_top_share() {
        let scores: Vec<f32> = (0..10).map(|i| i as f32 / 10.0).collect();
        // The best 20 %: 0.9 and 0.8.
        assert!((top_share_mean(&scores, 0.2) - 0.85).abs() < 1e-6);
        assert_eq!(top_share_mean(&[], 0.2), 0.0);
        let bad = ProposalSettings {
            latent_candidates: 0,
            ..ProposalSettings::default()
        };
        assert!(bad.check().unwrap_err().contains("latent candidates"));
    }

    #[test]
    fn perturbed_actions_stay_unit_and_keep_their_primitive() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        // Approach +z (identity quaternion); F +z pushes, -z pulls.
        for f in [[0.0f32, 0.0, 1.0], [0.0, 0.6, -0.8]] {
            let a = [0.0, 0.0, 0.0, 1.0, 0.1, 0.2, 0.3, f[0], f[1], f[2]];
            for spread in ACTION_SPREADS {
                for _ in 0..200 {
                    let b = perturbed(&a, spread, &mut rng);
                    assert_eq!(Primitive::of_action(&b), Primitive::of_action(&a));
                    assert_eq!(b[4..7], a[4..7], "the point stays");
                    let norm = |v: &[f32]| v.iter().map(|x| x * x).sum::<f32>().sqrt();
                    assert!((norm(&b[0..4]) - 1.0).abs() < 1e-5);
                    assert!((norm(&b[7..10]) - 1.0).abs() < 1e-5);
                }
            }
        }
        // Small spreads stay near the action, large ones wander off.
        let a = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0];
        let dot = |b: &[f32; 10]| (b[3] * a[3]).abs();
        let near = (0..200)
            .map(|_| dot(&perturbed(&a, 0.1, &mut rng)))
            .sum::<f32>()
            / 200.0;
        let far = (0..200)
            .map(|_| dot(&perturbed(&a, 3.0, &mut rng)))
            .sum::<f32>()
            / 200.0;
        assert!(near > 0.97 && far < 0.8, "{near} {far}");
    }

    #[test]
    fn the_critics_first_best_candidate_is_kept() {
        assert_eq!(first_best(&[0.2, 0.5, 0.1]), 1);
        assert_eq!(first_best(&[0.5, 0.5, 0.1]), 0, "ties keep the policy's");
        assert_eq!(first_best(&[f32::NAN, 0.1]), 1);
        assert_eq!(first_best(&[0.3, f32::NAN]), 0);
        let bad = ProposalSettings {
            action_candidates: 0,
            ..ProposalSettings::default()
        };
        assert!(bad.check().unwrap_err().contains("action candidates"));
    }

    #[test]
    fn repeated_latents_are_scored_once() {
        let z = Tensor::from_slice(&[1.0f32, 2.0, 3.0, 4.0, 1.0, 2.0, 5.0, 6.0]).view([4, 2]);
        let (distinct, of_row) = distinct_rows(&z);
        assert_eq!(distinct, vec![0, 1, 3]);
        assert_eq!(of_row, vec![0, 1, 0, 2]);
    }

    #[test]
    fn prior_draws_look_standard_normal() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let x: Vec<f32> = (0..20_000).map(|_| standard_normal(&mut rng)).collect();
        let mean = x.iter().sum::<f32>() / x.len() as f32;
        let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f32>() / x.len() as f32;
        assert!(
            mean.abs() < 0.03 && (var - 1.0).abs() < 0.05,
            "{mean} {var}"
        );
    }
}
