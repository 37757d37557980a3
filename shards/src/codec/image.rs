//! Depth and label images as `foxglove.RawImage` with encoding `16UC1`.
//!
//! Depth is stored in whole millimetres (rounded; 0 = no hit; hits closer
//! than 1 mm store 1, farther than 65.535 m store 65535) because 16-bit
//! millimetres compress far better than f32 metres with sensor noise; the
//! round trip is within 0.5 mm. Labels are stored as they are.

use actaim_camera::DepthImage;
use foxglove::bytes::Bytes;
use foxglove::messages::RawImage;

use super::{CAMERA_FRAME, timestamp};
use crate::error::{Error, Result};

/// The RawImage encoding of both image kinds.
pub(crate) const ENCODING_16UC1: &str = "16UC1";

/// Millimetres of a depth in metres.
#[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)] // clamped first
fn depth_mm(depth_m: f32) -> u16 {
    if depth_m > 0.0 && depth_m.is_finite() {
        (depth_m * 1000.0).round().clamp(1.0, 65535.0) as u16
    } else {
        0
    }
}

fn raw_image(
    width: u32,
    height: u32,
    pixels: impl Iterator<Item = u16>,
    log_time_ns: u64,
) -> RawImage {
    let mut data = Vec::with_capacity(width as usize * height as usize * 2);
    for p in pixels {
        data.extend_from_slice(&p.to_le_bytes());
    }
    RawImage {
        timestamp: Some(timestamp(log_time_ns)),
        frame_id: CAMERA_FRAME.to_owned(),
        width,
        height,
        encoding: ENCODING_16UC1.to_owned(),
        step: width * 2,
        data: Bytes::from(data),
    }
}

/// Checks that `image` can be stored.
pub(crate) fn check(image: &DepthImage, what: &str) -> Result<()> {
    if image.is_consistent() && image.width <= 1 << 15 {
        Ok(())
    } else {
        Err(Error::InvalidRecord(format!(
            "{what}: {}x{} image with {} depths and {} labels",
            image.width,
            image.height,
            image.depth_m.len(),
            image.label.len()
        )))
    }
}

/// The depth message of `image` (see the module docs).
pub(crate) fn depth_message(image: &DepthImage, log_time_ns: u64) -> RawImage {
    raw_image(
        image.width,
        image.height,
        image.depth_m.iter().map(|&d| depth_mm(d)),
        log_time_ns,
    )
}

/// The label message of `image`.
pub(crate) fn label_message(image: &DepthImage, log_time_ns: u64) -> RawImage {
    raw_image(
        image.width,
        image.height,
        image.label.iter().copied(),
        log_time_ns,
    )
}

/// The 16-bit pixels of a message this crate wrote.
fn pixels(msg: &RawImage) -> Result<Vec<u16>, String> {
    if msg.encoding != ENCODING_16UC1 {
        return Err(format!(
            "encoding {:?}, expected {ENCODING_16UC1}",
            msg.encoding
        ));
    }
    let n = msg.width as usize * msg.height as usize;
    if msg.step != msg.width * 2 || msg.data.len() != n * 2 {
        return Err(format!(
            "{}x{} image with step {} and {} bytes",
            msg.width,
            msg.height,
            msg.step,
            msg.data.len()
        ));
    }
    Ok(msg
        .data
        .chunks_exact(2)
        .map(|b| u16::from_le_bytes([b[0], b[1]]))
        .collect())
}

/// The depth image of a depth and a label message.
pub(crate) fn decode(depth: &RawImage, labels: &RawImage) -> Result<DepthImage, String> {
    if (depth.width, depth.height) != (labels.width, labels.height) {
        return Err(format!(
            "depth {}x{} but labels {}x{}",
            depth.width, depth.height, labels.width, labels.height
        ));
    }
    let depth_m = pixels(depth)?
        .into_iter()
        .map(|mm| f32::from(mm) * 1e-3)
        .collect();
    Ok(DepthImage {
        width: depth.width,
        height: depth.height,
        depth_m,
        label: pixels(labels)?,
    })
}
