//! A Gaussian mixture over the 10-d action, `P(a) = sum_k alpha_k N(a; mu_k,
//! Sigma_k)`, with full covariances: the paper's per-task mixture, fitted by
//! EM on the task's successful actions (see [`Gmm::fit`]) and sampled for the
//! next round.
//!
//! Quaternion sign: `q` and `-q` are one rotation, so every action is moved to
//! the `w >= 0` hemisphere ([`crate::action::canonical`]) before fitting and
//! before evaluating a density. Without that, one grasp orientation would
//! show up as two antipodal clusters. Rotations near 180 degrees (w ~ 0) can
//! still land on both sides of the cut; that costs a component, not
//! correctness, since both sides are the same rotations.
//!
//! Linear algebra is nalgebra's, on stack-sized 10x10 matrices, in f64.

mod em;
mod select;

pub use select::{SWEEP_PATIENCE, SWEEP_SAMPLES};

use nalgebra::{SMatrix, SVector};
use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::action::{ACTION_DIM, Action, canonical};
use crate::config::KSelection;
use crate::error::{Error, Result};
use crate::random::standard_normal;

pub(crate) type Vec10 = SVector<f64, ACTION_DIM>;
pub(crate) type Mat10 = SMatrix<f64, ACTION_DIM, ACTION_DIM>;

/// How one mixture is fitted (normally from
/// [`crate::SamplerConfig::fit_options`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitOptions {
    /// The most components.
    pub k_max: usize,
    /// BIC over `1..=k_max`, or a fixed K.
    pub selection: KSelection,
    /// EM iterations at most per K.
    pub max_iters: usize,
    /// Convergence: gain of the mean log-likelihood per sample below this.
    pub tol: f64,
    /// The covariance floor added to every diagonal.
    pub reg_covar: f64,
    /// Seeds the k-means++ initialisation (one independent stream per K).
    pub seed: u64,
}

/// How a fit went; stored with the mixture.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitSummary {
    /// The number of actions fitted.
    pub n_samples: usize,
    /// The largest K that was considered: `k_max` capped by the number of
    /// samples and of distinct samples. Below `k_max` means too few data.
    pub k_cap: usize,
    /// EM iterations of the chosen K.
    pub iterations: usize,
    /// Whether the chosen K's EM met the tolerance before `max_iters`.
    pub converged: bool,
    /// Mean log-likelihood per sample of the fitted data (canonical actions).
    pub mean_log_likelihood: f64,
    /// BIC of the chosen K (lower is better).
    pub bic: f64,
    /// BIC of each K tried in the sweep, `(k, bic)` in increasing k, on the
    /// sweep's samples (see `sweep_samples`); just the chosen K's for a fixed K.
    pub bic_by_k: Vec<(usize, f64)>,
    /// How many samples the BIC sweep ran on: all of them up to
    /// [`SWEEP_SAMPLES`], a seeded random subset of that size above.
    pub sweep_samples: usize,
}

/// One Gaussian with its Cholesky factor cached for densities and sampling.
#[derive(Clone, Debug)]
pub(crate) struct Component {
    pub(crate) weight: f64,
    pub(crate) mean: Vec10,
    pub(crate) cov: Mat10,
    /// Lower-triangular L with `L L^T = cov` (for sampling).
    chol: Mat10,
    /// `L^-1`, so that the Mahalanobis distance is `|L^-1 (x - mean)|^2`
    /// (for densities: a matrix product instead of a triangular solve).
    pub(crate) prec: Mat10,
    /// `-0.5 * (d ln 2 pi + ln det cov)`.
    pub(crate) log_norm: f64,
}

impl Component {
    /// A component whose covariance is made positive definite whatever it
    /// was: the floor is raised tenfold until Cholesky succeeds, and in the
    /// end the covariance falls back to its (floored) diagonal. So a fit can
    /// never produce NaN from a singular matrix.
    pub(crate) fn new(weight: f64, mean: Vec10, cov: Mat10, reg_covar: f64) -> Self {
        let mut extra = 0.0;
        for _ in 0..8 {
            let c = cov + Mat10::identity() * extra;
            if let Some(chol) = c.cholesky() {
                return Self::with_factor(weight, mean, c, chol.unpack());
            }
            extra = if extra == 0.0 {
                reg_covar
            } else {
                extra * 10.0
            };
        }
        let diag = Mat10::from_diagonal(&cov.diagonal().map(|v| {
            if v.is_finite() {
                v.max(reg_covar)
            } else {
                reg_covar
            }
        }));
        let chol = diag.map(f64::sqrt);
        Self::with_factor(weight, mean, diag, chol)
    }

