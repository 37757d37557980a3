//! The object point cloud as `foxglove.PointCloud`: per point `x, y, z`
//! (f32, world frame, metres) at offsets 0, 4, 8 and `label` (u16) at 12, a
//! 16-byte stride (2 bytes of padding keep the floats aligned). Exact.

use actaim_camera::PointCloud;
use foxglove::bytes::Bytes;
use foxglove::messages::packed_element_field::NumericType;
use foxglove::messages::{PackedElementField, PointCloud as FoxPointCloud};
use glam::{Quat, Vec3};

use super::{WORLD_FRAME, pose, timestamp};

const STRIDE: usize = 16;

fn field(name: &str, offset: u32, kind: NumericType) -> PackedElementField {
    PackedElementField {
        name: name.to_owned(),
        offset,
        r#type: kind as i32,
    }
}

/// The message of `cloud` (labels missing from an inconsistent cloud read
/// as 0).
pub(crate) fn message(cloud: &PointCloud, log_time_ns: u64) -> FoxPointCloud {
    let mut data = Vec::with_capacity(cloud.len() * STRIDE);
    for (i, p) in cloud.points_world.iter().enumerate() {
        data.extend_from_slice(&p.x.to_le_bytes());
        data.extend_from_slice(&p.y.to_le_bytes());
        data.extend_from_slice(&p.z.to_le_bytes());
        data.extend_from_slice(&cloud.labels.get(i).copied().unwrap_or(0).to_le_bytes());
        data.extend_from_slice(&[0, 0]);
    }
    FoxPointCloud {
        timestamp: Some(timestamp(log_time_ns)),
        frame_id: WORLD_FRAME.to_owned(),
        pose: Some(pose(Vec3::ZERO, Quat::IDENTITY)),
        point_stride: STRIDE as u32,
        fields: vec![
            field("x", 0, NumericType::Float32),
            field("y", 4, NumericType::Float32),
            field("z", 8, NumericType::Float32),
            field("label", 12, NumericType::Uint16),
        ],
        data: Bytes::from(data),
    }
}

fn f32_at(b: &[u8], at: usize) -> f32 {
    f32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

/// The cloud of a message this crate wrote.
pub(crate) fn decode(msg: &FoxPointCloud) -> Result<PointCloud, String> {
    if msg.point_stride as usize != STRIDE
        || !msg.data.len().is_multiple_of(STRIDE)
        || msg.fields.len() != 4
    {
        return Err(format!(
            "stride {} with {} fields and {} bytes is not this format's layout",
            msg.point_stride,
            msg.fields.len(),
            msg.data.len()
        ));
    }
    let mut cloud = PointCloud::default();
    for p in msg.data.chunks_exact(STRIDE) {
        cloud
            .points_world
            .push(Vec3::new(f32_at(p, 0), f32_at(p, 4), f32_at(p, 8)));
        cloud.labels.push(u16::from_le_bytes([p[12], p[13]]));
    }
    Ok(cloud)
}
