//! Input checks, the K cap, and the choice of K (BIC sweep or fixed).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::em::{Data, EmFit, kmeans_start, run_em};
use super::{FitOptions, FitSummary, Gmm, Vec10, to_vec10};
use crate::action::{ACTION_DIM, Action, canonical};
use crate::config::KSelection;
use crate::error::{Error, Result};

/// Free parameters of a K-component full-covariance mixture in d dimensions.
fn n_params(k: usize) -> f64 {
    let d = ACTION_DIM;
    (k * (d + d * (d + 1) / 2) + (k - 1)) as f64
}

/// `-2 ln L + p ln n`, from the mean log-likelihood per sample.
fn bic(mean_ll: f64, k: usize, n: usize) -> f64 {
    -2.0 * mean_ll * n as f64 + n_params(k) * (n as f64).ln()
}

fn check(options: &FitOptions) -> Result<()> {
    let bad = |field, reason: &str| {
        Err(Error::InvalidConfig {
            field,
            reason: reason.into(),
        })
    };
    if options.k_max == 0 {
        return bad("k_max", "must be at least 1");
    }
    if options.selection == KSelection::Fixed(0) {
        return bad("k_selection", "fixed K must be at least 1");
    }
    if options.max_iters == 0 {
        return bad("em_max_iters", "must be at least 1");
    }
    if !(options.tol.is_finite() && options.tol > 0.0) {
        return bad("em_tol", "must be finite and > 0");
    }
    if !(options.reg_covar.is_finite() && options.reg_covar > 0.0) {
        return bad("reg_covar", "must be finite and > 0");
    }
    Ok(())
}

/// The number of distinct rows of `data`, counted up to `limit`.
fn distinct_up_to(data: &[Vec10], limit: usize) -> usize {
    let mut seen: Vec<&Vec10> = Vec::with_capacity(limit);
    for x in data {
        if seen.len() >= limit {
            break;
        }
        if !seen.contains(&x) {
            seen.push(x);
        }
    }
    seen.len()
}

/// A seed of its own for every K, so a K's fit does not depend on which
/// other K were tried before it.
fn seed_for_k(seed: u64, k: usize) -> u64 {
    crate::schedule::mix(seed ^ (k as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15))
}

/// The BIC sweep runs on at most this many samples (a seeded random subset);
/// the chosen K is then refitted on all of them from the sweep's parameters.
/// BIC differences between K grow with n, so 400 samples already separate
/// modes that are real at 1,600, at a quarter of the cost per EM iteration.
pub const SWEEP_SAMPLES: usize = 400;

/// The sweep stops once this many consecutive K have a worse BIC than the
/// best so far: past the true number of modes BIC only climbs, and the
/// redundant-component fits are the slowest to converge.
pub const SWEEP_PATIENCE: usize = 2;

/// `m` of `rows` chosen uniformly without replacement (seeded), in order.
fn subsample(rows: &[Vec10], m: usize, seed: u64) -> Vec<Vec10> {
    let mut rng = ChaCha8Rng::seed_from_u64(crate::schedule::mix(seed ^ 0x5EED_5EED));
    let mut idx: Vec<usize> = (0..rows.len()).collect();
    for i in 0..m {
        let j = rng.random_range(i..idx.len());
        idx.swap(i, j);
    }
    let mut chosen = idx[..m].to_vec();
    chosen.sort_unstable();
    chosen.into_iter().map(|i| rows[i]).collect()
}

pub(super) fn fit(actions: &[Action], options: &FitOptions) -> Result<Gmm> {
    check(options)?;
    if actions.is_empty() {
        return Err(Error::NoSamples);
    }
    if let Some(index) = actions
        .iter()
        .position(|a| a.iter().any(|v| !v.is_finite()))
    {
        return Err(Error::NotFinite {
            what: "action",
            index,
        });
    }
    let rows: Vec<Vec10> = actions.iter().map(|a| to_vec10(&canonical(a))).collect();
    let n = rows.len();
    // EM runs on centered data (the one-pass covariance in the M-step wants
    // it); the offset is added back to the means at the end.
    let offset = rows.iter().sum::<Vec10>() / n as f64;
    let rows: Vec<Vec10> = rows.iter().map(|x| x - offset).collect();
    let k_cap = distinct_up_to(&rows, options.k_max.min(n));
    let full = Data::new(&rows);
    let (tol, reg, iters) = (options.tol, options.reg_covar, options.max_iters);
    let fit_k = |data: &Data, k: usize| {
        let mut rng = ChaCha8Rng::seed_from_u64(seed_for_k(options.seed, k));
        run_em(data, kmeans_start(data, k, reg, &mut rng), iters, tol, reg)
    };
    let (k, mut best, bic_by_k, sweep_samples) = match options.selection {
        KSelection::Fixed(k) => {
            let k = k.min(k_cap);
            let fit = fit_k(&full, k);
            (k, fit, Vec::new(), n)
        }
        KSelection::Bic => {
            let sub = (n > SWEEP_SAMPLES).then(|| subsample(&rows, SWEEP_SAMPLES, options.seed));
            let (sweep, m) = match &sub {
                Some(s) => (Data::new(s), s.len()),
                None => (Data::new(&rows), n),
            };
            let sweep_cap = sub.as_ref().map_or(k_cap, |s| distinct_up_to(s, k_cap));
            let mut bic_by_k = Vec::with_capacity(sweep_cap);
            let mut best: Option<(usize, EmFit, f64)> = None;
            let mut worse = 0;
            for k in 1..=sweep_cap {
                let fit = fit_k(&sweep, k);
                let b = bic(fit.mean_ll, k, m);
                bic_by_k.push((k, b));
                // Strictly lower: a tie keeps the smaller K.
                if best.as_ref().is_none_or(|(_, _, bb)| b < *bb) {
                    best = Some((k, fit, b));
                    worse = 0;
                } else {
                    worse += 1;
                    if worse >= SWEEP_PATIENCE {
                        break;
                    }
                }
            }
            let (k, fit, _) = best.ok_or(Error::NoSamples)?;
            let fit = match sub {
                // Warm start: from the subset's optimum EM needs few steps.
                Some(_) => run_em(&full, fit.components, iters, tol, reg),
                None => fit,
            };
            (k, fit, bic_by_k, m)
        }
    };
    for c in &mut best.components {
        c.mean += offset;
    }
    let final_bic = bic(best.mean_ll, k, n);
    let summary = FitSummary {
        n_samples: n,
        k_cap,
        iterations: best.iterations,
        converged: best.converged,
        mean_log_likelihood: best.mean_ll,
        bic: final_bic,
        bic_by_k: if bic_by_k.is_empty() {
            vec![(k, final_bic)]
        } else {
            bic_by_k
        },
        sweep_samples,
    };
    debug_assert_eq!(best.components.len(), k);
    Ok(Gmm::from_parts(best.components, summary))
}
