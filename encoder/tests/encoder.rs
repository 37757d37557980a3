//! The forward pass against hand computation and a naive reference, the
//! description's checks, weight loading errors, round trips, determinism and
//! the embedding change on synthetic depth images.
#![allow(clippy::unwrap_used)]

mod common;

use std::collections::BTreeMap;

use actaim_camera::DepthImage;
use actaim_encoder::{
    Activation, ConvSpec, DepthEncoder, EncoderDescription, Error, InputSpec, LinearSpec,
    Normalization, OutputActivation, RawTensor, Weights, description::FORMAT, embedding_change,
    preprocess,
};

fn raw(shape: &[usize], values: &[f32]) -> RawTensor {
    RawTensor {
        shape: shape.to_vec(),
        values: values.to_vec(),
    }
}

/// 3x3 input, one conv 1->1 kernel 2 stride 1 no padding, linear 4 -> 2.
fn tiny_description(activation: Activation) -> EncoderDescription {
    EncoderDescription {
        format: FORMAT.to_owned(),
        version_note: Some("tiny".to_owned()),
        input: InputSpec {
            width: 3,
            height: 3,
            normalization: Normalization::Nearness { far_m: 4.0 },
        },
        convs: vec![ConvSpec {
            in_channels: 1,
            out_channels: 1,
            kernel: 2,
            stride: 1,
            padding: 0,
            activation,
        }],
        linear: LinearSpec {
            in_features: 4,
            out_features: 2,
        },
        output_activation: OutputActivation::Sigmoid,
        code_dim: 2,
        change_unit: None,
    }
}

fn tiny_encoder(activation: Activation) -> DepthEncoder {
    let d = tiny_description(activation);
    let tensors = BTreeMap::from([
        // [[1, -2], [-3, 4]]: asymmetric, so a transposed kernel shows.
        (
            "convs.0.weight".to_owned(),
            raw(&[1, 1, 2, 2], &[1.0, -2.0, -3.0, 4.0]),
        ),
        ("convs.0.bias".to_owned(), raw(&[1], &[0.0])),
        (
            "linear.weight".to_owned(),
            raw(&[2, 4], &[1.0, 2.0, 3.0, 4.0, -1.0, 0.5, 0.0, 0.25]),
        ),
        ("linear.bias".to_owned(), raw(&[2], &[-10.0, 0.1])),
    ]);
    let w = Weights::new(&d, tensors).unwrap();
    DepthEncoder::from_weights(d, w).unwrap()
}

/// Depths [[1,2,3],[2,-,1],[3,1,2]] m: with far 4 m the input is
/// [[.75,.5,.25],[.5,0,.75],[.25,.75,.5]].
fn tiny_image() -> DepthImage {
    let mut img = DepthImage::empty(3, 3);
    img.depth_m = vec![1.0, 2.0, 3.0, 2.0, 0.0, 1.0, 3.0, 1.0, 2.0];
    img
}

fn sigmoid(z: f64) -> f64 {
    1.0 / (1.0 + (-z).exp())
}

#[test]
fn tiny_network_matches_hand_computation() {
    // conv (cross-correlation, row-major kernel):
    //   o00 = .75*1 + .5*-2 + .5*-3 + 0*4   = -1.75 -> relu 0
    //   o01 = .5*1 + .25*-2 + 0*-3 + .75*4  =  3.0
    //   o10 = .5*1 + 0*-2 + .25*-3 + .75*4  =  2.75
    //   o11 = 0*1 + .75*-2 + .75*-3 + .5*4  = -1.75 -> relu 0
    // flatten (row-major): [0, 3, 2.75, 0]
    // z0 = 2*3 + 3*2.75 - 10 = 4.25 ; z1 = .5*3 + .1 = 1.6
    let code = tiny_encoder(Activation::Relu)
        .encode(&tiny_image())
        .unwrap();
    let want = [sigmoid(4.25), sigmoid(1.6)]; // 0.985936..., 0.832018...
    assert!((want[0] - 0.985_936_372_956_754_4).abs() < 1e-12);
    for (g, w) in code.iter().zip(want) {
        assert!((f64::from(*g) - w).abs() < 1e-6, "{code:?} vs {want:?}");
    }
}

