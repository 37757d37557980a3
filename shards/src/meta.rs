//! The JSON messages of a shard (`/task/meta`, `/interaction/meta`,
//! `/eval_only/ground_truth`) and their conversion from and to the record
//! model.
//!
//! Every f32 is written widened to f64: serde_json prints the shortest f64
//! that parses back to the same f64, and the f64 narrows back to exactly the
//! original f32. (Printing the f32 itself would parse through f64 and could
//! round twice.)

use actaim_camera::Tsdf;
use glam::{Quat, Vec3};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::record::{
    CameraParams, GripperPose, GroundTruth, Interaction, TaskKey, TaskObservation,
};

/// The camera of `/task/meta`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct CameraJson {
    pub world_from_camera_translation: [f64; 3],
    pub world_from_camera_rotation_xyzw: [f64; 4],
    pub fov_y_rad: f64,
    pub width: u32,
    pub height: u32,
}

/// `/task/meta`: the task key, camera and the TSDF scalars the voxel grid
/// does not carry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct TaskMeta {
    pub task_id: String,
    pub ordinal: u32,
    pub task: TaskKey,
    pub camera: CameraJson,
    pub cloud_points: u64,
    pub tsdf_resolution: u32,
    pub tsdf_voxel_m: f64,
    pub tsdf_trunc_voxels: f64,
    pub tsdf_origin_world: [f64; 3],
}

/// `/interaction/meta`: everything of an interaction but its images and
/// gripper transforms.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct InteractionMeta {
    pub task_id: String,
    pub index_in_shard: u32,
    pub action_index: u64,
    pub lease_id: u64,
    pub round: u32,
    pub action: [f64; 10],
    pub label: bool,
    pub embedding_change: f64,
    pub encoder_version: u32,
    pub gripper_poses: u32,
    pub gripper_t_s: Vec<f64>,
    pub gripper_opening_m: Vec<f64>,
}

/// The mode of `/eval_only/ground_truth`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub(crate) struct ModeJson {
    pub dof: u32,
    pub increase: bool,
}

/// `/eval_only/ground_truth`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct GroundTruthJson {
    pub task_id: String,
    pub index_in_shard: u32,
    pub action_index: u64,
    pub positions_before: Vec<f64>,
    pub positions_after: Vec<f64>,
    pub fractions_before: Vec<f64>,
    pub fractions_after: Vec<f64>,
    pub mode: Option<ModeJson>,
}

fn wide<const N: usize>(v: [f32; N]) -> [f64; N] {
    v.map(f64::from)
}

fn wide_vec(v: &[f32]) -> Vec<f64> {
    v.iter().copied().map(f64::from).collect()
}

#[allow(clippy::cast_possible_truncation)] // the f64 was widened from an f32
fn narrow(v: f64) -> f32 {
    v as f32
}

fn narrow_vec(v: &[f64]) -> Vec<f32> {
    v.iter().copied().map(narrow).collect()
}

/// Checks that every value is finite: JSON has no NaN or infinity.
fn check_finite(what: &str, values: &[f32]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(Error::InvalidRecord(format!(
            "{what}[{i}] = {} is not finite",
            values[i]
        ))),
    }
}

impl TaskMeta {
    /// The meta message of `obs`, the `ordinal`-th task of its shard.
    pub(crate) fn new(obs: &TaskObservation, ordinal: u32) -> Result<Self> {
        let c = &obs.camera;
        let t = &obs.tsdf;
        check_finite(
            "camera",
            &[
                c.world_from_camera_translation.to_array().as_slice(),
                c.world_from_camera_rotation.to_array().as_slice(),
                &[c.fov_y_rad],
            ]
            .concat(),
        )?;
        check_finite(
            "tsdf scalars",
            &[
                t.origin_world.x,
                t.origin_world.y,
                t.origin_world.z,
                t.voxel_m,
                t.trunc_voxels,
            ],
        )?;
        Ok(Self {
            task_id: obs.task.task_id(),
            ordinal,
            task: obs.task.clone(),
            camera: CameraJson {
                world_from_camera_translation: wide(c.world_from_camera_translation.to_array()),
                world_from_camera_rotation_xyzw: wide(c.world_from_camera_rotation.to_array()),
                fov_y_rad: f64::from(c.fov_y_rad),
                width: c.width,
                height: c.height,
            },
            cloud_points: obs.cloud.len() as u64,
            tsdf_resolution: u32::try_from(t.resolution)
                .map_err(|_| Error::InvalidRecord(format!("tsdf resolution {}", t.resolution)))?,
            tsdf_voxel_m: f64::from(t.voxel_m),
            tsdf_trunc_voxels: f64::from(t.trunc_voxels),
            tsdf_origin_world: wide(t.origin_world.to_array()),
        })
    }

