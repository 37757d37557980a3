//! The depth encoder's forward pass in pure Rust (candle) from safetensors
//! weights, for labeling.
//!
//! Workers label an interaction y = 1 when `||E(D1) - E(D0)||_2 >=
//! lambda / DoF x unit`, the unit measured on the encoder (see
//! [`threshold`]), E the encoder half of a depth autoencoder that the
//! trainer trains in tch.
//! Workers do not link libtorch: they load the weights the trainer publishes
//! (safetensors) with a JSON [`EncoderDescription`] and run E here, on
//! candle's CPU backend.
//!
//! # Layout
//! - [`description`]: [`EncoderDescription`], the serde JSON of the layers
//!   (NCHW, PyTorch `Conv2d`/`Linear` semantics, flatten order, sigmoid),
//!   its [`validate`](EncoderDescription::validate) shape chain and the
//!   [`default_for`](EncoderDescription::default_for) preset.
//! - [`preprocess`](mod@preprocess): depth in metres to network input, the
//!   rule the trainer must use too.
//! - [`weights`]: tensor names and shapes, safetensors I/O, seeded
//!   PyTorch-like random weights.
//! - [`model`]: [`DepthEncoder`] (load, encode, save, the one-file byte
//!   bundle) and [`embedding_change`].
//! - [`threshold`]: the label threshold and the change unit it is
//!   measured in.
//! - [`Error`], in [`error`].
//!
//! # Example
//! ```
//! use actaim_camera::DepthImage;
//! use actaim_encoder::{DepthEncoder, EncoderDescription, embedding_change};
//!
//! let description = EncoderDescription::default_for(128, 128)?;
//! let encoder = DepthEncoder::random(description, 7)?;
//! let before = DepthImage::empty(128, 128);
//! let code = encoder.encode(&before)?;
//! assert_eq!(code.len(), 128);
//! assert_eq!(embedding_change(&code, &encoder.encode(&before)?), 0.0);
//! # Ok::<(), actaim_encoder::Error>(())
//! ```
#![warn(missing_docs)]

mod conv;
pub mod description;
pub mod error;
pub mod model;
pub mod preprocess;
pub mod threshold;
pub mod weights;

pub use description::{
    Activation, ConvSpec, EncoderDescription, FeatureShape, InputSpec, LinearSpec, Normalization,
    OutputActivation,
};
pub use error::{Error, Result};
pub use model::{DESCRIPTION_FILE, DepthEncoder, WEIGHTS_FILE, embedding_change};
pub use preprocess::{normalize_depth, preprocess};
pub use threshold::label_threshold;
pub use weights::{RawTensor, Weights};