#[test]
fn tiny_network_without_activation_keeps_negatives() {
    // features [-1.75, 3, 2.75, -1.75]:
    // z0 = -1.75 + 6 + 8.25 - 7 - 10 = -4.5
    // z1 = 1.75 + 1.5 + 0 - 0.4375 + 0.1 = 2.9125
    let code = tiny_encoder(Activation::None)
        .encode(&tiny_image())
        .unwrap();
    let want = [sigmoid(-4.5), sigmoid(2.9125)];
    for (g, w) in code.iter().zip(want) {
        assert!((f64::from(*g) - w).abs() < 1e-6, "{code:?} vs {want:?}");
    }
}

#[test]
fn padded_strided_multichannel_network_matches_reference() {
    // Non-square 9x7 input, padding 1 stride 2, then a 2x2 conv: pins
    // padding, stride, channel order and the (C, H, W) flatten.
    let d = EncoderDescription {
        format: FORMAT.to_owned(),
        version_note: None,
        input: InputSpec {
            width: 9,
            height: 7,
            normalization: Normalization::Nearness { far_m: 4.0 },
        },
        convs: vec![
            ConvSpec {
                in_channels: 1,
                out_channels: 3,
                kernel: 3,
                stride: 2,
                padding: 1,
                activation: Activation::Relu,
            },
            ConvSpec {
                in_channels: 3,
                out_channels: 2,
                kernel: 2,
                stride: 1,
                padding: 0,
                activation: Activation::None,
            },
        ],
        linear: LinearSpec {
            in_features: 2 * 3 * 4,
            out_features: 5,
        },
        output_activation: OutputActivation::Sigmoid,
        code_dim: 5,
        change_unit: None,
    };
    d.validate().unwrap();
    // Scale the weights up so the sigmoid is not flat around 0.5.
    let mut w = Weights::random(&d, 3).tensors().clone();
    for t in w.values_mut() {
        t.values.iter_mut().for_each(|v| *v *= 4.0);
    }
    let enc = DepthEncoder::from_weights(d.clone(), Weights::new(&d, w).unwrap()).unwrap();
    let img = common::cabinet(9, 7, 0.2, 0);
    let got = enc.encode(&img).unwrap();
    let want = common::reference_encode(&enc, &img);
    let spread = want.iter().fold(0.0f64, |m, v| m.max((v - 0.5).abs()));
    assert!(spread > 0.05, "test too weak: codes all near 0.5");
    for (g, w) in got.iter().zip(&want) {
        assert!((f64::from(*g) - w).abs() < 1e-5, "{got:?} vs {want:?}");
    }
}

#[test]
fn default_encoder_matches_reference() {
    let enc = DepthEncoder::random(EncoderDescription::default_for(128, 128).unwrap(), 11).unwrap();
    let img = common::cabinet(128, 128, 0.2, 0);
    let got = enc.encode(&img).unwrap();
    let want = common::reference_encode(&enc, &img);
    for (g, w) in got.iter().zip(&want) {
        assert!((f64::from(*g) - w).abs() < 1e-5);
    }
}

#[test]
fn default_description_validates_and_chains() {
    let d = EncoderDescription::default_for(128, 128).unwrap();
    d.validate().unwrap();
    let shapes: Vec<_> = d
        .feature_shapes()
        .unwrap()
        .iter()
        .map(|s| (s.channels, s.height, s.width))
        .collect();
    assert_eq!(
        shapes,
        [
            (1, 128, 128),
            (16, 64, 64),
            (32, 32, 32),
            (64, 16, 16),
            (128, 8, 8)
        ]
    );
    assert_eq!(d.linear.in_features, 8192);
    assert_eq!(d.code_dim, 128);
    assert_eq!(d.output_activation, OutputActivation::Sigmoid);
    assert!(d.convs.iter().all(|c| c.kernel == 4
        && c.stride == 2
        && c.padding == 1
        && c.activation == Activation::Relu));
    // 272 + 8224 + 32832 + 131200 + 1048704
    assert_eq!(d.parameter_count(), 1_221_232);
    // Other sizes chain too; too small ones are refused.
    assert_eq!(
        EncoderDescription::default_for(160, 96)
            .unwrap()
            .linear
            .in_features,
        128 * 10 * 6
    );
    assert!(EncoderDescription::default_for(8, 8).is_err());
}

