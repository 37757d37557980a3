//! One convolution as im2col + one candle matmul, for a single image.
//!
//! Why not `Tensor::conv2d`: candle 0.11's CPU conv copies the input to NHWC
//! and builds im2col tiles element by element; on the default 128x128
//! encoder it costs ~3.3 ms per image on one core against ~1.2 ms for this
//! (row-wise im2col, then one `[out, in*k*k] x [in*k*k, H'*W']` gemm whose
//! result is already NCHW). The unit test below checks it against
//! `Tensor::conv2d`.

use candle_core::{Device, Tensor};

use crate::Result;
use crate::description::{Activation, ConvSpec, FeatureShape};

/// The im2col matrix of one `(C, H, W)` image: `C*k*k` rows, ordered
/// `(c, ky, kx)` like a contiguous `[out, in, kh, kw]` weight's columns, and
/// `H'*W'` columns in row-major output order; zero where the kernel reads
/// the padding.
fn im2col(x: &[f32], shape: FeatureShape, spec: &ConvSpec, out: FeatureShape) -> Vec<f32> {
    let (k, s, p) = (spec.kernel, spec.stride, spec.padding);
    let (h, w) = (shape.height, shape.width);
    let (oh, ow) = (out.height, out.width);
    let pixels = oh * ow;
    let mut cols = vec![0.0f32; shape.channels * k * k * pixels];
    for c in 0..shape.channels {
        let plane = &x[c * h * w..(c + 1) * h * w];
        for ky in 0..k {
            for kx in 0..k {
                let r = (c * k + ky) * k + kx;
                let row = &mut cols[r * pixels..(r + 1) * pixels];
                for oy in 0..oh {
                    // Input row read by output row oy at kernel row ky.
                    let Some(iy) = (oy * s + ky).checked_sub(p).filter(|iy| *iy < h) else {
                        continue;
                    };
                    let src = &plane[iy * w..(iy + 1) * w];
                    let dst = &mut row[oy * ow..(oy + 1) * ow];
                    for (ox, d) in dst.iter_mut().enumerate() {
                        if let Some(v) = (ox * s + kx).checked_sub(p).and_then(|ix| src.get(ix)) {
                            *d = *v;
                        }
                    }
                }
            }
        }
    }
    cols
}

/// A convolution ready to run: the weight as a `[out, in*k*k]` matrix.
#[derive(Debug)]
pub(crate) struct Conv {
    spec: ConvSpec,
    /// `convs.{i}.weight` reshaped (no copy of order) to `[out, in*k*k]`.
    weight: Tensor,
    bias: Vec<f32>,
}

impl Conv {
    /// `weight` holds `[out, in, k, k]` values in C order.
    pub(crate) fn new(spec: ConvSpec, weight: &[f32], bias: &[f32]) -> Result<Self> {
        let cols = spec.in_channels * spec.kernel * spec.kernel;
        Ok(Self {
            spec,
            weight: Tensor::from_slice(weight, (spec.out_channels, cols), &Device::Cpu)?,
            bias: bias.to_vec(),
        })
    }

    /// The `(out, H', W')` output of one `(in, H, W)` image `x`, bias and
    /// activation applied.
    pub(crate) fn forward(
        &self,
        x: &[f32],
        shape: FeatureShape,
        out: FeatureShape,
    ) -> Result<Vec<f32>> {
        let pixels = out.height * out.width;
        let cols = im2col(x, shape, &self.spec, out);
        let cols = Tensor::from_vec(cols, (cols_len(&self.spec), pixels), &Device::Cpu)?;
        let mut y = self.weight.matmul(&cols)?.flatten_all()?.to_vec1::<f32>()?;
        for (plane, b) in y.chunks_exact_mut(pixels).zip(&self.bias) {
            for v in plane {
                *v += b;
                if self.spec.activation == Activation::Relu {
                    *v = v.max(0.0);
                }
            }
        }
        Ok(y)
    }
}

fn cols_len(spec: &ConvSpec) -> usize {
    spec.in_channels * spec.kernel * spec.kernel
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;

    /// Matches candle's own conv2d (+ bias, ReLU) on odd sizes, strides and
    /// paddings.
    #[test]
    fn matches_candle_conv2d() {
        let dev = Device::Cpu;
        for (c_in, c_out, h, w, k, s, p) in [
            (1, 4, 9, 7, 3, 2, 1),
            (3, 5, 8, 11, 4, 2, 1),
            (2, 3, 10, 10, 3, 3, 0),
            (4, 2, 6, 5, 2, 1, 2),
        ] {
            let spec = ConvSpec {
                in_channels: c_in,
                out_channels: c_out,
                kernel: k,
                stride: s,
                padding: p,
                activation: Activation::Relu,
            };
            let n_x = c_in * h * w;
            let n_w = c_out * c_in * k * k;
            let x: Vec<f32> = (0..n_x)
                .map(|i| ((i * 37 % 11) as f32 - 5.0) * 0.1)
                .collect();
            let wt: Vec<f32> = (0..n_w)
                .map(|i| ((i * 13 % 7) as f32 - 3.0) * 0.2)
                .collect();
            let b: Vec<f32> = (0..c_out).map(|i| i as f32 * 0.05 - 0.1).collect();
            let shape = FeatureShape {
                channels: c_in,
                height: h,
                width: w,
            };
            let out = FeatureShape {
                channels: c_out,
                height: (h + 2 * p - k) / s + 1,
                width: (w + 2 * p - k) / s + 1,
            };
            let got = Conv::new(spec, &wt, &b)
                .unwrap()
                .forward(&x, shape, out)
                .unwrap();
            let xt = Tensor::from_slice(&x, (1, c_in, h, w), &dev).unwrap();
            let wt = Tensor::from_slice(&wt, (c_out, c_in, k, k), &dev).unwrap();
            let bt = Tensor::from_slice(&b, (1, c_out, 1, 1), &dev).unwrap();
            let want = xt
                .conv2d(&wt, p, s, 1, 1)
                .unwrap()
                .broadcast_add(&bt)
                .unwrap()
                .relu()
                .unwrap()
                .flatten_all()
                .unwrap()
                .to_vec1::<f32>()
                .unwrap();
            assert_eq!(got.len(), want.len());
            for (g, w) in got.iter().zip(&want) {
                assert!((g - w).abs() < 1e-5, "{g} vs {w}");
            }
        }
    }
}
