//! Synthetic records of realistic size: 128x128 depth images (a smooth
//! gradient with a hole), a few thousand cloud points, a 40^3 TSDF, 24
//! gripper poses. Seeded, so every run writes the same records.

use actaim_camera::{DepthImage, PointCloud, Tsdf, TsdfConfig};
use actaim_shards::{
    CameraParams, GripperPose, GroundTruth, Interaction, TaskKey, TaskObservation,
};
use glam::{Quat, Vec3};

/// A tiny deterministic generator (splitmix64), to keep the tests free of
/// extra dependencies.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    pub fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n
    }
}

pub const SIDE: u32 = 128;

/// A smooth gradient from 0.8 m to 1.6 m with a round hole (no hit), plus
/// sub-millimetre noise so that values are not on the millimetre grid.
pub fn depth_image(seed: u64) -> DepthImage {
    let mut rng = Rng(seed);
    let mut image = DepthImage::empty(SIDE, SIDE);
    let (cx, cy) = (40.0 + (seed % 40) as f32, 64.0);
    for v in 0..SIDE {
        for u in 0..SIDE {
            let k = (v * SIDE + u) as usize;
            let (du, dv) = (u as f32 - cx, v as f32 - cy);
            if du * du + dv * dv < 100.0 {
                continue;
            }
            image.depth_m[k] = 0.8 + 0.8 * (u + v) as f32 / (2 * SIDE) as f32 + 0.0004 * rng.f32();
            image.label[k] = if u > 64 { 2 } else { 1 };
        }
    }
    image
}

pub fn task_key(i: u32) -> TaskKey {
    TaskKey {
        object: format!("door_{i}"),
        category: "door".to_owned(),
        instance: i,
        state: 1,
        view: 2,
    }
}

pub fn task(i: u32) -> TaskObservation {
    let mut rng = Rng(1000 + u64::from(i));
    let depth_before = depth_image(u64::from(i));
    let cloud = PointCloud {
        points_world: (0..4000)
            .map(|_| Vec3::new(rng.f32(), rng.f32() - 0.5, rng.f32() * 1.2))
            .collect(),
        labels: (0..4000).map(|k| 1 + (k % 3) as u16).collect(),
    };
    let mut tsdf = Tsdf::new_cube(Vec3::new(0.5, 0.0, 0.6), 1.2, TsdfConfig::default()).unwrap();
    for (k, (v, w)) in tsdf
        .values
        .iter_mut()
        .zip(tsdf.weights.iter_mut())
        .enumerate()
    {
        if k % 7 != 0 {
            *v = (k as f32 * 0.001).sin();
            *w = (k % 5) as f32;
        }
    }
    TaskObservation {
        task: task_key(i),
        camera: CameraParams {
            world_from_camera_translation: Vec3::new(2.0, 0.1, 1.3),
            world_from_camera_rotation: Quat::from_rotation_y(1.2).normalize(),
            fov_y_rad: 0.9,
            width: SIDE,
            height: SIDE,
        },
        depth_before,
        cloud,
        tsdf,
    }
}

/// The `n`-th interaction of task `task_i`, with its ground truth.
pub fn interaction(task_i: u32, n: u64) -> (Interaction, GroundTruth) {
    let mut rng = Rng(n * 7919 + u64::from(task_i));
    let action_index = u64::from(task_i) * 1000 + n;
    let q = Quat::from_xyzw(rng.f32(), rng.f32(), rng.f32(), rng.f32() + 0.1).normalize();
    let mut action = [0.0; 10];
    action[..4].copy_from_slice(&q.to_array());
    for a in &mut action[4..] {
        *a = rng.f32() * 2.0 - 1.0;
    }
    let label = rng.below(3) == 0;
    let gripper_trajectory = (0..24)
        .map(|k| GripperPose {
            t_s: k as f32 * 0.05,
            position_world: Vec3::new(rng.f32(), rng.f32(), rng.f32()),
            rotation_world: q,
            opening_m: 0.04 * rng.f32(),
        })
        .collect();
    let interaction = Interaction {
        task_id: task_key(task_i).task_id(),
        action_index,
        lease_id: 77 + n / 10,
        round: (n / 25) as u32,
        action,
        label,
        embedding_change: rng.f32() * 3.0,
        encoder_version: 2,
        depth_after: depth_image(n + 17),
        gripper_trajectory,
    };
    let gt = GroundTruth {
        task_id: interaction.task_id.clone(),
        action_index,
        positions_before: vec![0.1, 0.0],
        positions_after: vec![0.1 + rng.f32(), 0.0],
        fractions_before: vec![0.0625, 0.0],
        fractions_after: vec![rng.f32(), 0.0],
        mode: label.then_some((0, true)),
    };
    (interaction, gt)
}

/// Whether two depth images agree within half a millimetre (and on labels
/// and holes exactly).
pub fn depth_close(a: &DepthImage, b: &DepthImage) -> bool {
    a.width == b.width
        && a.height == b.height
        && a.label == b.label
        && a.depth_m
            .iter()
            .zip(&b.depth_m)
            .all(|(x, y)| (*x == 0.0) == (*y == 0.0) && (x - y).abs() <= 0.0005 + 1e-6)
}

/// Asserts that a read-back interaction equals the original (depth within
/// 0.5 mm, everything else exact).
pub fn assert_interaction_eq(read: &Interaction, original: &Interaction) {
    assert_eq!(read.task_id, original.task_id);
    assert_eq!(read.action_index, original.action_index);
    assert_eq!(read.lease_id, original.lease_id);
    assert_eq!(read.round, original.round);
    let bits = |a: &[f32]| a.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&read.action), bits(&original.action));
    assert_eq!(read.label, original.label);
    assert_eq!(
        read.embedding_change.to_bits(),
        original.embedding_change.to_bits()
    );
    assert_eq!(read.encoder_version, original.encoder_version);
    assert_eq!(read.gripper_trajectory, original.gripper_trajectory);
    assert!(depth_close(&read.depth_after, &original.depth_after));
}

/// Writes `tasks` x `per_task` interactions (interleaved in small batches,
/// as a worker does) with `writer`; returns them in write order.
pub fn write_all(
    writer: &mut actaim_shards::ShardWriter,
    tasks: u32,
    per_task: u64,
) -> Vec<(Interaction, GroundTruth, actaim_shards::ShardPosition)> {
    let observations: Vec<_> = (0..tasks).map(task).collect();
    let mut out = Vec::new();
    for batch in 0..per_task.div_ceil(10) {
        for (t, obs) in observations.iter().enumerate() {
            writer.write_task(obs).unwrap();
            for n in batch * 10..((batch + 1) * 10).min(per_task) {
                let (i, gt) = interaction(t as u32, n);
                let pos = writer.write_interaction(&i, &gt).unwrap();
                out.push((i, gt, pos));
            }
        }
    }
    out
}