fn invalid(d: &EncoderDescription) -> String {
    match d.validate() {
        Err(Error::InvalidDescription(msg)) => msg,
        other => panic!("expected InvalidDescription, got {other:?}"),
    }
}

#[test]
fn broken_descriptions_are_refused_with_reasons() {
    let good = EncoderDescription::default_for(128, 128).unwrap();

    let mut d = good.clone();
    d.linear.in_features = 4096;
    assert!(
        invalid(&d).contains("linear.in_features is 4096"),
        "{}",
        invalid(&d)
    );
    assert!(invalid(&d).contains("8192"));

    let mut d = good.clone();
    d.convs[2].in_channels = 48;
    assert!(invalid(&d).contains("convs[2]"), "{}", invalid(&d));

    let mut d = good.clone();
    d.convs[0].in_channels = 3;
    assert!(invalid(&d).contains("one depth channel"), "{}", invalid(&d));

    let mut d = good.clone();
    d.convs[0].kernel = 200;
    assert!(invalid(&d).contains("does not fit"), "{}", invalid(&d));

    let mut d = good.clone();
    d.convs[1].stride = 0;
    assert!(invalid(&d).contains("convs[1]"), "{}", invalid(&d));

    let mut d = good.clone();
    d.code_dim = 64;
    assert!(invalid(&d).contains("code_dim"), "{}", invalid(&d));

    let mut d = good.clone();
    d.format = "something-else/2".to_owned();
    assert!(invalid(&d).contains("format"), "{}", invalid(&d));

    let mut d = good.clone();
    d.input.normalization = Normalization::Nearness { far_m: 0.0 };
    assert!(invalid(&d).contains("far_m"), "{}", invalid(&d));

    let mut d = good;
    d.input.width = 0;
    assert!(invalid(&d).contains("input is 0x128"), "{}", invalid(&d));
}

#[test]
fn json_field_names_are_pinned() {
    // The trainer writes this JSON: a change of field names breaks it.
    let json = r#"{
        "format": "actaim-depth-encoder/1",
        "input": {"width": 3, "height": 3,
                  "normalization": {"kind": "nearness", "far_m": 4.0}},
        "convs": [{"in_channels": 1, "out_channels": 1, "kernel": 2, "stride": 1,
                   "padding": 0, "activation": "relu"}],
        "linear": {"in_features": 4, "out_features": 2},
        "output_activation": "sigmoid",
        "code_dim": 2
    }"#;
    let mut want = tiny_description(Activation::Relu);
    want.version_note = None;
    assert_eq!(EncoderDescription::from_json(json).unwrap(), want);
    // Round trip.
    let d = EncoderDescription::default_for(128, 128).unwrap();
    assert_eq!(
        EncoderDescription::from_json(&d.to_json().unwrap()).unwrap(),
        d
    );
    // Typos are errors, not silently ignored fields.
    let typo = json.replace("\"padding\"", "\"pad\"");
    assert!(matches!(
        EncoderDescription::from_json(&typo),
        Err(Error::DescriptionJson(_))
    ));
    // A description that parses but does not chain is refused on load.
    let bad = json.replace("\"in_features\": 4", "\"in_features\": 9");
    assert!(matches!(
        EncoderDescription::from_json(&bad),
        Err(Error::InvalidDescription(_))
    ));
}

