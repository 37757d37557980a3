//! The JSON description of the encoder's layers, shared by the trainer
//! (tch) and the workers (this crate): every detail the forward pass depends
//! on is written here, so that both sides compute the same code.
//!
//! The network it describes, for an input of `N` images:
//!
//! ```text
//! x: [N, 1, H, W] f32, NCHW, values from crate::preprocess
//! for each conv i:   x = conv2d(x, convs.{i}.weight [out, in, k, k], stride, zero padding on all
//!                               four sides, dilation 1, groups 1) + convs.{i}.bias [out]
//!                    x = relu(x) if activation == "relu"
//! x = flatten(x, 1)  -> [N, C*H'*W'], channel-major (C, then row, then column), as torch.flatten
//! z = x @ linear.weight^T + linear.bias      (linear.weight [out, in], as torch.nn.Linear)
//! code = sigmoid(z)                          [N, code_dim], each value in (0, 1)
//! ```
//!
//! Output sizes follow PyTorch's `Conv2d`: `out = floor((in + 2*padding -
//! kernel) / stride) + 1`.

use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// The value of [`EncoderDescription::format`] this crate reads and writes.
///
/// A different value is refused, so that a later, incompatible layout can
/// never be run with this crate's semantics by mistake.
pub const FORMAT: &str = "actaim-depth-encoder/1";

/// The largest input side accepted, a guard against absurd descriptions.
pub const MAX_INPUT_SIDE_PX: u32 = 4096;

/// The far clip of the default normalisation in metres.
///
/// The paper's cameras sit 1.7 m from the object's centre (see
/// `shared/notes/reference-numbers.md`), so every object surface lies well
/// inside 4 m; farther hits (floor, far walls) fade into the background.
pub const DEFAULT_FAR_M: f32 = 4.0;

/// The dimension of the code in the public code (and the paper): 128.
pub const DEFAULT_CODE_DIM: usize = 128;

/// The channels of the default preset's convolutions, input first.
pub const DEFAULT_CHANNELS: [usize; 5] = [1, 16, 32, 64, 128];

/// The layers of the depth encoder, serialised as JSON next to (or inside)
/// the safetensors weights.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EncoderDescription {
    /// Always [`FORMAT`]; defaults to it when absent.
    #[serde(default = "default_format")]
    pub format: String,
    /// A free note for people (which run, which epoch); ignored by the
    /// forward pass.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub version_note: Option<String>,
    /// The input image and its normalisation.
    pub input: InputSpec,
    /// The convolutions, in order; the first takes 1 channel (depth).
    pub convs: Vec<ConvSpec>,
    /// The fully connected layer on the flattened last feature map.
    pub linear: LinearSpec,
    /// The activation on the code.
    pub output_activation: OutputActivation,
    /// The code's dimension; equals `linear.out_features`.
    pub code_dim: usize,
    /// Not part of the forward pass: the unit the label threshold is
    /// measured in, the typical `||E(D1) - E(D0)||` of this encoder (see
    /// [`crate::threshold`]); `None` for an encoder never calibrated, whose
    /// threshold is in raw code distance.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub change_unit: Option<f32>,
}

fn default_format() -> String {
    FORMAT.to_owned()
}

/// The encoder's input.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputSpec {
    /// Image width in pixels (columns, the last NCHW axis).
    pub width: u32,
    /// Image height in pixels (rows, the third NCHW axis).
    pub height: u32,
    /// How depth in metres becomes the network's input values.
    pub normalization: Normalization,
}

/// How a depth image becomes the network's input (see
/// [`mod@crate::preprocess`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Normalization {
    /// "Nearness": `clamp(1 - depth_m / far_m, 0, 1)` where something was
    /// hit (`depth_m > 0` and finite), `0` where nothing was.
    Nearness {
        /// The depth in metres that maps to 0, like the background.
        far_m: f32,
    },
}

/// One 2D convolution (square kernel, same stride and zero padding on both
/// axes), PyTorch `Conv2d(in, out, kernel, stride, padding, bias=True)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConvSpec {
    /// Input channels.
    pub in_channels: usize,
    /// Output channels.
    pub out_channels: usize,
    /// Kernel side.
    pub kernel: usize,
    /// Stride on both axes.
    pub stride: usize,
    /// Zero padding added on every side.
    pub padding: usize,
    /// The activation after the bias.
    pub activation: Activation,
}

/// The activation after a convolution.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Activation {
    /// `max(x, 0)`.
    Relu,
    /// The identity.
    None,
}

