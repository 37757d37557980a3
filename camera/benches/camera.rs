//! Per-core figures of the camera: render at 128x128 and 320x320 and one
//! TSDF integration, on the demo cabinet scene, inside a one-thread rayon
//! pool.

use std::hint::black_box;

use actaim_camera::testing::{DEMO_CABINET_CENTER, demo_cabinet_camera, demo_cabinet_scene};
use actaim_camera::{Tsdf, TsdfConfig, render};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};

fn camera_benches(c: &mut Criterion) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("one-thread pool");
    let scene = demo_cabinet_scene();
    let mut group = c.benchmark_group("camera_1core");
    group.throughput(Throughput::Elements(1));
    for side in [128_u32, 320] {
        let camera = demo_cabinet_camera(1, side, side).expect("camera");
        group.bench_function(format!("render_{side}x{side}"), |b| {
            pool.install(|| b.iter(|| black_box(render(black_box(&scene), &camera))));
        });
    }
    let camera = demo_cabinet_camera(1, 128, 128).expect("camera");
    let image = render(&scene, &camera);
    let empty = Tsdf::new_cube(DEMO_CABINET_CENTER, 1.3, TsdfConfig::default()).expect("tsdf");
    group.bench_function("tsdf_integrate_128x128_into_40cubed", |b| {
        pool.install(|| {
            b.iter_batched_ref(
                || empty.clone(),
                |tsdf| tsdf.integrate(&image, &camera, |_| true),
                criterion::BatchSize::SmallInput,
            );
        });
    });
    group.finish();
}

criterion_group!(benches, camera_benches);
criterion_main!(benches);
