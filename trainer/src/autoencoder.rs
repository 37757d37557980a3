//! The depth autoencoder E_D / D_D: the encoder is exactly the layout the
//! workers' pure-Rust forward pass reads ([`EncoderDescription`]: strided
//! convs, ReLU, FC, sigmoid; tensor names `convs.{i}.*` and `linear.*`),
//! the decoder mirrors it with transposed convs. L2 reconstruction of the
//! normalised depth ("nearness" in [0, 1]).

use std::collections::BTreeMap;

use actaim_encoder::{
    Activation, DepthEncoder, EncoderDescription, OutputActivation, RawTensor, Weights,
};
use tch::nn::{self, Module};
use tch::{Kind, Tensor};

use crate::error::{Error, Result};

/// The encoder half, under the var-store path `encoder`.
#[derive(Debug)]
pub struct Encoder {
    description: EncoderDescription,
    convs: Vec<nn::Conv2D>,
    activations: Vec<Activation>,
    linear: nn::Linear,
}

/// The VarStore path of the encoder's tensors.
pub const ENCODER_PATH: &str = "encoder";

impl Encoder {
    /// Builds the layers of `description` under `p`.
    pub fn new(p: &nn::Path, description: &EncoderDescription) -> Self {
        let convs_path = p / "convs";
        let convs = description
            .convs
            .iter()
            .enumerate()
            .map(|(i, c)| {
                nn::conv2d(
                    &convs_path / i,
                    c.in_channels as i64,
                    c.out_channels as i64,
                    c.kernel as i64,
                    nn::ConvConfig {
                        stride: c.stride as i64,
                        padding: c.padding as i64,
                        ..Default::default()
                    },
                )
            })
            .collect();
        let linear = nn::linear(
            p / "linear",
            description.linear.in_features as i64,
            description.linear.out_features as i64,
            Default::default(),
        );
        Self {
            description: description.clone(),
            activations: description.convs.iter().map(|c| c.activation).collect(),
            convs,
            linear,
        }
    }

    /// The description it follows.
    pub fn description(&self) -> &EncoderDescription {
        &self.description
    }

    /// `[B, 1, H, W]` normalised depth -> `[B, code_dim]` codes.
    pub fn forward(&self, x: &Tensor) -> Tensor {
        self.activate(&self.logits(x))
    }

    /// The code before its output activation.
    pub fn logits(&self, x: &Tensor) -> Tensor {
        let mut h = x.shallow_clone();
        for (conv, act) in self.convs.iter().zip(&self.activations) {
            h = conv.forward(&h);
            h = match act {
                Activation::Relu => h.relu(),
                Activation::None => h,
            };
        }
        self.linear.forward(&h.flatten(1, -1))
    }

    /// The output activation, on logits.
    fn activate(&self, z: &Tensor) -> Tensor {
        match self.description.output_activation {
            OutputActivation::Sigmoid => z.sigmoid(),
        }
    }

    /// The weights as the workers read them, checked against the
    /// description.
    ///
    /// # Errors
    /// [`Error::Encoder`] if a tensor does not match the description.
    pub fn weights(&self) -> Result<Weights> {
        let mut tensors = BTreeMap::new();
        let raw = |t: &Tensor| -> Result<RawTensor> {
            let t = t
                .detach()
                .to_device(tch::Device::Cpu)
                .to_kind(Kind::Float)
                .contiguous();
            let shape: Vec<usize> = t.size().iter().map(|&s| s as usize).collect();
            let values = Vec::<f32>::try_from(t.flatten(0, -1))?;
            Ok(RawTensor { shape, values })
        };
        for (i, c) in self.convs.iter().enumerate() {
            tensors.insert(actaim_encoder::weights::conv_weight_name(i), raw(&c.ws)?);
            let bias =
                c.bs.as_ref()
                    .ok_or_else(|| Error::Config(format!("conv {i} has no bias")))?;
            tensors.insert(actaim_encoder::weights::conv_bias_name(i), raw(bias)?);
        }
        tensors.insert(
            actaim_encoder::weights::LINEAR_WEIGHT.to_string(),
            raw(&self.linear.ws)?,
        );
        let bias = self
            .linear
            .bs
            .as_ref()
            .ok_or_else(|| Error::Config("the linear layer has no bias".into()))?;
        tensors.insert(actaim_encoder::weights::LINEAR_BIAS.to_string(), raw(bias)?);
        Ok(Weights::new(&self.description, tensors)?)
    }