    fn with_factor(weight: f64, mean: Vec10, cov: Mat10, chol: Mat10) -> Self {
        let log_det: f64 = 2.0 * chol.diagonal().iter().map(|v| v.ln()).sum::<f64>();
        let log_norm = -0.5 * (ACTION_DIM as f64 * std::f64::consts::TAU.ln() + log_det);
        let mut prec = Mat10::identity();
        // L has a positive diagonal by construction, so this cannot fail.
        chol.solve_lower_triangular_mut(&mut prec);
        Self {
            weight,
            mean,
            cov,
            chol,
            prec,
            log_norm,
        }
    }

    /// `ln N(x; mean, cov)`.
    pub(crate) fn log_pdf(&self, x: &Vec10) -> f64 {
        self.log_norm - 0.5 * (self.prec * (x - self.mean)).norm_squared()
    }
}

/// A fitted mixture. Serializes (serde) to its weights, means, covariances
/// and [`FitSummary`]; deserializing checks that they form a distribution.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(try_from = "GmmData", into = "GmmData")]
pub struct Gmm {
    components: Vec<Component>,
    summary: FitSummary,
}

impl Gmm {
    /// Fits a mixture on `actions` by EM with k-means++ initialisation.
    ///
    /// K is chosen in `1..=k_cap` by BIC or fixed, where `k_cap` is `k_max`
    /// capped by the number of samples and of distinct samples; so one sample,
    /// or many identical ones, give K = 1 with mean = the sample and the floor
    /// covariance `reg_covar * I` -- a valid, finite, very narrow Gaussian.
    /// Deterministic for given `actions` and `options`.
    ///
    /// For speed the BIC sweep runs on a seeded subset of [`SWEEP_SAMPLES`]
    /// samples and stops after [`SWEEP_PATIENCE`] worse K in a row; the
    /// chosen K is then refitted on all samples from the subset's optimum.
    ///
    /// # Errors
    /// [`Error::NoSamples`] for an empty slice (the schedule then samples
    /// randomly), [`Error::NotFinite`] for an action with NaN/inf, and
    /// [`Error::InvalidConfig`] for out-of-range options.
    pub fn fit(actions: &[Action], options: &FitOptions) -> Result<Self> {
        select::fit(actions, options)
    }

    /// The number of components K.
    pub fn k(&self) -> usize {
        self.components.len()
    }

    /// The mixing weights alpha_k (they sum to 1).
    pub fn weights(&self) -> Vec<f64> {
        self.components.iter().map(|c| c.weight).collect()
    }

    /// The component means, in canonical action coordinates (w >= 0).
    pub fn means(&self) -> Vec<[f64; ACTION_DIM]> {
        self.components.iter().map(|c| c.mean.into()).collect()
    }

    /// Component `k`'s covariance, row-major (`None` when `k >= K`).
    pub fn covariance(&self, k: usize) -> Option<[[f64; ACTION_DIM]; ACTION_DIM]> {
        self.components.get(k).map(|c| rows(&c.cov))
    }

    /// How the fit went.
    pub fn summary(&self) -> &FitSummary {
        &self.summary
    }

    /// `ln P(a)` of one action (canonicalized first).
    pub fn log_pdf(&self, action: &Action) -> f64 {
        log_sum_exp(&self.component_log_probs(&to_vec10(&canonical(action))))
    }

    /// The mean `ln P(a)` over `actions`; NaN-free for finite input, and
    /// `-inf` for an empty slice.
    pub fn mean_log_likelihood(&self, actions: &[Action]) -> f64 {
        if actions.is_empty() {
            return f64::NEG_INFINITY;
        }
        actions.iter().map(|a| self.log_pdf(a)).sum::<f64>() / actions.len() as f64
    }