/// The default encoder's tensors as a plain safetensors blob, with one
/// tensor replaced or added by `edit`.
fn blob_with(edit: impl FnOnce(&mut BTreeMap<String, RawTensor>)) -> (EncoderDescription, Vec<u8>) {
    let d = EncoderDescription::default_for(128, 128).unwrap();
    let mut tensors = Weights::random(&d, 1).tensors().clone();
    edit(&mut tensors);
    let bytes: Vec<(String, Vec<usize>, Vec<u8>)> = tensors
        .into_iter()
        .map(|(n, t)| {
            (
                n,
                t.shape,
                t.values.iter().flat_map(|v| v.to_le_bytes()).collect(),
            )
        })
        .collect();
    let views: Vec<_> = bytes
        .iter()
        .map(|(n, s, b)| {
            (
                n.clone(),
                safetensors::tensor::TensorView::new(safetensors::Dtype::F32, s.clone(), b)
                    .unwrap(),
            )
        })
        .collect();
    (d, safetensors::serialize(views, None).unwrap())
}

#[test]
fn plain_safetensors_without_metadata_loads() {
    let (d, blob) = blob_with(|_| {});
    let enc = DepthEncoder::load(&d.to_json().unwrap(), &blob).unwrap();
    let reference = DepthEncoder::random(d, 1).unwrap();
    let img = common::cabinet(128, 128, 0.1, 0);
    assert_eq!(enc.encode(&img).unwrap(), reference.encode(&img).unwrap());
}

#[test]
fn wrong_tensor_shape_names_the_tensor() {
    let (d, blob) = blob_with(|t| {
        let w = t.get_mut("convs.2.weight").unwrap();
        w.shape = vec![32, 64, 4, 4]; // transposed in/out
    });
    match DepthEncoder::new(d, &blob) {
        Err(Error::TensorShape {
            name,
            expected,
            got,
        }) => {
            assert_eq!(name, "convs.2.weight");
            assert_eq!(expected, [64, 32, 4, 4]);
            assert_eq!(got, [32, 64, 4, 4]);
        }
        other => panic!("expected TensorShape, got {other:?}"),
    }
    let (d, blob) = blob_with(|t| {
        t.insert("linear.bias".to_owned(), raw(&[64], &[0.0; 64]));
    });
    let err = DepthEncoder::new(d, &blob).unwrap_err();
    assert!(err.to_string().contains("`linear.bias`"), "{err}");
}

#[test]
fn missing_extra_non_f32_and_non_finite_tensors_are_named() {
    let (d, blob) = blob_with(|t| {
        t.remove("convs.3.bias");
    });
    let err = DepthEncoder::new(d, &blob).unwrap_err();
    assert!(
        matches!(&err, Error::MissingTensor { name, .. } if name == "convs.3.bias"),
        "{err:?}"
    );

    let (d, blob) = blob_with(|t| {
        t.insert("decoder.0.weight".to_owned(), raw(&[1], &[0.0]));
    });
    let err = DepthEncoder::new(d, &blob).unwrap_err();
    assert!(
        matches!(&err, Error::UnexpectedTensor { name, .. } if name == "decoder.0.weight"),
        "{err:?}"
    );

    let (d, blob) = blob_with(|t| {
        t.get_mut("linear.weight").unwrap().values[5] = f32::NAN;
    });
    let err = DepthEncoder::new(d, &blob).unwrap_err();
    assert!(
        matches!(&err, Error::NonFiniteWeight { name, index: 5 } if name == "linear.weight"),
        "{err:?}"
    );

    let d = tiny_description(Activation::Relu);
    let f64_bytes: Vec<u8> = [0.5f64].iter().flat_map(|v| v.to_le_bytes()).collect();
    let view =
        safetensors::tensor::TensorView::new(safetensors::Dtype::F64, vec![1], &f64_bytes).unwrap();
    let blob = safetensors::serialize([("convs.0.bias", view)], None).unwrap();
    let err = DepthEncoder::new(d, &blob).unwrap_err();
    assert!(
        matches!(&err, Error::TensorDtype { name, .. } if name == "convs.0.bias"),
        "{err:?}"
    );

    assert!(matches!(
        DepthEncoder::new(tiny_description(Activation::Relu), b"not safetensors"),
        Err(Error::Safetensors(_))
    ));
}

