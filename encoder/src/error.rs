//! The error type of the encoder crate.

use std::path::PathBuf;

/// Everything that can go wrong while describing, loading or running the
/// encoder.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The layer description is malformed or its shapes do not chain.
    #[error("invalid encoder description: {0}")]
    InvalidDescription(String),
    /// The description is not valid JSON for [`crate::EncoderDescription`].
    #[error("encoder description is not valid JSON")]
    DescriptionJson(#[source] serde_json::Error),
    /// The safetensors blob holds a description in its metadata that differs
    /// from the one given next to it.
    #[error(
        "the description embedded in the safetensors metadata differs from the one given with it"
    )]
    DescriptionMismatch,
    /// A bundle (see [`crate::DepthEncoder::from_bytes`]) carries no
    /// description in its metadata.
    #[error("safetensors blob has no `{key}` metadata entry: not an encoder bundle")]
    MissingDescription {
        /// The metadata key looked for.
        key: &'static str,
    },
    /// The safetensors blob itself cannot be parsed or written.
    #[error("safetensors error: {0}")]
    Safetensors(String),
    /// A tensor the description needs is not in the weights.
    #[error("tensor `{name}` is missing from the weights (expected shape {expected:?})")]
    MissingTensor {
        /// The tensor name.
        name: String,
        /// Its expected shape.
        expected: Vec<usize>,
    },
    /// The weights hold a tensor the description does not use.
    #[error("unexpected tensor `{name}` in the weights (the encoder uses only {expected:?})")]
    UnexpectedTensor {
        /// The tensor name.
        name: String,
        /// The names the description uses.
        expected: Vec<String>,
    },
    /// A tensor has the wrong shape.
    #[error("tensor `{name}` has shape {got:?}, the description needs {expected:?}")]
    TensorShape {
        /// The tensor name.
        name: String,
        /// The shape the description implies.
        expected: Vec<usize>,
        /// The shape found.
        got: Vec<usize>,
    },
    /// A tensor is not stored as little-endian f32.
    #[error("tensor `{name}` has dtype {got}, only F32 is supported")]
    TensorDtype {
        /// The tensor name.
        name: String,
        /// The dtype found.
        got: String,
    },
    /// A tensor holds NaN or infinity.
    #[error("tensor `{name}` holds a non-finite value at flat index {index}")]
    NonFiniteWeight {
        /// The tensor name.
        name: String,
        /// The first offending flat index.
        index: usize,
    },
    /// The image is not the size the description expects.
    #[error(
        "depth image is {width}x{height}, the encoder expects {expected_width}x{expected_height} \
         (render at the encoder's input size; images are never resized)"
    )]
    ImageSize {
        /// Width of the image.
        width: u32,
        /// Height of the image.
        height: u32,
        /// Width the description expects.
        expected_width: u32,
        /// Height the description expects.
        expected_height: u32,
    },
    /// The image's buffers do not hold `width * height` entries.
    #[error("depth image {width}x{height} holds {len} depth values")]
    InconsistentImage {
        /// Width of the image.
        width: u32,
        /// Height of the image.
        height: u32,
        /// Length of the depth buffer.
        len: usize,
    },
    /// A normalised input buffer has the wrong length.
    #[error("normalised input holds {got} values, expected {expected}")]
    InputLength {
        /// Values expected (`batch * height * width`).
        expected: usize,
        /// Values given.
        got: usize,
    },
    /// The tensor library failed.
    #[error("candle error")]
    Candle(#[from] candle_core::Error),
    /// Reading or writing a file failed.
    #[error("i/o error on {path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
}

/// The result type of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl From<safetensors::SafeTensorError> for Error {
    fn from(e: safetensors::SafeTensorError) -> Self {
        Self::Safetensors(e.to_string())
    }
}
