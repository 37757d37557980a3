//! The record model: what a worker hands the writer and what the trainer
//! gets back, as plain Rust types independent of MCAP.

use actaim_camera::{Camera, DepthImage, PointCloud, Tsdf};
use glam::{Quat, Vec3};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// The most gripper poses stored per interaction: enough to draw the motion
/// in Foxglove, few enough that poses stay a small part of a shard.
pub const MAX_GRIPPER_POSES: usize = 32;

/// One task: an object instance in one initial state seen from one view.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct TaskKey {
    /// The object's name, e.g. `"door_3"`.
    pub object: String,
    /// The object's category, e.g. `"door"`.
    pub category: String,
    /// The instance number within the category.
    pub instance: u32,
    /// The index of the initial joint state.
    pub state: u32,
    /// The index of the camera view.
    pub view: u32,
}

impl TaskKey {
    /// The stable string id of the task, `"{object}/s{state}/v{view}"`, e.g.
    /// `"door_3/s1/v2"`: what interactions, the coordinator and the index use.
    #[must_use]
    pub fn task_id(&self) -> String {
        format!("{}/s{}/v{}", self.object, self.state, self.view)
    }
}

/// The camera a task was observed with: pose and intrinsics, enough to
/// back-project the depth image again.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CameraParams {
    /// The camera's position, world frame, metres.
    pub world_from_camera_translation: Vec3,
    /// The camera's orientation, world frame (glam's `x, y, z, w`).
    pub world_from_camera_rotation: Quat,
    /// Vertical field of view, radians.
    pub fov_y_rad: f32,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
}

impl CameraParams {
    /// The parameters of a camera crate [`Camera`].
    #[must_use]
    pub fn from_camera(camera: &Camera) -> Self {
        Self {
            world_from_camera_translation: camera.world_from_camera.translation,
            world_from_camera_rotation: camera.world_from_camera.rotation,
            fov_y_rad: camera.fov_y_rad,
            width: camera.width,
            height: camera.height,
        }
    }

    /// The camera crate [`Camera`] with these parameters.
    ///
    /// # Errors
    /// [`Error::InvalidRecord`] if the intrinsics cannot form an image.
    pub fn to_camera(&self) -> Result<Camera> {
        // The camera crate builds cameras from a pose type of parry's that
        // this crate does not name; `look_at` makes a valid camera whose
        // (public) pose fields are then overwritten.
        let mut camera = Camera::look_at(
            Vec3::Z,
            Vec3::ZERO,
            Vec3::Y,
            self.width,
            self.height,
            self.fov_y_rad,
        )
        .map_err(|e| Error::InvalidRecord(format!("camera: {e}")))?;
        camera.world_from_camera.translation = self.world_from_camera_translation;
        camera.world_from_camera.rotation = self.world_from_camera_rotation;
        Ok(camera)
    }
}

/// What is observed of a task before any action: written once per task per
/// shard.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskObservation {
    /// Which task.
    pub task: TaskKey,
    /// The camera the depth image was rendered with.
    pub camera: CameraParams,
    /// The depth image before any action (stored in millimetres, see the
    /// crate docs).
    pub depth_before: DepthImage,
    /// The object's point cloud, world frame (stored exactly).
    pub cloud: PointCloud,
    /// The task's TSDF (stored exactly, values and weights as f32).
    pub tsdf: Tsdf,
}

/// One pose of the gripper along an interaction.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GripperPose {
    /// Time since the start of the interaction, seconds.
    pub t_s: f32,
    /// The palm's position, world frame, metres.
    pub position_world: Vec3,
    /// The palm's orientation, world frame.
    pub rotation_world: Quat,
    /// The finger opening, metres.
    pub opening_m: f32,
}

impl From<(f32, Vec3, Quat, f32)> for GripperPose {
    fn from((t_s, position_world, rotation_world, opening_m): (f32, Vec3, Quat, f32)) -> Self {
        Self {
            t_s,
            position_world,
            rotation_world,
            opening_m,
        }
    }
}

