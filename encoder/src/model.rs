//! [`DepthEncoder`]: the forward pass on candle's CPU backend, loading,
//! saving and the byte bundle.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use actaim_camera::DepthImage;
use candle_core::{Device, Tensor};

use crate::conv::Conv;
use crate::description::{EncoderDescription, FeatureShape, OutputActivation};
use crate::preprocess::preprocess_into;
use crate::weights::{
    DESCRIPTION_METADATA_KEY, LINEAR_BIAS, LINEAR_WEIGHT, Weights, conv_bias_name,
    conv_weight_name, embedded_description,
};
use crate::{Error, Result};

/// The file name [`DepthEncoder::save`] gives the description.
pub const DESCRIPTION_FILE: &str = "description.json";
/// The file name [`DepthEncoder::save`] gives the weights (a bundle: it also
/// embeds the description).
pub const WEIGHTS_FILE: &str = "encoder.safetensors";

/// The depth encoder E: depth image -> code in (0, 1)^code_dim.
///
/// Cheap to share between threads (`Send + Sync`); [`Self::encode`] takes
/// `&self`.
///
/// # Threads
/// The convolutions and the linear layer are candle matmuls (gemm), which
/// split large products into `RAYON_NUM_THREADS` (default: the physical
/// cores) tasks on the current rayon pool (the global one outside a pool). A worker that
/// runs one simulation per core should call `encode` from its own rayon pool
/// or set `RAYON_NUM_THREADS=1`, so encoders do not oversubscribe the cores.
#[derive(Debug)]
pub struct DepthEncoder {
    description: EncoderDescription,
    weights: Weights,
    convs: Vec<Conv>,
    /// The feature map shapes of one image, input first.
    shapes: Vec<FeatureShape>,
    /// `linear.weight` transposed once at load: `[in, out]`, contiguous.
    linear_weight_t: Tensor,
    /// `[1, out]`.
    linear_bias: Tensor,
}

impl DepthEncoder {
    /// An encoder from a description and checked weights.
    ///
    /// # Errors
    /// [`Error::InvalidDescription`] if the description does not validate;
    /// the weight errors of [`Weights::new`] if the weights do not match it.
    pub fn from_weights(description: EncoderDescription, weights: Weights) -> Result<Self> {
        description.validate()?;
        // Re-check: `weights` may have been built for another description.
        let weights = Weights::new(&description, weights.tensors().clone())?;
        let dev = Device::Cpu;
        // Present: Weights::new checked every name the description uses.
        let values = |name: &str| -> Result<&[f32]> {
            weights
                .get(name)
                .map(|t| t.values.as_slice())
                .ok_or_else(|| Error::MissingTensor {
                    name: name.to_owned(),
                    expected: Vec::new(),
                })
        };
        let convs = description
            .convs
            .iter()
            .enumerate()
            .map(|(i, c)| {
                Conv::new(
                    *c,
                    values(&conv_weight_name(i))?,
                    values(&conv_bias_name(i))?,
                )
            })
            .collect::<Result<Vec<_>>>()?;
        let (inn, out) = (
            description.linear.in_features,
            description.linear.out_features,
        );
        let linear_weight_t = Tensor::from_slice(values(LINEAR_WEIGHT)?, (out, inn), &dev)?
            .t()?
            .contiguous()?;
        let linear_bias = Tensor::from_slice(values(LINEAR_BIAS)?, (1, out), &dev)?;
        let shapes = description.feature_shapes()?;
        Ok(Self {
            description,
            weights,
            convs,
            shapes,
            linear_weight_t,
            linear_bias,
        })
    }

    /// An encoder from a description and a safetensors blob (as the trainer
    /// writes it). If the blob also embeds a description, it must equal
    /// `description` (except for `version_note`).
    ///
    /// # Errors
    /// [`Error::DescriptionMismatch`], else as [`Weights::from_safetensors`]
    /// and [`Self::from_weights`].
    pub fn new(description: EncoderDescription, safetensors: &[u8]) -> Result<Self> {
        description.validate()?;
        if let Some(json) = embedded_description(safetensors)? {
            // The note is for people; everything else must agree.
            let mut embedded = EncoderDescription::from_json(&json)?;
            embedded.version_note.clone_from(&description.version_note);
            if embedded != description {
                return Err(Error::DescriptionMismatch);
            }
        }
        let weights = Weights::from_safetensors(&description, safetensors)?;
        Self::from_weights(description, weights)
    }

