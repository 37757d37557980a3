//! Shapes of every network, on real data where it matters.

#![allow(clippy::unwrap_used)]

mod common;

use actaim_encoder::EncoderDescription;
use actaim_trainer::autoencoder::AutoEncoder;
use actaim_trainer::data::{Dataset, Labels, LoaderConfig, Split};
use actaim_trainer::geometry::{POINT_FEATURE_DIM, TriPlaneEncoder, UNet2d};
use actaim_trainer::model::{ActAim, Backbone, Inputs, LATENT_DIM, ModelConfig};
use tch::nn::VarStore;
use tch::{Device, Kind, Tensor};

#[test]
fn autoencoder_maps_images_to_128_codes_and_back() {
    let d = EncoderDescription::default_for(128, 128).unwrap();
    let vs = VarStore::new(Device::Cpu);
    let ae = AutoEncoder::new(&vs.root(), &d).unwrap();
    let x = Tensor::rand([3, 1, 128, 128], (Kind::Float, Device::Cpu));
    let z = ae.encoder.forward(&x);
    assert_eq!(z.size(), [3, 128]);
    let min = z.min().double_value(&[]);
    let max = z.max().double_value(&[]);
    assert!(min > 0.0 && max < 1.0, "sigmoid codes, got {min}..{max}");
    assert_eq!(ae.decoder.forward(&z).size(), [3, 1, 128, 128]);
}

#[test]
fn unet_and_triplanes_keep_their_sizes() {
    let vs = VarStore::new(Device::Cpu);
    let unet = UNet2d::new(&vs.root(), 32, 32, 3);
    let x = Tensor::rand([2, 32, 40, 40], (Kind::Float, Device::Cpu));
    assert_eq!(unet.forward(&x).size(), [2, 32, 40, 40]);
    let tri = TriPlaneEncoder::new(&(vs.root() / "tri"));
    let planes = tri.planes(&Tensor::rand([2, 40, 40, 40], (Kind::Float, Device::Cpu)));
    assert_eq!(planes.size(), [2, 3, 32, 40, 40]);
    let grid = Tensor::rand([5, 3], (Kind::Float, Device::Cpu)) * 2.0 - 1.0;
    let idx = Tensor::from_slice(&[0i64, 1, 1, 0, 1]);
    let vp = TriPlaneEncoder::point_features(&planes, &idx, &grid);
    assert_eq!(vp.size(), [5, POINT_FEATURE_DIM]);
}

#[test]
fn both_backbones_give_every_head_its_shape_on_real_batches() {
    let input = EncoderDescription::default_for(128, 128).unwrap().input;
    let config = LoaderConfig {
        batch_size: 8,
        ..LoaderConfig::default()
    };
    let ds = Dataset::open_folder(common::tiny_shards(), input, config).unwrap();
    let batch = ds
        .batches(0, Split::All, Labels::LabeledOnly)
        .next()
        .unwrap();
    for backbone in [Backbone::TriPlane, Backbone::PointNet] {
        let vs = VarStore::new(Device::Cpu);
        let model = ActAim::new(
            &vs.root(),
            ModelConfig {
                backbone,
                code_dim: 128,
                hidden: 64,
            },
        );
        let inputs = Inputs::of_batch(&batch, Device::Cpu);
        let b = batch.len() as i64;
        let points = inputs.actions.narrow(1, 4, 3);
        let vp = model.point_features(&inputs, &inputs.task_index, &points);
        assert_eq!(vp.size(), [b, POINT_FEATURE_DIM], "{backbone:?}");
        let z = Tensor::randn([b, LATENT_DIM], (Kind::Float, Device::Cpu));
        let quat = inputs.actions.narrow(1, 0, 4);
        let f = inputs.actions.narrow(1, 7, 3);
        assert_eq!(model.q_logit(&vp, &z, &quat, &f).size(), [b]);
        assert_eq!(model.q_point_logit(&vp, &z).size(), [b]);
        let (pq, pf) = model.policy(&vp, &z, &points);
        assert_eq!((pq.size(), pf.size()), (vec![b, 4], vec![b, 3]));
        let e = Tensor::rand([b, 128], (Kind::Float, Device::Cpu));
        let (zz, kl, recon) = model.modes.encode(&e, &e, true);
        assert_eq!(zz.size(), [b, LATENT_DIM]);
        assert!(kl.double_value(&[]) >= 0.0 && recon.double_value(&[]) >= 0.0);
    }
}

#[test]
fn grouped_batches_hold_fewer_tasks_and_stay_deterministic() {
    let input = EncoderDescription::default_for(128, 128).unwrap().input;
    let tasks_per_batch = |per_task: usize| {
        let config = LoaderConfig {
            batch_size: 8,
            samples_per_task: per_task,
            validation_every: 0,
            ..LoaderConfig::default()
        };
        let ds = Dataset::open_folder(common::tiny_shards(), input, config).unwrap();
        let batches: Vec<_> = ds.batches(0, Split::All, Labels::Any).collect();
        let again: Vec<_> = ds.batches(0, Split::All, Labels::Any).collect();
        let ids = |b: &[actaim_trainer::data::Batch]| -> Vec<Vec<[f32; 10]>> {
            b.iter().map(|x| x.actions.clone()).collect()
        };
        assert_eq!(ids(&batches), ids(&again), "same seed, same batches");
        let samples: usize = batches.iter().map(|b| b.len()).sum();
        let tasks: usize = batches.iter().map(|b| b.tasks.len()).sum();
        (samples, tasks as f64 / batches.len() as f64)
    };
    let (n1, loose) = tasks_per_batch(1);
    let (n8, grouped) = tasks_per_batch(8);
    assert_eq!(n1, n8, "grouping keeps every sample");
    assert!(
        grouped < loose,
        "{grouped} tasks per batch grouped, {loose} not"
    );
    // Mostly one task per batch of 8 (the pass's tail may mix two).
    assert!(grouped < 1.5, "{grouped} tasks per batch");
}
