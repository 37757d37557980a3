//! Each loss falls on a tiny real dataset; checkpoints round-trip exactly;
//! the tch encoder and the workers' pure-Rust one agree; a corrupt shard is
//! skipped with a warning that names it.

#![allow(clippy::unwrap_used)]

mod common;

use std::path::Path;

use actaim_encoder::{DepthEncoder, EncoderDescription};
use actaim_trainer::autoencoder::Encoder;
use actaim_trainer::checkpoint::Checkpoint;
use actaim_trainer::data::{Dataset, Labels, LoaderConfig, Split};
use actaim_trainer::device::DeviceChoice;
use actaim_trainer::model::Backbone;
use actaim_trainer::optim::Adam;
use actaim_trainer::train::{
    RunSummary, TrainOptions, goal_cue_loss, goal_loss, load_encoder, load_model, train_actaim,
    train_autoencoder, train_goal,
};
use tch::nn::VarStore;
use tch::{Device, Kind, Tensor};

fn quick(epochs: u32, batch: usize, lr: f64) -> TrainOptions {
    TrainOptions {
        epochs,
        lr,
        batch_size: batch,
        validation_every: 0,
        ..TrainOptions::autoencoder()
    }
}

fn first_and_last(s: &RunSummary) -> (f64, f64) {
    let csv = std::fs::read_to_string(&s.curves).unwrap();
    let rows: Vec<f64> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(2).unwrap().parse().unwrap())
        .collect();
    (rows[0], *rows.last().unwrap())
}

fn encoder_file(dir: &Path) -> std::path::PathBuf {
    let p = dir.join("random-encoder.safetensors");
    std::fs::write(&p, common::random_encoder_bundle()).unwrap();
    p
}

#[test]
fn the_autoencoder_loss_falls_and_its_bundle_loads_in_the_workers_encoder() {
    let out = tempfile::tempdir().unwrap();
    let s = train_autoencoder(
        &common::tiny_set(),
        out.path(),
        &quick(3, 16, 1e-3),
        128,
        DeviceChoice::Cpu,
    )
    .unwrap();
    let (first, last) = first_and_last(&s);
    assert!(last < first, "reconstruction loss {first} -> {last}");
    let bundle = std::fs::read(&s.encoder).unwrap();
    let enc = DepthEncoder::from_bytes(&bundle).unwrap();
    assert_eq!(enc.code_dim(), 128);
    // The bundle carries its change unit: the median code change over the
    // interactions that changed the depth image, recomputed here.
    let mut changes = Vec::new();
    for r in actaim_shards::ShardDir::open(common::tiny_shards())
        .unwrap()
        .interactions()
    {
        let r = r.unwrap();
        let (before, after) = (&r.task.depth_before, &r.interaction.depth_after);
        if actaim_encoder::threshold::image_changed(before, after) {
            let (a, b) = (enc.encode(before).unwrap(), enc.encode(after).unwrap());
            changes.push(actaim_encoder::embedding_change(&a, &b));
        }
    }
    assert!(
        !changes.is_empty(),
        "no interaction of the tiny set moved anything"
    );
    let unit = enc.description().change_unit;
    assert!(unit.is_some_and(|u| u > 0.0), "{unit:?}");
    assert_eq!(unit, actaim_encoder::threshold::change_unit(changes));
    // Rerun with more epochs: resumes after the 3 done.
    let s2 = train_autoencoder(
        &common::tiny_set(),
        out.path(),
        &quick(4, 16, 1e-3),
        128,
        DeviceChoice::Cpu,
    )
    .unwrap();
    assert_eq!(s2.epochs, 4);
}

#[test]
fn the_actaim_losses_fall_for_both_backbones_and_the_goal_net_trains() {
    let dir = tempfile::tempdir().unwrap();
    let enc = encoder_file(dir.path());
    for (backbone, name) in [(Backbone::TriPlane, "tri"), (Backbone::PointNet, "pn2")] {
        let out = dir.path().join(name);
        let s = train_actaim(
            &common::tiny_set(),
            &enc,
            &out,
            &quick(4, 32, 1e-3),
            backbone,
            DeviceChoice::Cpu,
        )
        .unwrap();
        let (first, last) = first_and_last(&s);
        assert!(last < first, "{backbone:?}: total loss {first} -> {last}");
        if backbone == Backbone::default() {
            the_goal_net_trains(&s.checkpoint, &dir.path().join("goal"));
        }
    }
}