/// One executed action and its outcome.
#[derive(Clone, Debug, PartialEq)]
pub struct Interaction {
    /// The task's [`TaskKey::task_id`].
    pub task_id: String,
    /// The coordinator's global id of the action.
    pub action_index: u64,
    /// The lease the action was executed under.
    pub lease_id: u64,
    /// The adaptive-collection round the action was drawn in.
    pub round: u32,
    /// The 10-d action: quaternion `x, y, z, w`, point `x, y, z` (world,
    /// metres), force direction `x, y, z`. Stored bit-exactly.
    pub action: [f32; 10],
    /// Whether the interaction changed the object (`||E(D1) - E(D0)|| >=
    /// lambda`).
    pub label: bool,
    /// `||E(D1) - E(D0)||_2` with the encoder of `encoder_version`. Stored
    /// bit-exactly.
    pub embedding_change: f32,
    /// The version of the depth encoder that labelled the interaction.
    pub encoder_version: u32,
    /// The depth image after the action, gripper out of view.
    pub depth_after: DepthImage,
    /// The gripper's poses in time order; the writer keeps at most
    /// [`MAX_GRIPPER_POSES`] (see [`subsample_trajectory`]).
    pub gripper_trajectory: Vec<GripperPose>,
}

/// The simulator's ground truth of one interaction: for evaluation only,
/// never for training (the method learns without it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroundTruth {
    /// The task's [`TaskKey::task_id`].
    pub task_id: String,
    /// The coordinator's global id of the action.
    pub action_index: u64,
    /// Joint positions before the action (radians or metres per joint).
    pub positions_before: Vec<f32>,
    /// Joint positions after the action.
    pub positions_after: Vec<f32>,
    /// Joint positions before, as fractions of each joint's range.
    pub fractions_before: Vec<f32>,
    /// Joint positions after, as fractions of each joint's range.
    pub fractions_after: Vec<f32>,
    /// The interaction mode reached, `(dof, increase)`, `None` if nothing
    /// moved.
    pub mode: Option<(u32, bool)>,
}

/// At most `max` poses of `poses`, evenly spaced and keeping the first and
/// the last; `poses` itself when it is short enough.
#[must_use]
pub fn subsample_trajectory(poses: &[GripperPose], max: usize) -> Vec<GripperPose> {
    let n = poses.len();
    if n <= max {
        return poses.to_vec();
    }
    if max <= 1 {
        return poses.last().into_iter().copied().take(max).collect();
    }
    // Index i of the output maps to round(i * (n - 1) / (max - 1)): strictly
    // increasing because n > max, so no pose repeats.
    (0..max)
        .map(|i| poses[(i * (n - 1) + (max - 1) / 2) / (max - 1)])
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn poses(n: usize) -> Vec<GripperPose> {
        (0..n)
            .map(|k| GripperPose {
                t_s: k as f32,
                position_world: Vec3::ZERO,
                rotation_world: Quat::IDENTITY,
                opening_m: 0.0,
            })
            .collect()
    }

    #[test]
    fn subsampling_keeps_ends_and_order() {
        assert_eq!(subsample_trajectory(&poses(5), 32).len(), 5);
        for n in [33, 64, 100, 1000] {
            let s = subsample_trajectory(&poses(n), 32);
            assert_eq!(s.len(), 32);
            assert_eq!(s[0].t_s, 0.0);
            assert_eq!(s[31].t_s, (n - 1) as f32);
            assert!(s.windows(2).all(|w| w[0].t_s < w[1].t_s));
        }
        assert_eq!(subsample_trajectory(&poses(10), 1)[0].t_s, 9.0);
        assert!(subsample_trajectory(&poses(10), 0).is_empty());
    }

    #[test]
    fn task_id_is_stable() {
        let key = TaskKey {
            object: "door_3".to_owned(),
            category: "door".to_owned(),
            instance: 3,
            state: 1,
            view: 2,
        };
        assert_eq!(key.task_id(), "door_3/s1/v2");
    }
}
