//! GMM refit cost: the target is <= 20 ms per task for 1,600
//! successful actions (8 rounds x 200 in the public ActAIM code), K up to 7
//! (2 * 3 DoF + 1), on one core.

use actaim_sampler::gmm::{FitOptions, Gmm};
use actaim_sampler::random::standard_normal;
use actaim_sampler::{Action, KSelection, SamplerConfig};
use criterion::{Criterion, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

/// 1,600 actions from 5 action clusters, like a task's successes: a few
/// grasp orientations and contact regions, F spread around a mode.
fn successes(n: usize) -> Vec<Action> {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let centers: Vec<Action> = (0..5)
        .map(|_| {
            std::array::from_fn(|i| {
                if i == 3 {
                    0.8
                } else {
                    rng.random_range(-0.6..0.6)
                }
            })
        })
        .collect();
    (0..n)
        .map(|i| {
            let c = &centers[i % centers.len()];
            std::array::from_fn(|d| c[d] + 0.05 * standard_normal(&mut rng) as f32)
        })
        .collect()
}

/// A harder, more realistic shape: two contact patches, uniform over a
/// rectangle each (not Gaussian, so BIC keeps adding components up to 7),
/// orientations and F spread over cones. EM converges slowest on this.
fn patches(n: usize) -> Vec<Action> {
    let mut rng = ChaCha8Rng::seed_from_u64(43);
    (0..n)
        .map(|i| {
            let side = if i % 3 == 0 { -1.0 } else { 1.0 };
            let q = [0.1 * side, rng.random_range(-0.3..0.3), 0.2, 0.9];
            let p = [
                0.4,
                side * 0.3 + rng.random_range(-0.1..0.1),
                rng.random_range(0.2..0.9),
            ];
            let f = [
                rng.random_range(-1.0..-0.5),
                rng.random_range(-0.4..0.4),
                rng.random_range(-0.4..0.4),
            ];
            [q[0], q[1], q[2], q[3], p[0], p[1], p[2], f[0], f[1], f[2]]
        })
        .collect()
}

fn options(selection: KSelection) -> FitOptions {
    FitOptions {
        selection,
        ..SamplerConfig::default().fit_options(3, 7)
    }
}

fn bench(c: &mut Criterion) {
    let data = successes(1600);
    let bic = options(KSelection::Bic);
    let fixed = options(KSelection::Fixed(7));
    let fit = Gmm::fit(&data, &bic).expect("fit");
    eprintln!("BIC chose K = {} ({:?})", fit.k(), fit.summary());
    c.bench_function("refit_1600_bic_k1_to_7", |b| {
        b.iter(|| Gmm::fit(black_box(&data), &bic).expect("fit"))
    });
    c.bench_function("refit_1600_fixed_k7", |b| {
        b.iter(|| Gmm::fit(black_box(&data), &fixed).expect("fit"))
    });
    let hard = patches(1600);
    let fit = Gmm::fit(&hard, &bic).expect("fit");
    eprintln!("patches: BIC chose K = {} ({:?})", fit.k(), fit.summary());
    c.bench_function("refit_1600_patches_bic_k1_to_7", |b| {
        b.iter(|| Gmm::fit(black_box(&hard), &bic).expect("fit"))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);
