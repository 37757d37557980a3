//! Shared helpers: synthetic depth images and a naive reference forward
//! pass written straight from PyTorch's definitions.
#![allow(dead_code)]

use actaim_camera::DepthImage;
use actaim_encoder::{Activation, DepthEncoder, preprocess};

/// A 128x128 scene: a back wall at 2.5 m, a cabinet face at 1.6 m and a
/// drawer front `drawer_out_m` closer than the face.
pub fn cabinet(width: u32, height: u32, drawer_out_m: f32, drawer_shift_px: u32) -> DepthImage {
    let mut img = DepthImage::empty(width, height);
    for v in 0..height {
        for u in 0..width {
            let i = (v * width + u) as usize;
            let (fu, fv) = (u as f32 / width as f32, v as f32 / height as f32);
            let mut d = if fv > 0.85 { 0.0 } else { 2.5 };
            let mut label = u16::from(d > 0.0);
            if (0.2..0.8).contains(&fu) && (0.15..0.85).contains(&fv) {
                d = 1.6;
                label = 2;
            }
            let du = u.wrapping_sub(drawer_shift_px);
            let fdu = du as f32 / width as f32;
            if (0.3..0.7).contains(&fdu) && (0.4..0.6).contains(&fv) {
                d = 1.6 - drawer_out_m;
                label = 3;
            }
            img.depth_m[i] = d;
            img.label[i] = label;
        }
    }
    img
}

/// The encoder's output computed by plain loops from PyTorch's definitions
/// of Conv2d (zero padding, cross-correlation, [out, in, kh, kw]),
/// torch.flatten (C, H, W), Linear ([out, in]) and sigmoid, in f64.
pub fn reference_encode(encoder: &DepthEncoder, image: &DepthImage) -> Vec<f64> {
    let d = encoder.description();
    let w = encoder.weights();
    let input = preprocess(image, &d.input).unwrap();
    let (mut c, mut h, mut wd) = (1usize, d.input.height as usize, d.input.width as usize);
    let mut x: Vec<f64> = input.iter().map(|v| f64::from(*v)).collect();
    for (i, spec) in d.convs.iter().enumerate() {
        let kw = &w.get(&format!("convs.{i}.weight")).unwrap().values;
        let kb = &w.get(&format!("convs.{i}.bias")).unwrap().values;
        let (k, s, p) = (spec.kernel, spec.stride, spec.padding);
        let oh = (h + 2 * p - k) / s + 1;
        let ow = (wd + 2 * p - k) / s + 1;
        let co = spec.out_channels;
        let mut y = vec![0.0f64; co * oh * ow];
        for o in 0..co {
            for oy in 0..oh {
                for ox in 0..ow {
                    let mut acc = f64::from(kb[o]);
                    for ci in 0..c {
                        for ky in 0..k {
                            for kx in 0..k {
                                let iy = (oy * s + ky) as isize - p as isize;
                                let ix = (ox * s + kx) as isize - p as isize;
                                if iy < 0 || ix < 0 || iy >= h as isize || ix >= wd as isize {
                                    continue;
                                }
                                let xv = x[ci * h * wd + iy as usize * wd + ix as usize];
                                let wv = kw[((o * c + ci) * k + ky) * k + kx];
                                acc += xv * f64::from(wv);
                            }
                        }
                    }
                    if spec.activation == Activation::Relu {
                        acc = acc.max(0.0);
                    }
                    y[(o * oh + oy) * ow + ox] = acc;
                }
            }
        }
        x = y;
        (c, h, wd) = (co, oh, ow);
    }
    let lw = &w.get("linear.weight").unwrap().values;
    let lb = &w.get("linear.bias").unwrap().values;
    let (out, inn) = (d.linear.out_features, d.linear.in_features);
    assert_eq!(inn, x.len());
    (0..out)
        .map(|o| {
            let z = f64::from(lb[o])
                + (0..inn)
                    .map(|j| f64::from(lw[o * inn + j]) * x[j])
                    .sum::<f64>();
            1.0 / (1.0 + (-z).exp())
        })
        .collect()
}
