//! Gripper poses as `foxglove.FrameTransform` from `world` to `gripper`,
//! one message per pose at the pose's log time, so that Foxglove's 3D panel
//! animates the gripper. Position and rotation are exact (f32 widened to
//! f64); time and opening are in `/interaction/meta`.

use foxglove::messages::FrameTransform;

use super::{GRIPPER_FRAME, WORLD_FRAME, quat_of, quaternion, timestamp, vec3_of, vector3};
use crate::record::GripperPose;

/// The message of one pose.
pub(crate) fn message(pose: &GripperPose, log_time_ns: u64) -> FrameTransform {
    FrameTransform {
        timestamp: Some(timestamp(log_time_ns)),
        parent_frame_id: WORLD_FRAME.to_owned(),
        child_frame_id: GRIPPER_FRAME.to_owned(),
        translation: Some(vector3(pose.position_world)),
        rotation: Some(quaternion(pose.rotation_world)),
    }
}

/// The pose of a message, with its time and opening from the meta.
pub(crate) fn decode(msg: &FrameTransform, t_s: f32, opening_m: f32) -> GripperPose {
    GripperPose {
        t_s,
        position_world: vec3_of(msg.translation.as_ref()),
        rotation_world: quat_of(msg.rotation.as_ref()),
        opening_m,
    }
}
