//! A contact sheet: many depth pictures on one PNG a person can look at.

use std::path::Path;

use actaim_camera::{DepthImage, depth_colormap};
use anyhow::Context;
use image::{Rgb, RgbImage, imageops};

/// Lays `images` out `columns` wide, each colour-mapped over its own range.
pub fn save_sheet(path: &Path, images: &[DepthImage], columns: usize) -> anyhow::Result<()> {
    let Some(first) = images.iter().find(|i| i.width > 0) else {
        anyhow::bail!("no pictures for {}", path.display());
    };
    let (w, h) = (first.width, first.height);
    let columns = columns.max(1);
    let rows = images.len().div_ceil(columns);
    let gap = 2;
    let mut sheet = RgbImage::from_pixel(
        columns as u32 * (w + gap),
        rows as u32 * (h + gap),
        Rgb([40, 40, 40]),
    );
    for (k, img) in images.iter().enumerate() {
        if img.width != w || img.height != h {
            continue;
        }
        let (x, y) = (
            (k % columns) as u32 * (w + gap),
            (k / columns) as u32 * (h + gap),
        );
        imageops::replace(
            &mut sheet,
            &depth_colormap(img)?,
            i64::from(x),
            i64::from(y),
        );
    }
    sheet
        .save(path)
        .with_context(|| format!("writing {}", path.display()))
}