    /// The encoder bundle (safetensors with the description in its
    /// metadata) that the coordinator hands to workers.
    ///
    /// # Errors
    /// As [`Encoder::weights`].
    pub fn to_bundle(&self, note: &str) -> Result<Vec<u8>> {
        let mut description = self.description.clone();
        description.version_note = Some(note.to_string());
        let encoder = DepthEncoder::from_weights(description, self.weights()?)?;
        Ok(encoder.to_bytes()?)
    }
}

/// The decoder half: FC back to the last feature map, then transposed
/// convs mirroring the encoder's, sigmoid to [0, 1].
#[derive(Debug)]
pub struct Decoder {
    linear: nn::Linear,
    deconvs: Vec<nn::ConvTranspose2D>,
    first_shape: (i64, i64, i64),
}

impl Decoder {
    /// Mirrors `description` under `p`.
    ///
    /// # Errors
    /// [`Error::Encoder`] if the description's feature shapes are invalid.
    pub fn new(p: &nn::Path, description: &EncoderDescription) -> Result<Self> {
        let last = description.last_feature_shape()?;
        let linear = nn::linear(
            p / "linear",
            description.code_dim as i64,
            last.len() as i64,
            Default::default(),
        );
        let deconvs_path = p / "deconvs";
        let deconvs = description
            .convs
            .iter()
            .rev()
            .enumerate()
            .map(|(i, c)| {
                nn::conv_transpose2d(
                    &deconvs_path / i,
                    c.out_channels as i64,
                    c.in_channels as i64,
                    c.kernel as i64,
                    nn::ConvTransposeConfig {
                        stride: c.stride as i64,
                        padding: c.padding as i64,
                        ..Default::default()
                    },
                )
            })
            .collect();
        Ok(Self {
            linear,
            deconvs,
            first_shape: (last.channels as i64, last.height as i64, last.width as i64),
        })
    }

    /// `[B, code_dim]` -> `[B, 1, H, W]` in [0, 1].
    pub fn forward(&self, z: &Tensor) -> Tensor {
        let (c, h, w) = self.first_shape;
        let mut x = self.linear.forward(z).relu().view([-1, c, h, w]);
        let n = self.deconvs.len();
        for (i, d) in self.deconvs.iter().enumerate() {
            x = d.forward(&x);
            x = if i + 1 < n { x.relu() } else { x.sigmoid() };
        }
        x
    }
}

/// Encoder and decoder.
#[derive(Debug)]
pub struct AutoEncoder {
    /// E_D.
    pub encoder: Encoder,
    /// D_D.
    pub decoder: Decoder,
}

/// The weight of the code's squared logits in the autoencoder's loss.
///
/// Without it, a short run can drive most logits far into the sigmoid's
/// flat tails: the code values sit at exactly 0 or 1 and stop responding to
/// the scene, so the label `||E(D1) - E(D0)||` misses most real changes
/// (seed 1 of the main job: the median code change of the bootstrap
/// interactions that changed the image was 2e-18, and the labels found 12 %
/// of the round-0 interactions that moved a DoF). The penalty keeps the
/// logits where the sigmoid has a slope.
pub const LOGIT_PENALTY: f64 = 1e-4;

impl AutoEncoder {
    /// Both halves under `p` (`encoder`, `decoder`).
    ///
    /// # Errors
    /// As [`Decoder::new`].
    pub fn new(p: &nn::Path, description: &EncoderDescription) -> Result<Self> {
        Ok(Self {
            encoder: Encoder::new(&(p / ENCODER_PATH), description),
            decoder: Decoder::new(&(p / "decoder"), description)?,
        })
    }

    /// The mean squared reconstruction error of `[B, 1, H, W]` images,
    /// plus [`LOGIT_PENALTY`] times the mean squared logit.
    pub fn loss(&self, x: &Tensor) -> Tensor {
        let z = self.encoder.logits(x);
        let recon = self.decoder.forward(&self.encoder.activate(&z));
        recon.mse_loss(x, tch::Reduction::Mean) + z.square().mean(None) * LOGIT_PENALTY
    }
}
