//! The mixture against data with a known answer.

use actaim_sampler::gmm::{FitOptions, Gmm};
use actaim_sampler::random::standard_normal;
use actaim_sampler::{Action, Error, KSelection, SamplerConfig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const WEIGHTS: [f64; 3] = [0.5, 0.3, 0.2];

/// Three well separated 10-d Gaussians with correlated covariances; the
/// quaternion's w stays near 0.5-0.9 so canonicalization never flips a
/// sample and the true means stay the answer.
fn means() -> [Action; 3] {
    [
        [0.1, 0.2, 0.3, 0.9, 0.4, 0.0, 0.5, 1.0, 0.0, 0.0],
        [-0.5, 0.1, 0.2, 0.6, 0.1, 0.3, 0.8, 0.0, 1.0, 0.0],
        [0.3, -0.6, -0.2, 0.5, 0.6, -0.2, 0.3, 0.0, -0.5, -0.8],
    ]
}

fn mixture_samples(n: usize, seed: u64) -> (Vec<Action>, Vec<usize>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut labels = Vec::with_capacity(n);
    let samples = (0..n)
        .map(|_| {
            let u: f64 = rng.random();
            let k = if u < WEIGHTS[0] {
                0
            } else if u < WEIGHTS[0] + WEIGHTS[1] {
                1
            } else {
                2
            };
            labels.push(k);
            let z: [f64; 10] = std::array::from_fn(|_| standard_normal(&mut rng));
            // x = mu + A z with A lower-bidiagonal: correlated neighbours.
            std::array::from_fn(|d| {
                let corr = if d > 0 { 0.02 * z[d - 1] } else { 0.0 };
                means()[k][d] + (0.03 + 0.01 * k as f64) as f32 * z[d] as f32 + corr as f32
            })
        })
        .collect();
    (samples, labels)
}

fn options(selection: KSelection, k_max: usize) -> FitOptions {
    FitOptions {
        k_max,
        selection,
        ..SamplerConfig::default().fit_options(3, 1)
    }
}

fn assert_recovers(gmm: &Gmm) {
    assert_eq!(gmm.k(), 3);
    let got = gmm.means();
    let weights = gmm.weights();
    assert!((weights.iter().sum::<f64>() - 1.0).abs() < 1e-9);
    for (truth, w) in means().iter().zip(WEIGHTS) {
        let (j, err) = got
            .iter()
            .map(|m| {
                m.iter()
                    .zip(truth)
                    .map(|(a, b)| (a - f64::from(*b)).abs())
                    .fold(0.0, f64::max)
            })
            .enumerate()
            .fold(
                (0, f64::INFINITY),
                |b, (j, e)| if e < b.1 { (j, e) } else { b },
            );
        assert!(
            err < 0.02,
            "mean {truth:?} recovered as {:?} (max err {err})",
            got[j]
        );
        assert!(
            (weights[j] - w).abs() < 0.05,
            "weight {w} recovered as {}",
            weights[j]
        );
    }
}

#[test]
fn em_recovers_a_known_three_component_mixture() {
    let (data, _) = mixture_samples(1500, 10);
    let gmm = Gmm::fit(&data, &options(KSelection::Fixed(3), 7)).unwrap();
    assert_recovers(&gmm);
    assert!(gmm.summary().converged, "{:?}", gmm.summary());
    assert!(gmm.summary().mean_log_likelihood.is_finite());
    // The fitted density prefers the data to points far from it.
    let far: Action = [0.0, 0.0, 0.0, 1.0, 5.0, 5.0, 5.0, 1.0, 0.0, 0.0];
    assert!(gmm.log_pdf(&far) < gmm.mean_log_likelihood(&data) - 100.0);
}

#[test]
fn bic_picks_three_on_that_data() {
    let (data, _) = mixture_samples(1500, 11);
    let gmm = Gmm::fit(&data, &options(KSelection::Bic, 7)).unwrap();
    let s = gmm.summary();
    assert_eq!(gmm.k(), 3, "BIC by K: {:?}", s.bic_by_k);
    assert_eq!(s.k_cap, 7);
    assert_eq!(s.n_samples, 1500);
    assert_recovers(&gmm);
}

#[test]
fn bic_picks_one_on_one_gaussian() {
    let (data, labels) = mixture_samples(1500, 12);
    let one: Vec<Action> = data
        .iter()
        .zip(&labels)
        .filter(|(_, l)| **l == 0)
        .map(|(a, _)| *a)
        .collect();
    let gmm = Gmm::fit(&one, &options(KSelection::Bic, 7)).unwrap();
    assert_eq!(gmm.k(), 1, "BIC by K: {:?}", gmm.summary().bic_by_k);
}

#[test]
fn q_and_minus_q_are_one_cluster() {
    let (data, labels) = mixture_samples(1500, 13);
    let mut one: Vec<Action> = data
        .iter()
        .zip(&labels)
        .filter(|(_, l)| **l == 0)
        .map(|(a, _)| *a)
        .collect();
    for a in one.iter_mut().step_by(2) {
        for v in &mut a[0..4] {
            *v = -*v;
        }
    }
    let gmm = Gmm::fit(&one, &options(KSelection::Bic, 7)).unwrap();
    assert_eq!(
        gmm.k(),
        1,
        "the sign flip split the cluster: {:?}",
        gmm.summary().bic_by_k
    );
    assert!(gmm.means()[0][3] > 0.8);
}

#[test]
fn fits_are_deterministic() {
    let (data, _) = mixture_samples(600, 14);
    let opts = options(KSelection::Bic, 5);
    let a = Gmm::fit(&data, &opts).unwrap();
    let b = Gmm::fit(&data, &opts).unwrap();
    assert_eq!(a.means(), b.means());
    assert_eq!(a.weights(), b.weights());
    let mut r1 = ChaCha8Rng::seed_from_u64(3);
    let mut r2 = ChaCha8Rng::seed_from_u64(3);
    assert_eq!(a.sample(50, &mut r1), b.sample(50, &mut r2));
}

#[test]
fn samples_follow_the_weights_and_means() {
    let (data, _) = mixture_samples(1500, 15);
    let gmm = Gmm::fit(&data, &options(KSelection::Fixed(3), 3)).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let mut counts = [0usize; 3];
    let mut sum = [0.0f64; 10];
    let n = 20_000;
    for _ in 0..n {
        let (k, x) = gmm.sample_one(&mut rng);
        counts[k] += 1;
        for (s, v) in sum.iter_mut().zip(x) {
            *s += f64::from(v);
        }
    }
    for (c, w) in counts.iter().zip(gmm.weights()) {
        assert!((*c as f64 / n as f64 - w).abs() < 0.02);
    }
    let data_mean: Vec<f64> = (0..10)
        .map(|d| data.iter().map(|a| f64::from(a[d])).sum::<f64>() / data.len() as f64)
        .collect();
    for (s, m) in sum.iter().zip(data_mean) {
        assert!((s / n as f64 - m).abs() < 0.02);
    }
}

#[test]
fn degenerate_inputs_fall_back_without_nan() {
    let opts = options(KSelection::Bic, 7);
    assert_eq!(Gmm::fit(&[], &opts).unwrap_err(), Error::NoSamples);
    let a: Action = [0.0, 0.0, 0.0, 1.0, 0.3, 0.1, 0.5, 0.0, 0.0, 1.0];
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    for data in [vec![a], vec![a; 50], vec![a, a, [0.0; 10]]] {
        for selection in [KSelection::Bic, KSelection::Fixed(7)] {
            let gmm = Gmm::fit(
                &data,
                &FitOptions {
                    selection,
                    ..opts.clone()
                },
            )
            .unwrap();
            let distinct = if data.len() == 3 { 2 } else { 1 };
            assert!(
                gmm.k() <= distinct,
                "K {} on {distinct} distinct samples",
                gmm.k()
            );
            assert_eq!(gmm.summary().k_cap, distinct);
            let s = gmm.summary();
            assert!(
                s.mean_log_likelihood.is_finite() && s.bic.is_finite(),
                "{s:?}"
            );
            for x in gmm.sample(200, &mut rng) {
                assert!(x.iter().all(|v| v.is_finite()), "{x:?}");
            }
            assert!(gmm.log_pdf(&a).is_finite());
        }
    }
    // One sample: K = 1 at the sample with the floor covariance.
    let gmm = Gmm::fit(&[a], &opts).unwrap();
    let m = gmm.means()[0];
    assert!(
        m.iter()
            .zip(a)
            .all(|(x, y)| (x - f64::from(y)).abs() < 1e-12)
    );
    let cov = gmm.covariance(0).unwrap();
    assert!((cov[4][4] - opts.reg_covar).abs() < 1e-12 && cov[4][5] == 0.0);
}

#[test]
fn bad_input_is_an_error_not_a_nan() {
    let opts = options(KSelection::Bic, 7);
    let mut data = mixture_samples(20, 16).0;
    data[7][5] = f32::NAN;
    assert_eq!(
        Gmm::fit(&data, &opts).unwrap_err(),
        Error::NotFinite {
            what: "action",
            index: 7
        }
    );
    let zero_reg = FitOptions {
        reg_covar: 0.0,
        ..opts
    };
    assert!(matches!(
        Gmm::fit(&mixture_samples(20, 16).0, &zero_reg),
        Err(Error::InvalidConfig {
            field: "reg_covar",
            ..
        })
    ));
}

#[test]
fn serde_round_trip_and_validation() {
    let (data, _) = mixture_samples(500, 17);
    let gmm = Gmm::fit(&data, &options(KSelection::Bic, 4)).unwrap();
    let json = serde_json::to_string(&gmm).unwrap();
    let back: Gmm = serde_json::from_str(&json).unwrap();
    assert_eq!(back.k(), gmm.k());
    // serde_json without its `float_roundtrip` feature may be 1 ulp off.
    let (s, t) = (back.summary(), gmm.summary());
    assert_eq!(
        (s.k_cap, s.iterations, s.sweep_samples),
        (t.k_cap, t.iterations, t.sweep_samples)
    );
    assert!((s.bic - t.bic).abs() < 1e-6 * t.bic.abs());
    for (a, b) in back.means().iter().zip(gmm.means()) {
        assert!(a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12));
    }
    for x in &data[..20] {
        assert!((back.log_pdf(x) - gmm.log_pdf(x)).abs() < 1e-6);
    }
    // A stored mixture that is not a distribution is refused on load.
    let mut v: serde_json::Value = serde_json::from_str(&json).unwrap();
    v["weights"][0] = serde_json::json!(5.0);
    let err = serde_json::from_value::<Gmm>(v.clone())
        .unwrap_err()
        .to_string();
    assert!(err.contains("sum to 1"), "{err}");
    let mut v: serde_json::Value = serde_json::from_str(&json).unwrap();
    v["covariances"][0][0][0] = serde_json::json!(-1.0);
    let err = serde_json::from_value::<Gmm>(v).unwrap_err().to_string();
    assert!(err.contains("positive definite"), "{err}");
}