/// The fully connected layer, PyTorch `Linear(in_features, out_features)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinearSpec {
    /// Inputs: `C * H * W` of the last feature map.
    pub in_features: usize,
    /// Outputs: the code's dimension.
    pub out_features: usize,
}

/// The activation on the code.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OutputActivation {
    /// `1 / (1 + exp(-x))`, so every code value lies in (0, 1).
    Sigmoid,
}

/// The shape of one feature map of a single image: channels, rows, columns.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FeatureShape {
    /// Channels.
    pub channels: usize,
    /// Rows.
    pub height: usize,
    /// Columns.
    pub width: usize,
}

impl FeatureShape {
    /// `channels * height * width`, the length once flattened.
    #[must_use]
    pub fn len(&self) -> usize {
        self.channels * self.height * self.width
    }

    /// Whether the map holds no value.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A PyTorch-style output size, `None` when the kernel does not fit.
fn conv_out(side: usize, kernel: usize, stride: usize, padding: usize) -> Option<usize> {
    let padded = side + 2 * padding;
    (stride > 0 && padded >= kernel).then(|| (padded - kernel) / stride + 1)
}

impl EncoderDescription {
    /// The preset: 4 convs (kernel 4, stride 2, padding 1, ReLU after each),
    /// channels 1 -> 16 -> 32 -> 64 -> 128, each halving the side, then a
    /// linear layer to a 128-d code and a sigmoid.
    ///
    /// For 128x128 images: 128 -> 64 -> 32 -> 16 -> 8, so 128*8*8 = 8192
    /// inputs to the linear layer, 1.22 M parameters (the public code's
    /// encoder, 4 stride-3 convs on 320x320 to 4x4x256, has ~1.5 M). Kernel 4
    /// with stride 2 and padding 1 halves even sides exactly and covers every
    /// pixel (no stride-3 gaps). It takes ~1.2 ms per image on one core (see the
    /// crate README), inside the worker's ~3 ms budget.
    ///
    /// # Errors
    /// [`Error::InvalidDescription`] if the image is too small for 4 halvings
    /// or too large.
    pub fn default_for(width: u32, height: u32) -> Result<Self> {
        let convs: Vec<ConvSpec> = DEFAULT_CHANNELS
            .windows(2)
            .map(|w| ConvSpec {
                in_channels: w[0],
                out_channels: w[1],
                kernel: 4,
                stride: 2,
                padding: 1,
                activation: Activation::Relu,
            })
            .collect();
        let mut description = Self {
            format: default_format(),
            version_note: None,
            input: InputSpec {
                width,
                height,
                normalization: Normalization::Nearness {
                    far_m: DEFAULT_FAR_M,
                },
            },
            convs,
            linear: LinearSpec {
                in_features: 0,
                out_features: DEFAULT_CODE_DIM,
            },
            output_activation: OutputActivation::Sigmoid,
            code_dim: DEFAULT_CODE_DIM,
            change_unit: None,
        };
        description.linear.in_features = description.last_feature_shape()?.len();
        description.validate()?;
        Ok(description)
    }

    /// Parses and validates a JSON description.
    ///
    /// # Errors
    /// [`Error::DescriptionJson`] for bad JSON, else as [`Self::validate`].
    pub fn from_json(json: &str) -> Result<Self> {
        let description: Self = serde_json::from_str(json).map_err(Error::DescriptionJson)?;
        description.validate()?;
        Ok(description)
    }

    /// The description as pretty JSON.
    ///
    /// # Errors
    /// [`Error::DescriptionJson`] (cannot happen for these plain types).
    pub fn to_json(&self) -> Result<String> {
        serde_json::to_string_pretty(self).map_err(Error::DescriptionJson)
    }