/// The goal run's loss on its training data, in a fixed order and with a
/// fixed draw, falls from its first epoch to its sixth (resumed). The
/// epochs' own training means are not compared: each sees other batches,
/// so other in-batch negatives, and on a set this small that moves the
/// mean more than a few steps of the goal net do.
fn the_goal_net_trains(base: &Path, out: &Path) {
    let fixed_loss = |s: &RunSummary| {
        let loaded = load_model(&s.checkpoint, DeviceChoice::Cpu).unwrap();
        tch::manual_seed(11);
        let goal = goal_loss(&loaded, &common::tiny_set(), Split::Train)
            .unwrap()
            .expect("the tiny set has labeled interactions");
        tch::manual_seed(11);
        let cue = goal_cue_loss(&loaded, &common::tiny_set(), Split::Train)
            .unwrap()
            .expect("the tiny set has labeled interactions");
        (goal, cue)
    };
    let goal = |epochs| {
        train_goal(
            base,
            &common::tiny_set(),
            out,
            &quick(epochs, 16, 3e-3),
            DeviceChoice::Cpu,
        )
        .unwrap()
    };
    let (after_one, cue_after_one) = fixed_loss(&goal(1));
    let (after_six, cue_after_six) = fixed_loss(&goal(6));
    assert!(
        after_six < after_one,
        "goal loss {after_one} after 1 epoch -> {after_six} after 6"
    );
    // The goal-cue heads learn beside it, from their hindsight pairs.
    assert!(cue_after_one > 0.0, "the tiny set has hindsight pairs");
    assert!(
        cue_after_six < cue_after_one,
        "goal-cue loss {cue_after_one} after 1 epoch -> {cue_after_six} after 6"
    );
}

/// A run folder's epochs, as its checkpoint records them.
fn history(s: &RunSummary) -> Vec<actaim_trainer::train::EpochLosses> {
    let meta: actaim_trainer::train::RunMeta = Checkpoint::from_file(&s.checkpoint)
        .unwrap()
        .read_meta()
        .unwrap();
    meta.history
}

#[test]
fn the_rate_decays_over_the_last_epoch_and_a_resumed_run_decays_alike() {
    let dir = tempfile::tempdir().unwrap();
    let enc = encoder_file(dir.path());
    let run = |name: &str, epochs: u32, decay_epochs: u32| {
        let options = TrainOptions {
            decay_epochs,
            ..quick(epochs, 32, 1e-3)
        };
        let out = dir.path().join(name);
        train_actaim(
            &common::tiny_set(),
            &enc,
            &out,
            &options,
            Backbone::PointNet,
            DeviceChoice::Cpu,
        )
        .unwrap()
    };
    let unbroken = history(&run("unbroken", 2, 1));
    // One epoch (nothing to decay over: constant), then resumed to two: the
    // second epoch decays with the first's step count from the history.
    // (The weights of a resumed run are not those of an unbroken one:
    // libtorch's generator restarts from the seed, and tch cannot read its
    // state into a checkpoint.)
    let once = history(&run("resumed", 1, 1));
    assert_eq!(once[0].lr, 1e-3);
    let resumed = history(&run("resumed", 2, 1));
    let constant = history(&run("constant", 2, 0));
    let per_epoch = unbroken[0].step as f64;
    assert!(per_epoch >= 2.0, "{per_epoch} steps per epoch");
    assert_eq!(unbroken[0].lr, 1e-3);
    // The last step of the fall: 1 - (n - 1) / n of the rate.
    let last = 1e-3 * (1.0 - (per_epoch - 1.0) / per_epoch);
    assert!((unbroken[1].lr - last).abs() < 1e-15, "{}", unbroken[1].lr);
    assert_eq!(resumed[1].lr, unbroken[1].lr);
    assert_eq!(constant[1].lr, 1e-3);
    assert!(
        unbroken[1].train != constant[1].train,
        "the fall changed nothing"
    );
}

