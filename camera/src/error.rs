//! The error type of the camera crate.

use std::path::PathBuf;

/// Everything that can go wrong in this crate.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Reading or writing a file failed.
    #[error("i/o error on {path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// Encoding or decoding a picture failed.
    #[error("image error on {path}")]
    Image {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: image::ImageError,
    },
    /// A picture on disk is not what the loader expects.
    #[error("{path} is not a 16-bit grayscale depth picture (found {found})")]
    NotDepthPng16 {
        /// The file.
        path: PathBuf,
        /// What the file holds instead.
        found: String,
    },
    /// An image with no pixels cannot be written.
    #[error("image has no pixels ({width}x{height})")]
    EmptyImage {
        /// Width in pixels.
        width: u32,
        /// Height in pixels.
        height: u32,
    },
    /// A camera's intrinsics or pose cannot form an image.
    #[error("invalid camera: {0}")]
    InvalidCamera(String),
    /// A depth image does not fit the camera it is used with, or its buffers
    /// do not hold `width * height` entries.
    #[error(
        "depth image {image_width}x{image_height} does not match camera {camera_width}x{camera_height} (or its buffers have the wrong length)"
    )]
    ImageMismatch {
        /// Image width in pixels.
        image_width: u32,
        /// Image height in pixels.
        image_height: u32,
        /// Camera width in pixels.
        camera_width: u32,
        /// Camera height in pixels.
        camera_height: u32,
    },
    /// A view index outside `0..VIEW_COUNT`.
    #[error("view index {0} out of range (there are 5 frontal views)")]
    ViewOutOfRange(usize),
    /// A TSDF configuration or grid that cannot be built.
    #[error("invalid TSDF: {0}")]
    InvalidTsdf(String),
}

/// The result type of this crate.
pub type Result<T> = std::result::Result<T, Error>;
