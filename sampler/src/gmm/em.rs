//! EM for one fixed K, initialised by k-means++ and a few Lloyd steps.
//!
//! Speed (the refit budget is 20 ms for 1,600 samples, K up to 7): every
//! sample is expanded once into its 66 quadratic features
//! `phi(x) = (1, x_i, x_i x_j for i <= j)`. A Gaussian's log-density is
//! linear in them, `ln(w N(x)) = c + (Lambda mu) . x - x^T Lambda x / 2`
//! with `Lambda = Sigma^-1`, so the E-step for all K components is one
//! matrix product `W (K x 66) * Phi (66 x n)`; and a component's mass, first
//! and second moments are the entries of `Phi (66 x n) * R^T (n x K)`, so
//! the M-step is one product too. nalgebra hands both to matrixmultiply's
//! blocked SIMD kernels; per-component 10 x 10 products with an inner
//! dimension of 10 were 4x slower.

use nalgebra::{DMatrix, Dyn, OMatrix, U10};
use rand::Rng;

use super::{Component, Mat10, Vec10};
use crate::action::ACTION_DIM;

/// Lloyd iterations after k-means++: cheap, and they give EM a start close
/// to the modes, which saves far more EM iterations than they cost.
const LLOYD_ITERS: usize = 10;

/// A component whose responsibility mass falls below this many samples is
/// "dead": it keeps its last parameters instead of dividing by ~0.
const DEAD_MASS: f64 = 1e-6;

/// Quadratic features per sample: 1, the 10 coordinates, the 55 products.
const FEATURES: usize = 1 + ACTION_DIM + ACTION_DIM * (ACTION_DIM + 1) / 2;

/// `(i, j)` with `i <= j`, in feature order.
fn pairs() -> impl Iterator<Item = (usize, usize)> {
    (0..ACTION_DIM).flat_map(|i| (i..ACTION_DIM).map(move |j| (i, j)))
}

/// The samples, one per column, and their quadratic features, one sample
/// per column.
pub(crate) struct Data {
    x: OMatrix<f64, U10, Dyn>,
    phi: DMatrix<f64>,
}

impl Data {
    pub(crate) fn new(rows: &[Vec10]) -> Self {
        let x = OMatrix::<f64, U10, Dyn>::from_columns(rows);
        let mut phi = DMatrix::zeros(FEATURES, rows.len());
        for (x, mut f) in rows.iter().zip(phi.column_iter_mut()) {
            f[0] = 1.0;
            for i in 0..ACTION_DIM {
                f[1 + i] = x[i];
            }
            for (p, (i, j)) in pairs().enumerate() {
                f[1 + ACTION_DIM + p] = x[i] * x[j];
            }
        }
        Self { x, phi }
    }

    pub(crate) fn len(&self) -> usize {
        self.x.ncols()
    }

    fn col(&self, i: usize) -> Vec10 {
        self.x.column(i).into_owned()
    }
}

pub(crate) struct EmFit {
    pub(crate) components: Vec<Component>,
    pub(crate) mean_ll: f64,
    pub(crate) iterations: usize,
    pub(crate) converged: bool,
}

/// The k-means++ / Lloyd start for `k` components (`1 <= k <=` the number
/// of distinct samples, which the caller guarantees).
pub(crate) fn kmeans_start<R: Rng + ?Sized>(
    data: &Data,
    k: usize,
    reg_covar: f64,
    rng: &mut R,
) -> Vec<Component> {
    let (labels, centers) = kmeans(data, &kmeans_pp(data, k, rng));
    let mut resp = DMatrix::zeros(k, data.len());
    for (i, &l) in labels.iter().enumerate() {
        resp[(l, i)] = 1.0;
    }
    // An empty k-means cluster starts as a narrow Gaussian at its center.
    let start: Vec<(Vec10, Mat10)> = centers
        .into_iter()
        .map(|c| (c, Mat10::identity() * reg_covar))
        .collect();
    m_step(data, &resp, reg_covar, &start)
}

/// EM from `start` until the mean log-likelihood gains less than `tol` or
/// `max_iters` E-steps were made.
pub(crate) fn run_em(
    data: &Data,
    start: Vec<Component>,
    max_iters: usize,
    tol: f64,
    reg_covar: f64,
) -> EmFit {
    let mut components = start;
    let mut resp = DMatrix::zeros(components.len(), data.len());
    let mut prev = f64::NEG_INFINITY;
    let mut mean_ll = prev;
    let mut iterations = 0;
    let mut converged = false;
    // E-step first, then the convergence test, then the M-step: so the
    // reported likelihood always belongs to the returned parameters.
    while iterations < max_iters {
        mean_ll = e_step(data, &components, &mut resp);
        iterations += 1;
        if (mean_ll - prev).abs() < tol {
            converged = true;
            break;
        }
        prev = mean_ll;
        let previous: Vec<(Vec10, Mat10)> = components.iter().map(|c| (c.mean, c.cov)).collect();
        components = m_step(data, &resp, reg_covar, &previous);
    }
    if !converged {
        // The loop ended on an M-step: score the parameters it returns.
        mean_ll = e_step(data, &components, &mut resp);
    }
    EmFit {
        components,
        mean_ll,
        iterations,
        converged,
    }
}