    /// The feature map shapes of one image: the input first, then one per
    /// conv.
    ///
    /// # Errors
    /// [`Error::InvalidDescription`] naming the first conv whose channels do
    /// not chain or whose kernel does not fit.
    pub fn feature_shapes(&self) -> Result<Vec<FeatureShape>> {
        let bad = |msg: String| Err(Error::InvalidDescription(msg));
        let (w, h) = (self.input.width, self.input.height);
        if w == 0 || h == 0 || w > MAX_INPUT_SIDE_PX || h > MAX_INPUT_SIDE_PX {
            return bad(format!(
                "input is {w}x{h}, each side must be in 1..={MAX_INPUT_SIDE_PX}"
            ));
        }
        let mut shapes = vec![FeatureShape {
            channels: 1,
            height: h as usize,
            width: w as usize,
        }];
        for (i, conv) in self.convs.iter().enumerate() {
            let prev = shapes[shapes.len() - 1];
            if conv.in_channels != prev.channels {
                return bad(format!(
                    "convs[{i}] takes {} channels but receives {} ({})",
                    conv.in_channels,
                    prev.channels,
                    if i == 0 {
                        "the input is one depth channel"
                    } else {
                        "the previous conv's out_channels"
                    }
                ));
            }
            if conv.out_channels == 0 || conv.kernel == 0 || conv.stride == 0 {
                return bad(format!(
                    "convs[{i}] needs out_channels, kernel and stride >= 1 \
                     (got {}, {}, {})",
                    conv.out_channels, conv.kernel, conv.stride
                ));
            }
            let (Some(oh), Some(ow)) = (
                conv_out(prev.height, conv.kernel, conv.stride, conv.padding),
                conv_out(prev.width, conv.kernel, conv.stride, conv.padding),
            ) else {
                return bad(format!(
                    "convs[{i}]: kernel {} does not fit a {}x{} map with padding {}",
                    conv.kernel, prev.width, prev.height, conv.padding
                ));
            };
            shapes.push(FeatureShape {
                channels: conv.out_channels,
                height: oh,
                width: ow,
            });
        }
        Ok(shapes)
    }

    /// The shape of the last feature map (the input's if there is no conv).
    ///
    /// # Errors
    /// As [`Self::feature_shapes`].
    pub fn last_feature_shape(&self) -> Result<FeatureShape> {
        let shapes = self.feature_shapes()?;
        Ok(shapes[shapes.len() - 1])
    }

    /// Checks everything the forward pass relies on.
    ///
    /// # Errors
    /// [`Error::InvalidDescription`] with what is wrong: an unknown format,
    /// a bad normalisation, conv channels that do not chain or kernels that
    /// do not fit, `linear.in_features != C*H*W` of the last conv, or
    /// `code_dim != linear.out_features`.
    pub fn validate(&self) -> Result<()> {
        let bad = |msg: String| Err(Error::InvalidDescription(msg));
        if self.format != FORMAT {
            return bad(format!(
                "format is {:?}, this crate reads {FORMAT:?}",
                self.format
            ));
        }
        match self.input.normalization {
            Normalization::Nearness { far_m } => {
                if !(far_m.is_finite() && far_m > 0.0) {
                    return bad(format!("normalization far_m must be > 0, got {far_m}"));
                }
            }
        }
        let last = self.last_feature_shape()?;
        if self.linear.in_features != last.len() {
            return bad(format!(
                "linear.in_features is {}, the last feature map is {}x{}x{} (C x H x W) = {}",
                self.linear.in_features,
                last.channels,
                last.height,
                last.width,
                last.len()
            ));
        }
        if let Some(u) = self.change_unit
            && !(u.is_finite() && u > 0.0)
        {
            return bad(format!("change_unit must be > 0, got {u}"));
        }
        if self.code_dim == 0 || self.code_dim != self.linear.out_features {
            return bad(format!(
                "code_dim is {}, linear.out_features is {}: they must be equal and >= 1",
                self.code_dim, self.linear.out_features
            ));
        }
        Ok(())
    }

    /// Every tensor the weights must hold, in a fixed order (conv weight,
    /// conv bias for each conv, then the linear weight and bias), with its
    /// shape. See [`crate::weights`] for the names.
    #[must_use]
    pub fn tensor_specs(&self) -> Vec<(String, Vec<usize>)> {
        let mut specs = Vec::with_capacity(2 * self.convs.len() + 2);
        for (i, c) in self.convs.iter().enumerate() {
            specs.push((
                crate::weights::conv_weight_name(i),
                vec![c.out_channels, c.in_channels, c.kernel, c.kernel],
            ));
            specs.push((crate::weights::conv_bias_name(i), vec![c.out_channels]));
        }
        specs.push((
            crate::weights::LINEAR_WEIGHT.to_owned(),
            vec![self.linear.out_features, self.linear.in_features],
        ));
        specs.push((
            crate::weights::LINEAR_BIAS.to_owned(),
            vec![self.linear.out_features],
        ));
        specs
    }

    /// The number of learned parameters.
    #[must_use]
    pub fn parameter_count(&self) -> usize {
        self.tensor_specs()
            .iter()
            .map(|(_, shape)| shape.iter().product::<usize>())
            .sum()
    }
}
