//! The TSDF as `foxglove.VoxelGrid`: fields `tsdf` and `weight` (f32) per
//! cell, interleaved (8-byte cell stride), cells in the camera crate's order
//! (x fastest, then y, then z), which is the Z-Y-X order VoxelGrid uses.
//! The pose is the grid's minimum corner. Values are exact; the truncation
//! distance lives in `/task/meta`. 40^3 cells are 512 KB before zstd.

use actaim_camera::Tsdf;
use foxglove::bytes::Bytes;
use foxglove::messages::packed_element_field::NumericType;
use foxglove::messages::{PackedElementField, VoxelGrid};
use glam::{Quat, Vec3};

use super::{WORLD_FRAME, pose, timestamp, vector3};

const CELL: usize = 8;

/// The message of `tsdf` (whose buffers the caller has checked).
pub(crate) fn message(tsdf: &Tsdf, log_time_ns: u64) -> VoxelGrid {
    let res = tsdf.resolution;
    let mut data = Vec::with_capacity(tsdf.values.len() * CELL);
    for (v, w) in tsdf.values.iter().zip(&tsdf.weights) {
        data.extend_from_slice(&v.to_le_bytes());
        data.extend_from_slice(&w.to_le_bytes());
    }
    #[allow(clippy::cast_possible_truncation)] // resolution <= 512
    let (res32, cell32) = (res as u32, CELL as u32);
    VoxelGrid {
        timestamp: Some(timestamp(log_time_ns)),
        frame_id: WORLD_FRAME.to_owned(),
        pose: Some(pose(tsdf.origin_world, Quat::IDENTITY)),
        row_count: res32,
        column_count: res32,
        cell_size: Some(vector3(Vec3::splat(tsdf.voxel_m))),
        slice_stride: cell32 * res32 * res32,
        row_stride: cell32 * res32,
        cell_stride: cell32,
        fields: vec![
            PackedElementField {
                name: "tsdf".to_owned(),
                offset: 0,
                r#type: NumericType::Float32 as i32,
            },
            PackedElementField {
                name: "weight".to_owned(),
                offset: 4,
                r#type: NumericType::Float32 as i32,
            },
        ],
        data: Bytes::from(data),
    }
}

/// Fills `shell` (from the task meta) with the values of `msg`.
pub(crate) fn decode(msg: &VoxelGrid, mut shell: Tsdf) -> Result<Tsdf, String> {
    let res = shell.resolution;
    let cells = res * res * res;
    if msg.row_count as usize != res
        || msg.column_count as usize != res
        || msg.cell_stride as usize != CELL
        || msg.data.len() != cells * CELL
    {
        return Err(format!(
            "{}x{} grid of {} bytes does not match resolution {res}",
            msg.row_count,
            msg.column_count,
            msg.data.len()
        ));
    }
    shell.values = Vec::with_capacity(cells);
    shell.weights = Vec::with_capacity(cells);
    for c in msg.data.chunks_exact(CELL) {
        shell
            .values
            .push(f32::from_le_bytes([c[0], c[1], c[2], c[3]]));
        shell
            .weights
            .push(f32::from_le_bytes([c[4], c[5], c[6], c[7]]));
    }
    Ok(shell)
}
