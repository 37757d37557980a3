//! Writing 1,000 interactions of 128x128 depth (the worker's load): the
//! writer must stay well under 1 ms per interaction. Also reading them back.
#![allow(clippy::unwrap_used)]

use std::time::Duration;

use actaim_camera::{DepthImage, PointCloud, Tsdf, TsdfConfig};
use actaim_shards::{
    CameraParams, GripperPose, GroundTruth, Interaction, ShardReader, ShardWriter, TaskKey,
    TaskObservation,
};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::{Quat, Vec3};

const SIDE: u32 = 128;
const INTERACTIONS: u64 = 1000;

/// A gradient with a hole and millimetre-scale noise, like a rendered view.
fn depth(seed: u64) -> DepthImage {
    let mut image = DepthImage::empty(SIDE, SIDE);
    let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    for v in 0..SIDE {
        for u in 0..SIDE {
            let k = (v * SIDE + u) as usize;
            if (u as i32 - 64).pow(2) + (v as i32 - 64).pow(2) < 300 {
                continue;
            }
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let noise = (state % 1000) as f32 * 1e-6;
            image.depth_m[k] = 0.9 + 0.5 * (u + v) as f32 / 256.0 + noise;
            image.label[k] = 1 + u16::from(u > 64);
        }
    }
    image
}

fn task() -> TaskObservation {
    let mut tsdf = Tsdf::new_cube(Vec3::new(0.5, 0.0, 0.6), 1.2, TsdfConfig::default()).unwrap();
    for (k, v) in tsdf
        .values
        .iter_mut()
        .enumerate()
        .filter(|(k, _)| k % 40 < 5)
    {
        *v = (k as f32 * 0.01).sin();
    }
    TaskObservation {
        task: TaskKey {
            object: "door_3".to_owned(),
            category: "door".to_owned(),
            instance: 3,
            state: 1,
            view: 2,
        },
        camera: CameraParams {
            world_from_camera_translation: Vec3::new(2.0, 0.0, 1.2),
            world_from_camera_rotation: Quat::IDENTITY,
            fov_y_rad: 0.9,
            width: SIDE,
            height: SIDE,
        },
        depth_before: depth(0),
        cloud: PointCloud {
            points_world: (0..4000).map(|k| Vec3::splat(k as f32 * 1e-4)).collect(),
            labels: vec![1; 4000],
        },
        tsdf,
    }
}

fn interactions() -> Vec<(Interaction, GroundTruth)> {
    (0..INTERACTIONS)
        .map(|n| {
            let task_id = "door_3/s1/v2".to_owned();
            let interaction = Interaction {
                task_id: task_id.clone(),
                action_index: n,
                lease_id: n / 64,
                round: 0,
                action: [0.0, 0.0, 0.0, 1.0, 0.5, 0.1, 0.9, 0.0, 0.0, 1.0],
                label: n % 3 == 0,
                embedding_change: n as f32 * 0.01,
                encoder_version: 1,
                depth_after: depth(n + 1),
                gripper_trajectory: (0..32)
                    .map(|k| GripperPose {
                        t_s: k as f32 / 30.0,
                        position_world: Vec3::new(0.5, 0.0, k as f32 * 0.01),
                        rotation_world: Quat::IDENTITY,
                        opening_m: 0.02,
                    })
                    .collect(),
            };
            let gt = GroundTruth {
                task_id,
                action_index: n,
                positions_before: vec![0.0],
                positions_after: vec![0.1],
                fractions_before: vec![0.0],
                fractions_after: vec![0.06],
                mode: Some((0, true)),
            };
            (interaction, gt)
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let task = task();
    let records = interactions();
    let mut group = c.benchmark_group("shards");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(10));
    group.throughput(Throughput::Elements(INTERACTIONS));
    group.bench_function("write_1000_interactions_128x128", |b| {
        b.iter_with_setup(
            || tempfile::tempdir().unwrap(),
            |dir| {
                let mut writer = ShardWriter::create(dir.path(), "bench", 1 << 30).unwrap();
                writer.write_task(&task).unwrap();
                for (i, gt) in &records {
                    writer.write_interaction(i, gt).unwrap();
                }
                writer.finish().unwrap();
                dir
            },
        );
    });
    let dir = tempfile::tempdir().unwrap();
    let mut writer = ShardWriter::create(dir.path(), "bench", 1 << 30).unwrap();
    writer.write_task(&task).unwrap();
    for (i, gt) in &records {
        writer.write_interaction(i, gt).unwrap();
    }
    let info = writer.finish().unwrap().remove(0);
    eprintln!(
        "shard of {INTERACTIONS} interactions: {} bytes ({:.1} KiB per interaction)",
        info.bytes,
        info.bytes as f64 / INTERACTIONS as f64 / 1024.0
    );
    group.bench_function("read_1000_interactions_128x128", |b| {
        b.iter(|| {
            let reader = ShardReader::open(&info.path).unwrap();
            let mut n = 0;
            for record in reader.interactions() {
                std::hint::black_box(record.unwrap());
                n += 1;
            }
            n
        });
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
