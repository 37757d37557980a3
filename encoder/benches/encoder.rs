//! Encoding one 128x128 depth image with the default description, on one
//! thread (a rayon pool of one, the way a worker running one simulation per
//! core should call it) and on rayon's global pool for comparison.
//!
//! `cargo bench -p actaim-encoder`; set `RAYON_NUM_THREADS=1` too so that
//! candle's matmul does not even split its work into tasks.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;

use actaim_camera::DepthImage;
use actaim_encoder::{DepthEncoder, EncoderDescription};
use criterion::{Criterion, criterion_group, criterion_main};

fn scene() -> DepthImage {
    // A wall at 2.5 m with a box face at 1.6 m: the values do not change the
    // cost, but a realistic image keeps the ReLUs half on.
    let mut img = DepthImage::empty(128, 128);
    for v in 0..128u32 {
        for u in 0..128u32 {
            let i = (v * 128 + u) as usize;
            img.depth_m[i] = if (30..100).contains(&u) && (20..110).contains(&v) {
                1.6
            } else {
                2.5
            };
        }
    }
    img
}

fn bench(c: &mut Criterion) {
    let description = EncoderDescription::default_for(128, 128).unwrap();
    let encoder = DepthEncoder::random(description, 1).unwrap();
    let img = scene();
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a rayon pool of one thread");

    c.bench_function("encode_128x128_one_thread", |b| {
        b.iter(|| one.install(|| encoder.encode(black_box(&img)).unwrap()));
    });
    let batch: Vec<&DepthImage> = std::iter::repeat_n(&img, 8).collect();
    c.bench_function("encode_batch8_128x128_one_thread", |b| {
        b.iter(|| one.install(|| encoder.encode_batch(black_box(&batch)).unwrap()));
    });
    c.bench_function("encode_128x128_global_pool", |b| {
        b.iter(|| encoder.encode(black_box(&img)).unwrap());
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