    /// One draw: the component it came from and the raw 10-vector. The raw
    /// draw is a Gaussian vector: its quaternion and F are not unit and its
    /// point is off the surface; [`crate::schedule`] cleans it up.
    pub fn sample_one<R: Rng + ?Sized>(&self, rng: &mut R) -> (usize, Action) {
        let u: f64 = rng.random();
        let mut acc = 0.0;
        let mut k = self.components.len() - 1;
        for (i, c) in self.components.iter().enumerate() {
            acc += c.weight;
            if u < acc {
                k = i;
                break;
            }
        }
        (k, self.sample_component(k, rng))
    }

    /// One raw draw from component `k` (clamped to the last component).
    pub fn sample_component<R: Rng + ?Sized>(&self, k: usize, rng: &mut R) -> Action {
        let c = &self.components[k.min(self.components.len() - 1)];
        let z = Vec10::from_fn(|_, _| standard_normal(rng));
        let x = c.mean + c.chol * z;
        std::array::from_fn(|i| x[i] as f32)
    }

    /// `n` raw draws (see [`Gmm::sample_one`]).
    pub fn sample<R: Rng + ?Sized>(&self, n: usize, rng: &mut R) -> Vec<Action> {
        (0..n).map(|_| self.sample_one(rng).1).collect()
    }

    fn component_log_probs(&self, x: &Vec10) -> Vec<f64> {
        self.components
            .iter()
            .map(|c| c.weight.ln() + c.log_pdf(x))
            .collect()
    }

    pub(crate) fn from_parts(components: Vec<Component>, summary: FitSummary) -> Self {
        Self {
            components,
            summary,
        }
    }
}

pub(crate) fn to_vec10(a: &Action) -> Vec10 {
    Vec10::from_fn(|i, _| f64::from(a[i]))
}

pub(crate) fn log_sum_exp(xs: &[f64]) -> f64 {
    let max = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if max == f64::NEG_INFINITY {
        return max;
    }
    max + xs.iter().map(|x| (x - max).exp()).sum::<f64>().ln()
}

fn rows(m: &Mat10) -> [[f64; ACTION_DIM]; ACTION_DIM] {
    std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]))
}

/// The stored form of a [`Gmm`]: plain arrays, no cached factors.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct GmmData {
    weights: Vec<f64>,
    means: Vec<[f64; ACTION_DIM]>,
    covariances: Vec<[[f64; ACTION_DIM]; ACTION_DIM]>,
    summary: FitSummary,
}

impl From<Gmm> for GmmData {
    fn from(g: Gmm) -> Self {
        Self {
            weights: g.weights(),
            means: g.means(),
            covariances: g.components.iter().map(|c| rows(&c.cov)).collect(),
            summary: g.summary,
        }
    }
}

impl TryFrom<GmmData> for Gmm {
    type Error = Error;

    fn try_from(d: GmmData) -> Result<Self> {
        let bad = |m: String| Err(Error::InvalidGmm(m));
        let k = d.weights.len();
        if k == 0 || d.means.len() != k || d.covariances.len() != k {
            return bad(format!(
                "{} weights, {} means, {} covariances: need the same K >= 1",
                k,
                d.means.len(),
                d.covariances.len()
            ));
        }
        let sum: f64 = d.weights.iter().sum();
        if d.weights.iter().any(|w| !(w.is_finite() && *w > 0.0)) || (sum - 1.0).abs() > 1e-6 {
            return bad(format!(
                "weights {:?} must be positive and sum to 1",
                d.weights
            ));
        }
        let mut components = Vec::with_capacity(k);
        for (i, ((w, mean), cov)) in d
            .weights
            .iter()
            .zip(&d.means)
            .zip(&d.covariances)
            .enumerate()
        {
            let cov = Mat10::from_fn(|r, c| cov[r][c]);
            if mean.iter().any(|v| !v.is_finite()) || cov.iter().any(|v| !v.is_finite()) {
                return bad(format!("component {i} has a non-finite mean or covariance"));
            }
            if (cov - cov.transpose()).abs().max() > 1e-9 * (1.0 + cov.abs().max()) {
                return bad(format!("component {i}'s covariance is not symmetric"));
            }
            let Some(chol) = cov.cholesky() else {
                return bad(format!(
                    "component {i}'s covariance is not positive definite"
                ));
            };
            components.push(Component::with_factor(
                *w,
                Vec10::from(*mean),
                cov,
                chol.unpack(),
            ));
        }
        Ok(Self::from_parts(components, d.summary))
    }
}
