//! The weights: tensor names, shapes, safetensors reading and writing, and
//! seeded random initialisation.
//!
//! # Tensor names and shapes
//! All tensors are little-endian `F32`, C-contiguous (safetensors' only
//! order), with exactly the shapes PyTorch's modules hold:
//!
//! | name | shape |
//! |---|---|
//! | `convs.{i}.weight` | `[out_channels, in_channels, kernel, kernel]` (`Conv2d.weight`) |
//! | `convs.{i}.bias` | `[out_channels]` |
//! | `linear.weight` | `[out_features, in_features]` (`Linear.weight`) |
//! | `linear.bias` | `[out_features]` |
//!
//! `i` counts the description's convs from 0. The trainer exports exactly
//! these names (a tch `VarStore` path `convs` / `linear` with sub-paths
//! `0`, `1`, ... gives them); any other tensor, missing tensor, other dtype
//! or other shape is an error naming the tensor.
//!
//! # The bundle
//! [`DESCRIPTION_METADATA_KEY`] in the safetensors header's `__metadata__`
//! string map may hold the description's JSON: such a file is a complete
//! encoder in one blob (what the coordinator streams to workers by version).

use std::collections::{BTreeMap, HashMap};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use safetensors::{Dtype, SafeTensors, tensor::TensorView};

use crate::description::EncoderDescription;
use crate::{Error, Result};

/// The name of the linear layer's weight, `[out_features, in_features]`.
pub const LINEAR_WEIGHT: &str = "linear.weight";
/// The name of the linear layer's bias, `[out_features]`.
pub const LINEAR_BIAS: &str = "linear.bias";
/// The `__metadata__` key that holds the description's JSON in a bundle.
pub const DESCRIPTION_METADATA_KEY: &str = "actaim.encoder.description";

/// The name of conv `i`'s weight, `[out, in, kernel, kernel]`.
#[must_use]
pub fn conv_weight_name(i: usize) -> String {
    format!("convs.{i}.weight")
}

/// The name of conv `i`'s bias, `[out]`.
#[must_use]
pub fn conv_bias_name(i: usize) -> String {
    format!("convs.{i}.bias")
}

/// One tensor's values, row-major, with its shape.
#[derive(Clone, Debug, PartialEq)]
pub struct RawTensor {
    /// The shape.
    pub shape: Vec<usize>,
    /// `shape.iter().product()` values, C order.
    pub values: Vec<f32>,
}

/// Every tensor of an encoder by name, checked against a description.
#[derive(Clone, Debug, PartialEq)]
pub struct Weights {
    tensors: BTreeMap<String, RawTensor>,
}

impl Weights {
    /// Checks `tensors` against `description` (names, shapes, finiteness).
    ///
    /// # Errors
    /// [`Error::MissingTensor`], [`Error::UnexpectedTensor`],
    /// [`Error::TensorShape`] or [`Error::NonFiniteWeight`], naming the
    /// tensor.
    pub fn new(
        description: &EncoderDescription,
        mut tensors: BTreeMap<String, RawTensor>,
    ) -> Result<Self> {
        let specs = description.tensor_specs();
        let mut checked = BTreeMap::new();
        for (name, expected) in &specs {
            let Some(t) = tensors.remove(name) else {
                return Err(Error::MissingTensor {
                    name: name.clone(),
                    expected: expected.clone(),
                });
            };
            if &t.shape != expected || t.values.len() != expected.iter().product::<usize>() {
                return Err(Error::TensorShape {
                    name: name.clone(),
                    expected: expected.clone(),
                    got: t.shape,
                });
            }
            if let Some(index) = t.values.iter().position(|v| !v.is_finite()) {
                return Err(Error::NonFiniteWeight {
                    name: name.clone(),
                    index,
                });
            }
            checked.insert(name.clone(), t);
        }
        if let Some(name) = tensors.into_keys().next() {
            return Err(Error::UnexpectedTensor {
                name,
                expected: specs.into_iter().map(|(n, _)| n).collect(),
            });
        }
        Ok(Self { tensors: checked })
    }

