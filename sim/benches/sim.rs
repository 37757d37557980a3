//! Criterion benches of the simulator's hot paths, on one core: a cabinet
//! episode, depth rendering at 128 and 320 pixels, TSDF fusion of one view.
//! The workloads are the ones `actaim bench sim` reports.

#![allow(clippy::unwrap_used)]

use actaim_camera::render;
use actaim_sim::bench::CabinetWorkload;
use actaim_sim::observe::{ObserveConfig, is_object_label};
use criterion::{Criterion, criterion_group, criterion_main};

fn benches(c: &mut Criterion) {
    // Each measurement runs inside a one-thread pool: per-core figures, and
    // rayon work runs inline on that thread (as in a worker), not handed
    // from the bench thread to the pool on every call.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let w = CabinetWorkload::new().unwrap();
    c.bench_function("cabinet_episode", |b| {
        pool.install(|| b.iter(|| w.episode().unwrap()));
    });
    for side in [128, 320] {
        let (scene, camera) = w.view(side).unwrap();
        c.bench_function(&format!("depth_{side}x{side}"), |b| {
            pool.install(|| b.iter(|| render(&scene, &camera)));
        });
    }
    let (camera, depth) = w.depth128().unwrap();
    let mut tsdf = w
        .framing
        .empty_tsdf(&ObserveConfig::default().tsdf)
        .unwrap();
    c.bench_function("tsdf_fuse_128_into_40", |b| {
        pool.install(|| b.iter(|| tsdf.integrate(&depth, &camera, is_object_label).unwrap()));
    });
}

criterion_group!(sim, benches);
criterion_main!(sim);
