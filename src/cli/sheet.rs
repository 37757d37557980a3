//! A contact sheet: many depth pictures on one PNG a person can look at.

use std::path::Path;

use actaim_camera::DepthImage;
use anyhow::Context;
use image::{Rgb, RgbImage};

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
        let (ox, oy) = (
            (k % columns) as u32 * (w + gap),
            (k / columns) as u32 * (h + gap),
        );
        let (lo, hi) = img.depth_range_m().unwrap_or((0.0, 1.0));
        for v in 0..h {
            for u in 0..w {
                let d = img.depth_m[(v * w + u) as usize];
                let px = if d > 0.0 {
                    let t = if hi > lo { (d - lo) / (hi - lo) } else { 0.5 };
                    let c = colorous::TURBO.eval_continuous(f64::from(t.clamp(0.0, 1.0)));
                    Rgb([c.r, c.g, c.b])
                } else {
                    Rgb([0, 0, 0])
                };
                sheet.put_pixel(ox + u, oy + v, px);
            }
        }
    }
    sheet
        .save(path)
        .with_context(|| format!("writing {}", path.display()))
}