    /// Reads the tensors of a safetensors blob and checks them.
    ///
    /// # Errors
    /// [`Error::Safetensors`] for a malformed blob, [`Error::TensorDtype`]
    /// for a tensor that is not F32, else as [`Self::new`].
    pub fn from_safetensors(description: &EncoderDescription, bytes: &[u8]) -> Result<Self> {
        let st = SafeTensors::deserialize(bytes)?;
        let mut tensors = BTreeMap::new();
        for (name, view) in st.tensors() {
            if view.dtype() != Dtype::F32 {
                return Err(Error::TensorDtype {
                    name,
                    got: format!("{:?}", view.dtype()),
                });
            }
            // Little-endian by the safetensors spec; chunks_exact cannot
            // leave a remainder because the view's length was checked
            // against its shape when the header was parsed.
            let values = view
                .data()
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect();
            tensors.insert(
                name,
                RawTensor {
                    shape: view.shape().to_vec(),
                    values,
                },
            );
        }
        Self::new(description, tensors)
    }

    /// Weights drawn as PyTorch initialises `Conv2d` and `Linear`
    /// (`kaiming_uniform_(a = sqrt(5))`): every weight and bias uniform in
    /// `[-1/sqrt(fan_in), 1/sqrt(fan_in))`, `fan_in = in_channels * kernel^2`
    /// or `in_features`. Drawn from ChaCha8 seeded by `seed`, tensor by tensor
    /// in [`EncoderDescription::tensor_specs`] order, so a seed gives the same
    /// weights on every machine.
    #[must_use]
    pub fn random(description: &EncoderDescription, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut fan_ins: Vec<usize> = description
            .convs
            .iter()
            .flat_map(|c| [c.in_channels * c.kernel * c.kernel; 2])
            .collect();
        fan_ins.extend([description.linear.in_features; 2]);
        let tensors = description
            .tensor_specs()
            .into_iter()
            .zip(fan_ins)
            .map(|((name, shape), fan_in)| {
                let bound = 1.0 / (fan_in.max(1) as f32).sqrt();
                let n = shape.iter().product();
                let values = (0..n).map(|_| rng.random_range(-bound..bound)).collect();
                (name, RawTensor { shape, values })
            })
            .collect();
        Self { tensors }
    }

    /// The tensor called `name`, if the description uses it.
    #[must_use]
    pub fn get(&self, name: &str) -> Option<&RawTensor> {
        self.tensors.get(name)
    }

    /// The tensors by name.
    #[must_use]
    pub fn tensors(&self) -> &BTreeMap<String, RawTensor> {
        &self.tensors
    }

    /// The tensors as a safetensors blob, with `metadata` in its header.
    ///
    /// # Errors
    /// [`Error::Safetensors`] (cannot happen for checked weights).
    pub fn to_safetensors(&self, metadata: Option<HashMap<String, String>>) -> Result<Vec<u8>> {
        let bytes: Vec<(&String, &RawTensor, Vec<u8>)> = self
            .tensors
            .iter()
            .map(|(name, t)| {
                let b = t.values.iter().flat_map(|v| v.to_le_bytes()).collect();
                (name, t, b)
            })
            .collect();
        let views = bytes
            .iter()
            .map(|(name, t, b)| {
                Ok((
                    (*name).clone(),
                    TensorView::new(Dtype::F32, t.shape.clone(), b)?,
                ))
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(safetensors::serialize(views, metadata)?)
    }
}

/// The description JSON in a safetensors blob's metadata, if any.
///
/// # Errors
/// [`Error::Safetensors`] for a malformed header.
pub fn embedded_description(bytes: &[u8]) -> Result<Option<String>> {
    let (_, metadata) = SafeTensors::read_metadata(bytes)?;
    Ok(metadata
        .metadata()
        .as_ref()
        .and_then(|m| m.get(DESCRIPTION_METADATA_KEY).cloned()))
}
