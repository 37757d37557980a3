//! The input normalisation shared by the trainer and the workers: depth in
//! metres to the values the network sees.
//!
//! # The rule
//! For [`Normalization::Nearness`] with far clip `far_m` (4 m by default),
//! pixel by pixel, row-major with row 0 at the top (as [`DepthImage`]):
//!
//! ```text
//! value = clamp(1 - depth_m / far_m, 0, 1)   where depth_m > 0 and finite (a hit)
//! value = 0                                  elsewhere (nothing hit)
//! ```
//!
//! # Why this rule
//! - **A fixed, object-independent scale.** The label thresholds
//!   `||E(D1) - E(D0)||` with lambda; a per-image min-max stretch would
//!   change every pixel of the picture when a drawer moves closer than the
//!   nearest surface (or a door swings past the farthest), so the code would
//!   move by an amount unrelated to how much of the object moved. With a
//!   fixed scale only the pixels the moving part covers or uncovers change,
//!   and identical geometry gives identical input.
//! - **Near is bright, nothing is 0.** Inverting depth makes "nothing hit"
//!   and "far away" the same value (0), continuous with hits that approach
//!   the far clip, and it makes the convolutions' zero padding mean "nothing
//!   there" rather than "a wall at the lens" as `depth / far` would.
//! - **Images are never resized.** Workers render at the encoder's input size
//!   and the trainer trains on those same renders; a silent resample would be
//!   one more rule that tch and this crate would have to reproduce exactly, so
//!   a size mismatch is an error ([`Error::ImageSize`]).

use actaim_camera::DepthImage;

use crate::description::{InputSpec, Normalization};
use crate::{Error, Result};

/// The network input value of one depth in metres (`0` or non-finite = no
/// hit).
#[must_use]
pub fn normalize_depth(depth_m: f32, normalization: Normalization) -> f32 {
    match normalization {
        Normalization::Nearness { far_m } => {
            if depth_m > 0.0 && depth_m.is_finite() {
                (1.0 - depth_m / far_m).clamp(0.0, 1.0)
            } else {
                0.0
            }
        }
    }
}

/// The network input of one image: `height * width` values, row-major.
///
/// # Errors
/// [`Error::InconsistentImage`] if the depth buffer does not hold
/// `width * height` values; [`Error::ImageSize`] if the image is not the
/// input's size.
pub fn preprocess(image: &DepthImage, input: &InputSpec) -> Result<Vec<f32>> {
    let mut out = Vec::with_capacity(image.pixel_count());
    preprocess_into(image, input, &mut out)?;
    Ok(out)
}

/// As [`preprocess`], appending to `out` (for batches without a copy).
///
/// # Errors
/// As [`preprocess`]; `out` is unchanged on error.
pub fn preprocess_into(image: &DepthImage, input: &InputSpec, out: &mut Vec<f32>) -> Result<()> {
    if image.depth_m.len() != image.pixel_count() {
        return Err(Error::InconsistentImage {
            width: image.width,
            height: image.height,
            len: image.depth_m.len(),
        });
    }
    if image.width != input.width || image.height != input.height {
        return Err(Error::ImageSize {
            width: image.width,
            height: image.height,
            expected_width: input.width,
            expected_height: input.height,
        });
    }
    out.extend(
        image
            .depth_m
            .iter()
            .map(|&d| normalize_depth(d, input.normalization)),
    );
    Ok(())
}