#[test]
fn save_load_and_bytes_round_trips_are_bit_identical() {
    let mut d = EncoderDescription::default_for(128, 128).unwrap();
    d.version_note = Some("random seed 5".to_owned());
    let enc = DepthEncoder::random(d.clone(), 5).unwrap();
    let img = common::cabinet(128, 128, 0.15, 3);
    let code = enc.encode(&img).unwrap();

    let dir = tempfile::tempdir().unwrap();
    let (desc_path, weights_path) = enc.save(&dir.path().join("v1")).unwrap();
    assert!(desc_path.ends_with("description.json"));
    assert!(weights_path.ends_with("encoder.safetensors"));
    let from_dir = DepthEncoder::load_dir(&dir.path().join("v1")).unwrap();
    let from_files = DepthEncoder::load_files(&desc_path, &weights_path).unwrap();
    let from_file_bytes = DepthEncoder::from_bytes(&std::fs::read(&weights_path).unwrap()).unwrap();
    let bytes = enc.to_bytes().unwrap();
    let from_bytes = DepthEncoder::from_bytes(&bytes).unwrap();
    for other in [&from_dir, &from_files, &from_file_bytes, &from_bytes] {
        assert_eq!(other.description(), &d);
        assert_eq!(other.weights(), enc.weights());
        let c = other.encode(&img).unwrap();
        assert!(c.iter().zip(&code).all(|(a, b)| a.to_bits() == b.to_bits()));
    }
    // The bundle is deterministic.
    assert_eq!(from_bytes.to_bytes().unwrap(), bytes);
}

#[test]
fn bundle_needs_and_checks_its_description() {
    let (_, plain) = blob_with(|_| {});
    assert!(matches!(
        DepthEncoder::from_bytes(&plain),
        Err(Error::MissingDescription { .. })
    ));
    let enc = DepthEncoder::random(EncoderDescription::default_for(128, 128).unwrap(), 2).unwrap();
    let bundle = enc.to_bytes().unwrap();
    // Another normalisation with the same shapes: refused.
    let mut other = enc.description().clone();
    other.input.normalization = Normalization::Nearness { far_m: 3.0 };
    assert!(matches!(
        DepthEncoder::new(other, &bundle),
        Err(Error::DescriptionMismatch)
    ));
    // A different note only: accepted.
    let mut noted = enc.description().clone();
    noted.version_note = Some("hello".to_owned());
    DepthEncoder::new(noted, &bundle).unwrap();
    // Files that are not there name the path.
    let err = DepthEncoder::load_dir(std::path::Path::new("/nonexistent/encoder")).unwrap_err();
    assert!(
        err.to_string()
            .contains("/nonexistent/encoder/description.json"),
        "{err}"
    );
}

#[test]
fn random_encoder_is_deterministic_by_seed_with_torch_bounds() {
    let d = EncoderDescription::default_for(128, 128).unwrap();
    let a = DepthEncoder::random(d.clone(), 42).unwrap();
    let b = DepthEncoder::random(d.clone(), 42).unwrap();
    let c = DepthEncoder::random(d.clone(), 43).unwrap();
    assert_eq!(a.weights(), b.weights());
    assert_ne!(a.weights(), c.weights());
    assert_eq!(a.to_bytes().unwrap(), b.to_bytes().unwrap());
    let img = common::cabinet(128, 128, 0.0, 0);
    assert_eq!(a.encode(&img).unwrap(), b.encode(&img).unwrap());
    assert_ne!(a.encode(&img).unwrap(), c.encode(&img).unwrap());
    // kaiming_uniform(a = sqrt(5)): |w| < 1/sqrt(fan_in), and the bound is
    // nearly reached.
    for (name, fan_in) in [
        ("convs.0.weight", 16.0f32),
        ("convs.3.bias", 64.0 * 16.0),
        ("linear.weight", 8192.0),
    ] {
        let bound = 1.0 / fan_in.sqrt();
        let max = a
            .weights()
            .get(name)
            .unwrap()
            .values
            .iter()
            .fold(0.0f32, |m, v| m.max(v.abs()));
        assert!(max < bound && max > 0.8 * bound, "{name}: {max} vs {bound}");
    }
}