    /// The camera parameters.
    pub(crate) fn camera(&self) -> CameraParams {
        let c = &self.camera;
        CameraParams {
            world_from_camera_translation: Vec3::from_array(
                c.world_from_camera_translation.map(narrow),
            ),
            world_from_camera_rotation: Quat::from_array(
                c.world_from_camera_rotation_xyzw.map(narrow),
            ),
            fov_y_rad: narrow(c.fov_y_rad),
            width: c.width,
            height: c.height,
        }
    }

    /// An empty TSDF with this meta's scalars, for the voxel grid to fill.
    pub(crate) fn tsdf_shell(&self) -> Tsdf {
        Tsdf {
            origin_world: Vec3::from_array(self.tsdf_origin_world.map(narrow)),
            voxel_m: narrow(self.tsdf_voxel_m),
            resolution: self.tsdf_resolution as usize,
            trunc_voxels: narrow(self.tsdf_trunc_voxels),
            values: Vec::new(),
            weights: Vec::new(),
        }
    }
}

impl InteractionMeta {
    /// The meta message of `interaction`, the `index_in_shard`-th of its
    /// shard, whose trajectory the caller has already subsampled.
    pub(crate) fn new(
        interaction: &Interaction,
        index_in_shard: u32,
        poses: &[GripperPose],
    ) -> Result<Self> {
        check_finite("action", &interaction.action)?;
        check_finite("embedding_change", &[interaction.embedding_change])?;
        let t_s: Vec<f32> = poses.iter().map(|p| p.t_s).collect();
        let opening: Vec<f32> = poses.iter().map(|p| p.opening_m).collect();
        check_finite("gripper t_s", &t_s)?;
        check_finite("gripper opening", &opening)?;
        Ok(Self {
            task_id: interaction.task_id.clone(),
            index_in_shard,
            action_index: interaction.action_index,
            lease_id: interaction.lease_id,
            round: interaction.round,
            action: wide(interaction.action),
            label: interaction.label,
            embedding_change: f64::from(interaction.embedding_change),
            encoder_version: interaction.encoder_version,
            gripper_poses: u32::try_from(poses.len()).unwrap_or(u32::MAX),
            gripper_t_s: wide_vec(&t_s),
            gripper_opening_m: wide_vec(&opening),
        })
    }

    /// The action, narrowed back to f32.
    pub(crate) fn action(&self) -> [f32; 10] {
        self.action.map(narrow)
    }

    /// The embedding change, narrowed back to f32.
    pub(crate) fn embedding_change(&self) -> f32 {
        narrow(self.embedding_change)
    }

    /// The `i`-th pose's time and opening.
    pub(crate) fn pose_scalars(&self, i: usize) -> Option<(f32, f32)> {
        Some((
            narrow(*self.gripper_t_s.get(i)?),
            narrow(*self.gripper_opening_m.get(i)?),
        ))
    }
}

impl GroundTruthJson {
    /// The message of `gt` for the `index_in_shard`-th interaction.
    pub(crate) fn new(gt: &GroundTruth, index_in_shard: u32) -> Result<Self> {
        check_finite("positions_before", &gt.positions_before)?;
        check_finite("positions_after", &gt.positions_after)?;
        check_finite("fractions_before", &gt.fractions_before)?;
        check_finite("fractions_after", &gt.fractions_after)?;
        Ok(Self {
            task_id: gt.task_id.clone(),
            index_in_shard,
            action_index: gt.action_index,
            positions_before: wide_vec(&gt.positions_before),
            positions_after: wide_vec(&gt.positions_after),
            fractions_before: wide_vec(&gt.fractions_before),
            fractions_after: wide_vec(&gt.fractions_after),
            mode: gt.mode.map(|(dof, increase)| ModeJson { dof, increase }),
        })
    }

    /// The record-model ground truth.
    pub(crate) fn into_ground_truth(self) -> GroundTruth {
        GroundTruth {
            task_id: self.task_id,
            action_index: self.action_index,
            positions_before: narrow_vec(&self.positions_before),
            positions_after: narrow_vec(&self.positions_after),
            fractions_before: narrow_vec(&self.fractions_before),
            fractions_after: narrow_vec(&self.fractions_after),
            mode: self.mode.map(|m| (m.dof, m.increase)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// f32 widened to f64, printed and parsed by serde_json, narrows back to
    /// the same bits: over a spread of bit patterns (all finite f32 would
    /// take minutes).
    #[test]
    fn json_round_trips_f32_bits() {
        let mut state: u32 = 0x1234_5678;
        let mut values = vec![
            0.0f32,
            -0.0,
            f32::MIN_POSITIVE,
            f32::MAX,
            f32::MIN,
            1e-45,
            0.1,
            1.15,
        ];
        for _ in 0..200_000 {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            let v = f32::from_bits(state);
            if v.is_finite() {
                values.push(v);
            }
        }
        let json = serde_json::to_string(&wide_vec(&values)).unwrap();
        let back: Vec<f64> = serde_json::from_str(&json).unwrap();
        for (a, b) in values.iter().zip(narrow_vec(&back)) {
            assert_eq!(a.to_bits(), b.to_bits(), "{a:e}");
        }
    }
}