#[test]
fn a_checkpoint_round_trips_exactly() {
    let dir = tempfile::tempdir().unwrap();
    tch::manual_seed(3);
    let vs = VarStore::new(Device::Cpu);
    let d = EncoderDescription::default_for(128, 128).unwrap();
    let _enc = Encoder::new(&(vs.root() / "encoder"), &d);
    let mut adam = Adam::new(&vs, 1e-3, &[]);
    let x = Tensor::rand([2, 1, 128, 128], (Kind::Float, Device::Cpu));
    let loss = _enc.forward(&x).sum(Kind::Float);
    loss.backward();
    adam.step();
    let ck = Checkpoint::new(dir.path(), "c");
    ck.save(&vs, Some(&adam), &serde_json::json!({"k": 1}))
        .unwrap();
    let vs2 = VarStore::new(Device::Cpu);
    let _enc2 = Encoder::new(&(vs2.root() / "encoder"), &d);
    let mut adam2 = Adam::new(&vs2, 1e-3, &[]);
    ck.load_into(&vs2, &[], Some(&mut adam2)).unwrap();
    let a = vs.variables();
    let b = vs2.variables();
    assert_eq!(a.len(), b.len());
    for (name, t) in &a {
        assert!(t.equal(&b[name]), "{name} differs");
    }
    let (sa, sb) = (adam.state(), adam2.state());
    assert_eq!(sa.len(), sb.len());
    for ((na, ta), (nb, tb)) in sa.iter().zip(&sb) {
        assert_eq!(na, nb);
        assert!(ta.equal(tb), "{na} differs");
    }
    let m: serde_json::Value = ck.read_meta().unwrap();
    assert_eq!(m["k"], 1);
}

/// One Adam step on `w` with the gradient of `(w * c).sum()`.
fn step_on(adam: &mut Adam, w: &Tensor, c: &Tensor) {
    adam.zero_grad();
    (w * c).sum(Kind::Float).backward();
    adam.step();
}

fn values(t: &Tensor) -> Vec<f32> {
    Vec::<f32>::try_from(t.detach().flatten(0, -1)).unwrap()
}

#[test]
fn the_weights_average_follows_its_decay_and_survives_a_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let make = || {
        let vs = VarStore::new(Device::Cpu);
        let w = vs.root().var("w", &[3], tch::nn::Init::Const(1.0));
        (vs, w)
    };
    let (vs, w) = make();
    let decay = 0.9;
    let mut adam = Adam::new(&vs, 0.1, &[]).averaging(decay);
    let c = Tensor::from_slice(&[1.0f32, -2.0, 0.5]);
    // The average by hand, from the live weights after each step.
    let mut expected = values(&w);
    for t in 1..=20 {
        step_on(&mut adam, &w, &c);
        let d = decay.min((1.0 + t as f64) / (10.0 + t as f64)) as f32;
        for (e, x) in expected.iter_mut().zip(values(&w)) {
            *e = d * *e + (1.0 - d) * x;
        }
    }
    let live = values(&w);
    let averaged = adam.with_average(|_| values(&w));
    for (a, e) in averaged.iter().zip(&expected) {
        assert!(
            (a - e).abs() < 1e-5,
            "average {averaged:?}, by hand {expected:?}"
        );
    }
    assert_ne!(averaged, live, "the average is not the last weights");
    assert_eq!(
        values(&w),
        live,
        "the live weights are back after with_average"
    );

    // Saved as a run saves it: the file's weights are the average, and a
    // resumed optimizer goes on from the live weights and the average.
    let ck = Checkpoint::new(dir.path(), "avg");
    adam.with_average(|adam| ck.save(&vs, Some(adam), &serde_json::json!({})))
        .unwrap();
    let file = ck.read_tensors().unwrap();
    assert_eq!(values(&file["w"]), averaged);
    let (vs2, w2) = make();
    let mut adam2 = Adam::new(&vs2, 0.1, &[]).averaging(decay);
    ck.load_into(&vs2, &[], Some(&mut adam2)).unwrap();
    assert_eq!(values(&w2), live);
    step_on(&mut adam, &w, &c);
    step_on(&mut adam2, &w2, &c);
    assert_eq!(values(&w2), values(&w));
    assert_eq!(
        adam2.with_average(|_| values(&w2)),
        adam.with_average(|_| values(&w))
    );

    // Without an average nothing of it is written: the runs that keep
    // none (the autoencoder, the goal run) save what they saved before.
    let (vs3, w3) = make();
    let mut plain = Adam::new(&vs3, 0.1, &[]);
    step_on(&mut plain, &w3, &c);
    assert!(
        plain
            .state()
            .iter()
            .all(|(n, _)| !n.contains("avg") && !n.contains("live"))
    );
    assert_eq!(plain.with_average(|_| values(&w3)), values(&w3));
}