#[test]
fn encode_is_deterministic_and_batches_agree() {
    let enc = DepthEncoder::random(EncoderDescription::default_for(128, 128).unwrap(), 9).unwrap();
    let imgs: Vec<_> = (0..3)
        .map(|k| common::cabinet(128, 128, 0.05 * k as f32, k))
        .collect();
    let singles: Vec<_> = imgs.iter().map(|i| enc.encode(i).unwrap()).collect();
    assert_eq!(singles[0], enc.encode(&imgs[0]).unwrap());
    let batch = enc.encode_batch(&imgs.iter().collect::<Vec<_>>()).unwrap();
    assert_eq!(batch.len(), 3);
    for (b, s) in batch.iter().zip(&singles) {
        assert_eq!(b.len(), 128);
        assert!(b.iter().zip(s).all(|(x, y)| (x - y).abs() < 1e-6));
    }
    assert!(enc.encode_batch(&[]).unwrap().is_empty());
}

#[test]
fn embedding_change_responds_to_motion_and_not_to_nothing() {
    let enc = DepthEncoder::random(EncoderDescription::default_for(128, 128).unwrap(), 4).unwrap();
    let closed = common::cabinet(128, 128, 0.0, 0);
    let c0 = enc.encode(&closed).unwrap();
    assert_eq!(
        embedding_change(&c0, &enc.encode(&closed.clone()).unwrap()),
        0.0
    );
    let opened = enc.encode(&common::cabinet(128, 128, 0.25, 0)).unwrap();
    assert!(embedding_change(&c0, &opened) > 0.0);
    // A part moving sideways (a sliding door) changes the code too.
    let ajar = enc.encode(&common::cabinet(128, 128, 0.1, 0)).unwrap();
    let slid = enc.encode(&common::cabinet(128, 128, 0.1, 10)).unwrap();
    assert!(embedding_change(&ajar, &slid) > 0.0);
    // Farther open, bigger change (random weights, but a monotone response
    // on this simple geometry).
    assert!(embedding_change(&c0, &opened) > embedding_change(&c0, &ajar));
    assert_eq!(embedding_change(&[0.0, 0.0], &[3.0, 4.0]), 5.0);
}

#[test]
fn background_only_image_gives_a_valid_code() {
    let enc = DepthEncoder::random(EncoderDescription::default_for(128, 128).unwrap(), 6).unwrap();
    let code = enc.encode(&DepthImage::empty(128, 128)).unwrap();
    assert_eq!(code.len(), 128);
    assert!(code.iter().all(|v| v.is_finite() && *v > 0.0 && *v < 1.0));
}

#[test]
fn preprocess_rule_and_size_checks() {
    let input = EncoderDescription::default_for(128, 128).unwrap().input;
    let mut img = DepthImage::empty(128, 128);
    img.depth_m[0] = 2.0; // half way to the far clip
    img.depth_m[1] = 1.0;
    img.depth_m[2] = 5.0; // beyond far: like background
    img.depth_m[3] = f32::NAN;
    img.depth_m[4] = -1.0;
    img.depth_m[5] = f32::INFINITY;
    let x = preprocess(&img, &input).unwrap();
    assert_eq!(x.len(), 128 * 128);
    assert_eq!(&x[..7], &[0.5, 0.75, 0.0, 0.0, 0.0, 0.0, 0.0]);
    // Not resized: a wrong size is an error naming both sizes.
    let enc = DepthEncoder::random(EncoderDescription::default_for(128, 128).unwrap(), 6).unwrap();
    let err = enc.encode(&DepthImage::empty(320, 320)).unwrap_err();
    assert!(
        matches!(err, Error::ImageSize { width: 320, .. }),
        "{err:?}"
    );
    assert!(err.to_string().contains("320x320") && err.to_string().contains("128x128"));
    let mut broken = DepthImage::empty(128, 128);
    broken.depth_m.pop();
    assert!(matches!(
        enc.encode(&broken),
        Err(Error::InconsistentImage { .. })
    ));
    assert!(matches!(
        enc.encode_normalized(&[0.0; 10], 1),
        Err(Error::InputLength {
            expected: 16384,
            got: 10
        })
    ));
}