    /// An encoder from the description's JSON text and a safetensors blob.
    ///
    /// # Errors
    /// [`Error::DescriptionJson`], else as [`Self::new`].
    pub fn load(description_json: &str, safetensors: &[u8]) -> Result<Self> {
        Self::new(
            EncoderDescription::from_json(description_json)?,
            safetensors,
        )
    }

    /// An encoder from a description file and a safetensors file.
    ///
    /// # Errors
    /// [`Error::Io`] naming the file that cannot be read, else as
    /// [`Self::load`].
    pub fn load_files(description_path: &Path, safetensors_path: &Path) -> Result<Self> {
        let json = read(description_path)?;
        let json = String::from_utf8(json).map_err(|e| Error::Io {
            path: description_path.to_owned(),
            source: std::io::Error::new(std::io::ErrorKind::InvalidData, e),
        })?;
        Self::load(&json, &read(safetensors_path)?)
    }

    /// An encoder from a directory written by [`Self::save`].
    ///
    /// # Errors
    /// As [`Self::load_files`].
    pub fn load_dir(dir: &Path) -> Result<Self> {
        Self::load_files(&dir.join(DESCRIPTION_FILE), &dir.join(WEIGHTS_FILE))
    }

    /// An encoder with fixed random weights (see [`Weights::random`]): the
    /// same `(description, seed)` gives the same encoder everywhere.
    ///
    /// # Errors
    /// [`Error::InvalidDescription`] if the description does not validate.
    pub fn random(description: EncoderDescription, seed: u64) -> Result<Self> {
        description.validate()?;
        let weights = Weights::random(&description, seed);
        Self::from_weights(description, weights)
    }

