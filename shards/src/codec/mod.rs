//! Conversions between the record model and the Foxglove protobuf messages
//! a shard stores, one file per message type.

pub(crate) mod cloud;
pub(crate) mod image;
pub(crate) mod transform;
pub(crate) mod voxel;

use foxglove::messages::{Pose, Quaternion, Timestamp, Vector3};
use glam::{Quat, Vec3};

/// The frame of the object cloud, the TSDF and the gripper's parent.
pub(crate) const WORLD_FRAME: &str = "world";

/// The frame of the depth images.
pub(crate) const CAMERA_FRAME: &str = "camera";

/// The child frame of the gripper transforms.
pub(crate) const GRIPPER_FRAME: &str = "gripper";

/// A Foxglove timestamp of `ns` nanoseconds since the epoch.
pub(crate) fn timestamp(ns: u64) -> Timestamp {
    // Seconds fit u32 until 2106; later ones saturate.
    let sec = u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX);
    #[allow(clippy::cast_possible_truncation)] // < 1e9
    let nsec = (ns % 1_000_000_000) as u32;
    Timestamp::new(sec, nsec)
}

/// A Foxglove vector; f32 to f64 is exact.
pub(crate) fn vector3(v: Vec3) -> Vector3 {
    Vector3 {
        x: f64::from(v.x),
        y: f64::from(v.y),
        z: f64::from(v.z),
    }
}

/// A Foxglove quaternion; f32 to f64 is exact.
pub(crate) fn quaternion(q: Quat) -> Quaternion {
    Quaternion {
        x: f64::from(q.x),
        y: f64::from(q.y),
        z: f64::from(q.z),
        w: f64::from(q.w),
    }
}

/// A Foxglove pose.
pub(crate) fn pose(position: Vec3, orientation: Quat) -> Pose {
    Pose {
        position: Some(vector3(position)),
        orientation: Some(quaternion(orientation)),
    }
}

/// Back to glam; exact for values that were widened from f32.
#[allow(clippy::cast_possible_truncation)]
pub(crate) fn vec3_of(v: Option<&Vector3>) -> Vec3 {
    v.map_or(Vec3::ZERO, |v| {
        Vec3::new(v.x as f32, v.y as f32, v.z as f32)
    })
}

/// Back to glam; exact for values that were widened from f32.
#[allow(clippy::cast_possible_truncation)]
pub(crate) fn quat_of(q: Option<&Quaternion>) -> Quat {
    q.map_or(Quat::IDENTITY, |q| {
        Quat::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32)
    })
}