#[test]
fn a_weights_average_out_of_range_is_refused_with_its_name() {
    let dir = tempfile::tempdir().unwrap();
    let enc = encoder_file(dir.path());
    for bad in [1.0, -0.5, f64::NAN] {
        let options = TrainOptions {
            average_decay: bad,
            ..quick(1, 32, 1e-3)
        };
        let err = train_actaim(
            &common::tiny_set(),
            &enc,
            &dir.path().join("bad"),
            &options,
            Backbone::PointNet,
            DeviceChoice::Cpu,
        )
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
        assert!(
            err.contains("average decay must be in [0, 1)"),
            "{bad}: {err}"
        );
    }
}

#[test]
fn the_tch_encoder_and_the_workers_pure_rust_encoder_give_the_same_code() {
    let dir = tempfile::tempdir().unwrap();
    let bundle = encoder_file(dir.path());
    let (_vs, tch_enc) = load_encoder(&bundle, Device::Cpu).unwrap();
    let rust_enc = DepthEncoder::from_bytes(&std::fs::read(&bundle).unwrap()).unwrap();
    let input = rust_enc.description().input;
    let ds = Dataset::open_folder(common::tiny_shards(), input, LoaderConfig::default()).unwrap();
    let samples = ds.samples(Split::All, Labels::Any);
    let images: Vec<f32> = samples
        .iter()
        .take(6)
        .flat_map(|s| s.depth_after.iter().copied())
        .collect();
    let n = images.len() / (128 * 128);
    let from_rust = rust_enc.encode_normalized(&images, n).unwrap();
    let from_tch = tch_enc.forward(&Tensor::from_slice(&images).view([n as i64, 1, 128, 128]));
    let from_tch: Vec<Vec<f32>> = Vec::<Vec<f32>>::try_from(from_tch).unwrap();
    let mut worst = 0f32;
    for (a, b) in from_rust.iter().zip(&from_tch) {
        for (x, y) in a.iter().zip(b) {
            worst = worst.max((x - y).abs());
        }
    }
    assert!(worst < 1e-4, "max abs difference {worst}");
}

#[test]
fn a_corrupt_shard_is_skipped_with_a_warning_that_names_it() {
    let dir = tempfile::tempdir().unwrap();
    let src = actaim_shards::committed_shards(common::tiny_shards()).unwrap();
    let good = &src[0];
    std::fs::copy(good, dir.path().join("good.mcap")).unwrap();
    let bytes = std::fs::read(&src[1]).unwrap();
    std::fs::write(dir.path().join("cut.mcap"), &bytes[..bytes.len() / 2]).unwrap();
    std::fs::write(dir.path().join("junk.mcap"), b"not an mcap file at all").unwrap();
    let input = EncoderDescription::default_for(128, 128).unwrap().input;
    let (ds, logs) = capture(|| Dataset::open_folder(dir.path(), input, LoaderConfig::default()));
    let ds = ds.unwrap();
    let samples = ds.samples(Split::All, Labels::Any);
    let expected = actaim_shards::ShardReader::open(good)
        .unwrap()
        .interaction_count();
    assert!(
        samples.len() as u64 >= expected,
        "the good shard is read in full"
    );
    assert!(
        logs.contains("junk.mcap"),
        "warning names the junk shard: {logs}"
    );
}

/// Runs `f` with a tracing subscriber that records what it logs.
fn capture<T>(f: impl FnOnce() -> T) -> (T, String) {
    use std::sync::{Arc, Mutex};
    #[derive(Clone, Default)]
    struct Buf(Arc<Mutex<Vec<u8>>>);
    impl std::io::Write for Buf {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.0.lock().unwrap().extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }
    let buf = Buf::default();
    let writer = buf.clone();
    let subscriber = tracing_subscriber::fmt()
        .with_writer(move || writer.clone())
        .with_ansi(false)
        .finish();
    let out = tracing::subscriber::with_default(subscriber, f);
    let text = String::from_utf8(buf.0.lock().unwrap().clone()).unwrap();
    (out, text)
}