    /// The bundle: a safetensors blob holding the weights, with the
    /// description's JSON under [`DESCRIPTION_METADATA_KEY`] in its header's
    /// `__metadata__`. Any safetensors reader (Python, tch) reads its tensors.
    ///
    /// # Errors
    /// [`Error::Safetensors`] (cannot happen for a loaded encoder).
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        let metadata = HashMap::from([(
            DESCRIPTION_METADATA_KEY.to_owned(),
            self.description.to_json()?,
        )]);
        self.weights.to_safetensors(Some(metadata))
    }

    /// An encoder from a bundle written by [`Self::to_bytes`].
    ///
    /// # Errors
    /// [`Error::MissingDescription`] if the blob has no description in its
    /// metadata, else as [`Self::new`].
    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        let json = embedded_description(bytes)?.ok_or(Error::MissingDescription {
            key: DESCRIPTION_METADATA_KEY,
        })?;
        Self::new(EncoderDescription::from_json(&json)?, bytes)
    }

    /// Writes `dir/description.json` and `dir/encoder.safetensors` (the
    /// bundle, so either the pair or the second file alone loads), creating
    /// `dir` if needed; returns their paths.
    ///
    /// # Errors
    /// [`Error::Io`] naming the path that cannot be written.
    pub fn save(&self, dir: &Path) -> Result<(PathBuf, PathBuf)> {
        std::fs::create_dir_all(dir).map_err(|source| Error::Io {
            path: dir.to_owned(),
            source,
        })?;
        let description_path = dir.join(DESCRIPTION_FILE);
        let weights_path = dir.join(WEIGHTS_FILE);
        write(&description_path, self.description.to_json()?.as_bytes())?;
        write(&weights_path, &self.to_bytes()?)?;
        Ok((description_path, weights_path))
    }

    /// The same encoder with `unit` as its description's change unit.
    ///
    /// # Errors
    /// [`Error::InvalidDescription`] for a unit that is not > 0.
    pub fn with_change_unit(mut self, unit: Option<f32>) -> Result<Self> {
        self.description.change_unit = unit;
        self.description.validate()?;
        Ok(self)
    }

    /// The description.
    #[must_use]
    pub fn description(&self) -> &EncoderDescription {
        &self.description
    }

    /// The weights.
    #[must_use]
    pub fn weights(&self) -> &Weights {
        &self.weights
    }

    /// The code's dimension.
    #[must_use]
    pub fn code_dim(&self) -> usize {
        self.description.code_dim
    }

    /// The code of one depth image: `code_dim` values in (0, 1).
    ///
    /// # Errors
    /// [`Error::ImageSize`] / [`Error::InconsistentImage`] for an image the
    /// description does not take; [`Error::Candle`] if the tensor library
    /// fails.
    pub fn encode(&self, image: &DepthImage) -> Result<Vec<f32>> {
        let mut codes = self.encode_batch(&[image])?;
        Ok(codes.pop().unwrap_or_default())
    }

    /// The codes of several images, in one forward pass.
    ///
    /// # Errors
    /// As [`Self::encode`], for the first image that does not fit.
    pub fn encode_batch(&self, images: &[&DepthImage]) -> Result<Vec<Vec<f32>>> {
        let input = &self.description.input;
        let mut pixels =
            Vec::with_capacity(images.len() * input.width as usize * input.height as usize);
        for image in images {
            preprocess_into(image, input, &mut pixels)?;
        }
        self.encode_normalized(&pixels, images.len())
    }

    /// The codes of `batch` already normalised images (`batch * height *
    /// width` values, image after image, row-major): the forward pass alone,
    /// for checking it against another implementation.
    ///
    /// # Errors
    /// [`Error::InputLength`] if `pixels` is not that long;
    /// [`Error::Candle`] if the tensor library fails.
    pub fn encode_normalized(&self, pixels: &[f32], batch: usize) -> Result<Vec<Vec<f32>>> {
        let (h, w) = (
            self.description.input.height as usize,
            self.description.input.width as usize,
        );
        if pixels.len() != batch * h * w {
            return Err(Error::InputLength {
                expected: batch * h * w,
                got: pixels.len(),
            });
        }
        if batch == 0 {
            return Ok(Vec::new());
        }
        // Convs image by image (each an im2col + gemm, see crate::conv); the
        // (C, H, W) maps laid end to end are the [N, C*H*W] flatten that
        // torch.flatten(x, 1) gives of the NCHW batch.
        let features = self.shapes[self.shapes.len() - 1].len();
        let mut flat = Vec::with_capacity(batch * features);
        for image in pixels.chunks_exact(h * w) {
            let mut x = image.to_vec();
            for (conv, io) in self.convs.iter().zip(self.shapes.windows(2)) {
                x = conv.forward(&x, io[0], io[1])?;
            }
            flat.extend_from_slice(&x);
        }
        let x = Tensor::from_vec(flat, (batch, features), &Device::Cpu)?;
        let z = x
            .matmul(&self.linear_weight_t)?
            .broadcast_add(&self.linear_bias)?;
        let mut codes = z.to_vec2::<f32>()?;
        match self.description.output_activation {
            // In plain Rust, in f32, as torch.sigmoid computes it.
            OutputActivation::Sigmoid => {
                for v in codes.iter_mut().flatten() {
                    *v = 1.0 / (1.0 + (-*v).exp());
                }
            }
        }
        Ok(codes)
    }
}

/// The L2 distance between two codes, `||a - b||_2` (computed in f64): the
/// quantity the label thresholds with lambda.
///
/// # Panics
/// If the codes have different lengths (codes of two different encoders).
#[must_use]
pub fn embedding_change(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len(), "codes of different dimensions");
    a.iter()
        .zip(b)
        .map(|(x, y)| {
            let d = f64::from(*x) - f64::from(*y);
            d * d
        })
        .sum::<f64>()
        .sqrt() as f32
}

fn read(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_owned(),
        source,
    })
}

fn write(path: &Path, bytes: &[u8]) -> Result<()> {
    std::fs::write(path, bytes).map_err(|source| Error::Io {
        path: path.to_owned(),
        source,
    })
}
