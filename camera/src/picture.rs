//! Depth images on disk: 16-bit millimetre PNGs (lossless to 1 mm, what the
//! data pipeline stores) and a false-colour PNG for people.

use std::path::Path;

use image::{DynamicImage, ImageBuffer, ImageFormat, Luma, Rgb};

use crate::depth::DepthImage;
use crate::error::{Error, Result};
use crate::scene::LABEL_BACKGROUND;

/// The label [`load_depth_png16`] gives every hit pixel.
pub const LABEL_LOADED_HIT: u16 = crate::scene::LABEL_OBJECT;

/// Writes a 16-bit grayscale PNG of the depth in millimetres: 0 = no hit;
/// hits are rounded and clamped to `1..=65535` mm, so a hit never reads back
/// as background and depths beyond 65.535 m saturate. Labels are not stored.
///
/// # Errors
/// [`Error::EmptyImage`] for an image with no pixels, [`Error::ImageMismatch`]
/// for inconsistent buffers, [`Error::Image`] if encoding or writing fails.
pub fn save_depth_png16(path: impl AsRef<Path>, image: &DepthImage) -> Result<()> {
    let path = path.as_ref();
    check_writable(image)?;
    let depth_mm: Vec<u16> = image
        .depth_m
        .iter()
        .map(|&d| {
            if d > 0.0 {
                (d * 1000.0).round().clamp(1.0, 65535.0) as u16
            } else {
                0
            }
        })
        .collect();
    let buffer = ImageBuffer::<Luma<u16>, _>::from_raw(image.width, image.height, depth_mm)
        .ok_or_else(|| mismatch(image))?;
    buffer
        .save_with_format(path, ImageFormat::Png)
        .map_err(|source| image_error(path, source))
}

/// Reads a PNG written by [`save_depth_png16`]: depth in metres from 16-bit
/// millimetres. The file holds no labels, so hit pixels are labelled
/// [`LABEL_LOADED_HIT`] (the object label, 2) and the rest [`LABEL_BACKGROUND`] (0).
///
/// # Errors
/// [`Error::Image`] if the file cannot be read or decoded,
/// [`Error::NotDepthPng16`] if it is not 16-bit grayscale.
pub fn load_depth_png16(path: impl AsRef<Path>) -> Result<DepthImage> {
    let path = path.as_ref();
    let decoded = image::open(path).map_err(|source| image_error(path, source))?;
    let DynamicImage::ImageLuma16(buffer) = decoded else {
        return Err(Error::NotDepthPng16 {
            path: path.to_owned(),
            found: format!("{:?}", decoded.color()),
        });
    };
    let (width, height) = buffer.dimensions();
    let raw = buffer.into_raw();
    Ok(DepthImage {
        width,
        height,
        depth_m: raw.iter().map(|&mm| f32::from(mm) / 1000.0).collect(),
        label: raw
            .iter()
            .map(|&mm| {
                if mm > 0 {
                    LABEL_LOADED_HIT
                } else {
                    LABEL_BACKGROUND
                }
            })
            .collect(),
    })
}

/// Writes an 8-bit RGB PNG for people: hit depths coloured with the TURBO
/// map from the image's nearest (blue) to farthest (red) hit, background
/// black.
///
/// # Errors
/// As [`save_depth_png16`].
pub fn save_depth_colormap_png(path: impl AsRef<Path>, image: &DepthImage) -> Result<()> {
    let path = path.as_ref();
    check_writable(image)?;
    depth_colormap(image)?
        .save_with_format(path, ImageFormat::Png)
        .map_err(|source| image_error(path, source))
}

/// The false-colour picture of [`save_depth_colormap_png`], in memory (for
/// contact sheets and plots).
///
/// # Errors
/// [`Error::ImageMismatch`] if the image's buffers are inconsistent.
pub fn depth_colormap(image: &DepthImage) -> Result<ImageBuffer<Rgb<u8>, Vec<u8>>> {
    let (lo, hi) = image.depth_range_m().unwrap_or((0.0, 1.0));
    let span = hi - lo;
    let mut rgb = Vec::with_capacity(image.pixel_count() * 3);
    for &d in &image.depth_m {
        if d > 0.0 {
            let t = if span > 0.0 { (d - lo) / span } else { 0.5 };
            let c = colorous::TURBO.eval_continuous(f64::from(t.clamp(0.0, 1.0)));
            rgb.extend_from_slice(&[c.r, c.g, c.b]);
        } else {
            rgb.extend_from_slice(&[0, 0, 0]);
        }
    }
    ImageBuffer::<Rgb<u8>, _>::from_raw(image.width, image.height, rgb)
        .ok_or_else(|| mismatch(image))
}

/// Refuses images that cannot be encoded.
fn check_writable(image: &DepthImage) -> Result<()> {
    if image.pixel_count() == 0 {
        return Err(Error::EmptyImage {
            width: image.width,
            height: image.height,
        });
    }
    if !image.is_consistent() {
        return Err(mismatch(image));
    }
    Ok(())
}

/// The error for buffers that do not hold `width * height` pixels.
fn mismatch(image: &DepthImage) -> Error {
    Error::ImageMismatch {
        image_width: image.width,
        image_height: image.height,
        camera_width: image.width,
        camera_height: image.height,
    }
}

/// An image error that names the path.
fn image_error(path: &Path, source: image::ImageError) -> Error {
    Error::Image {
        path: path.to_owned(),
        source,
    }
}