/// Fills `resp` (k x n) with responsibilities; returns the mean
/// log-likelihood per sample.
fn e_step(data: &Data, components: &[Component], resp: &mut DMatrix<f64>) -> f64 {
    // Row j: the coefficients of component j's ln(w N(x)) on the features.
    let mut w = DMatrix::zeros(components.len(), FEATURES);
    for (j, c) in components.iter().enumerate() {
        let lambda = c.prec.tr_mul(&c.prec);
        let lm = lambda * c.mean;
        w[(j, 0)] = c.weight.ln() + c.log_norm - 0.5 * c.mean.dot(&lm);
        for i in 0..ACTION_DIM {
            w[(j, 1 + i)] = lm[i];
        }
        for (p, (a, b)) in pairs().enumerate() {
            // Off-diagonal products appear once in phi but twice in x^T L x.
            let scale = if a == b { -0.5 } else { -1.0 };
            w[(j, 1 + ACTION_DIM + p)] = scale * lambda[(a, b)];
        }
    }
    resp.gemm(1.0, &w, &data.phi, 0.0);
    let mut total = 0.0;
    for mut col in resp.column_iter_mut() {
        // Log-sum-exp with one exp per entry (exp was a third of the time).
        let max = col.max();
        let mut sum = 0.0;
        col.apply(|r| {
            *r = (*r - max).exp();
            sum += *r;
        });
        col /= sum;
        total += max + sum.ln();
    }
    total / data.len() as f64
}

/// Weighted means and covariances; a dead component keeps its `previous`
/// mean and covariance rather than dividing by ~0. `cov = E[x x^T] - mu
/// mu^T`: the caller centers the data, so there is no cancellation to fear
/// at the floor's scale (1e-4) in f64.
fn m_step(
    data: &Data,
    resp: &DMatrix<f64>,
    reg_covar: f64,
    previous: &[(Vec10, Mat10)],
) -> Vec<Component> {
    let n = data.len() as f64;
    let floor = Mat10::identity() * reg_covar;
    // Column j: component j's mass, first moments, second moments.
    let mut moments = DMatrix::zeros(FEATURES, previous.len());
    moments.gemm(1.0, &data.phi, &resp.transpose(), 0.0);
    let masses: Vec<f64> = (0..previous.len()).map(|j| moments[(0, j)]).collect();
    // Weights never hit exactly 0, so ln(weight) stays finite; rescaled to
    // sum to 1 after that floor.
    let weights: Vec<f64> = masses
        .iter()
        .map(|m| m.max(10.0 * f64::EPSILON) / n)
        .collect();
    let total: f64 = weights.iter().sum();
    let mut out = Vec::with_capacity(previous.len());
    for (j, &mass) in masses.iter().enumerate() {
        let (mean, cov) = if mass < DEAD_MASS {
            previous[j]
        } else {
            let m = moments.column(j);
            let mean = Vec10::from_fn(|i, _| m[1 + i] / mass);
            let mut second = Mat10::zeros();
            for (p, (a, b)) in pairs().enumerate() {
                second[(a, b)] = m[1 + ACTION_DIM + p] / mass;
                second[(b, a)] = second[(a, b)];
            }
            (mean, second - mean * mean.transpose() + floor)
        };
        out.push(Component::new(weights[j] / total, mean, cov, reg_covar));
    }
    out
}

/// k-means++ seeding: the first center uniform, each next one drawn with
/// probability proportional to the squared distance to the nearest center.
fn kmeans_pp<R: Rng + ?Sized>(data: &Data, k: usize, rng: &mut R) -> Vec<Vec10> {
    let n = data.len();
    let mut centers = vec![data.col(rng.random_range(0..n))];
    let mut d2: Vec<f64> = data
        .x
        .column_iter()
        .map(|x| (x - centers[0]).norm_squared())
        .collect();
    while centers.len() < k {
        let total: f64 = d2.iter().sum();
        if total <= 0.0 {
            // Fewer distinct points than k: the caller prevents it, but a
            // duplicate center is harmless (its cluster stays empty).
            centers.push(centers[0]);
            continue;
        }
        let mut u = rng.random::<f64>() * total;
        let mut pick = n - 1;
        for (i, d) in d2.iter().enumerate() {
            if u < *d {
                pick = i;
                break;
            }
            u -= d;
        }
        let c = data.col(pick);
        for (x, d) in data.x.column_iter().zip(&mut d2) {
            *d = d.min((x - c).norm_squared());
        }
        centers.push(c);
    }
    centers
}

/// Lloyd's k-means from `centers`; returns each point's cluster and the
/// final centers. An empty cluster keeps its center.
fn kmeans(data: &Data, centers: &[Vec10]) -> (Vec<usize>, Vec<Vec10>) {
    let mut centers = centers.to_vec();
    let k = centers.len();
    let mut labels = vec![usize::MAX; data.len()];
    for _ in 0..LLOYD_ITERS {
        let mut changed = false;
        for (x, l) in data.x.column_iter().zip(&mut labels) {
            let best = (0..k)
                .map(|j| (x - centers[j]).norm_squared())
                .enumerate()
                .fold(
                    (0, f64::INFINITY),
                    |b, (j, d)| if d < b.1 { (j, d) } else { b },
                )
                .0;
            changed |= *l != best;
            *l = best;
        }
        if !changed {
            break;
        }
        let mut sums = vec![Vec10::zeros(); k];
        let mut counts = vec![0usize; k];
        for (x, &l) in data.x.column_iter().zip(&labels) {
            sums[l] += x;
            counts[l] += 1;
        }
        for j in 0..k {
            if counts[j] > 0 {
                centers[j] = sums[j] / counts[j] as f64;
            }
        }
    }
    (labels, centers)
}
