//! The training runs: the depth autoencoder, the ActAIM model and its
//! goal-conditional fine-tuning. Each run checkpoints after every epoch into
//! its output folder and, rerun with the same settings, resumes there; each
//! writes its loss curves (`losses.csv`) and returns a summary.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use actaim_encoder::{DepthEncoder, EncoderDescription};
use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};
use tch::nn::VarStore;
use tch::{Device, Kind, Tensor};

use crate::autoencoder::{AutoEncoder, ENCODER_PATH, Encoder};
use crate::checkpoint::Checkpoint;
use crate::data::{Batch, Dataset, Labels, LoaderConfig, Shards, Split};
use crate::device::DeviceChoice;
use crate::error::{Error, Result, io};
use crate::goal::GoalNet;
use crate::goal_cue::{CueHeads, cues, pairs};
use crate::model::{ActAim, Backbone, Inputs, ModelConfig, paths};
use crate::optim::Adam;
use crate::schedule::Schedule;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Settings shared by the runs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainOptions {
    /// Passes over the training tasks.
    pub epochs: u32,
    /// Adam's learning rate.
    pub lr: f64,
    /// Samples per batch.
    pub batch_size: usize,
    /// Seeds weights, shuffling and sampling.
    pub seed: u64,
    /// Every n-th task (sorted) is held out for validation; 0: none.
    pub validation_every: usize,
    /// Threads decoding shards.
    pub loader_threads: usize,
    /// Samples in the shuffle buffer.
    pub shuffle_buffer: usize,
    /// Samples of one task drawn together into a batch (1: no grouping).
    /// The tri-plane encoder runs once per distinct task of a batch, so a
    /// batch of 64 samples from 64 tasks costs ~8x one from 8 tasks.
    #[serde(default = "one")]
    pub samples_per_task: usize,
    /// The last epochs, over which the learning rate falls linearly
    /// towards zero (0: constant; see [`crate::schedule`]).
    #[serde(default)]
    pub decay_epochs: u32,
    /// Decay per step of the moving average of the weights that the run
    /// publishes and validates (0: the last weights; see
    /// [`crate::optim::Adam::averaging`]).
    #[serde(default)]
    pub average_decay: f64,
}

fn one() -> usize {
    1
}

impl TrainOptions {
    /// Defaults of the autoencoder run (public code: batch 16). Every
    /// run's epochs here are the main job's too (`actaim run` reads them),
    /// so `actaim train` alone trains what the job trains.
    pub fn autoencoder() -> Self {
        Self {
            epochs: 2,
            lr: 1e-3,
            batch_size: 16,
            seed: 0,
            validation_every: 10,
            loader_threads: 2,
            shuffle_buffer: 1024,
            samples_per_task: 4,
            decay_epochs: 0,
            average_decay: 0.0,
        }
    }

    /// Defaults of the ActAIM run, its tri-plane ablation's and the
    /// Where2Act-style baseline's (public code: batch 64 at 5e-5; our runs
    /// are hundreds of steps, not 400 epochs). The rate 1e-3 was chosen on
    /// the validation split over 5e-4, for the three models alike
    /// (README, Training); so were its four epochs, over 2, 3 and 8, and
    /// the published weights' moving average at 0.995 per step over the
    /// last weights (docs/results/tune/validation-avx2-average.md; over
    /// 1,168 steps its warm-up sets it, see [`crate::optim::Adam::averaging`]).
    pub fn actaim() -> Self {
        Self {
            epochs: 4,
            lr: 1e-3,
            batch_size: 64,
            samples_per_task: 8,
            average_decay: 0.995,
            ..Self::autoencoder()
        }
    }

    /// Defaults of the goal fine-tuning: ActAIM's, at the rate its one
    /// epoch was chosen at (5e-4). Swept again on the four-epoch models
    /// (2.5e-4 / 5e-4 / 1e-3), 1e-3 led by 0.3 points on validation, under
    /// the tie rule (docs/results/tune/validation-avx512-goal-lr.md).
    pub fn goal() -> Self {
        Self {
            epochs: 1,
            lr: 5e-4,
            average_decay: 0.0,
            ..Self::actaim()
        }
    }

    /// `Ok` if the weights' average is usable: a decay in [0, 1).
    ///
    /// # Errors
    /// [`Error::Config`] naming the setting.
    pub fn check(&self) -> Result<()> {
        if !(0.0..1.0).contains(&self.average_decay) {
            return Err(Error::Config(format!(
                "the weights' average decay must be in [0, 1), not {}",
                self.average_decay
            )));
        }
        Ok(())
    }

    /// The learning rate of each step.
    pub fn schedule(&self) -> Schedule {
        Schedule::new(self.lr, self.epochs, self.decay_epochs)
    }

    pub fn loader(&self) -> LoaderConfig {
        LoaderConfig {
            batch_size: self.batch_size,
            shuffle_buffer: self.shuffle_buffer,
            threads: self.loader_threads,
            validation_every: self.validation_every,
            seed: self.seed,
            drop_last: false,
            samples_per_task: self.samples_per_task,
        }
    }
}

/// One epoch's mean losses.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EpochLosses {
    /// 1-based.
    pub epoch: u32,
    /// Optimizer steps so far.
    pub step: i64,
    /// Mean training loss.
    pub train: f64,
    /// Mean validation loss (None without validation tasks).
    pub validation: Option<f64>,
    /// Named terms of the training loss.
    pub terms: Vec<(String, f64)>,
    /// Training samples per second this epoch.
    pub samples_per_s: f64,
    /// Training samples presented this epoch (the budget's unit).
    #[serde(default)]
    pub samples: u64,
    /// The learning rate of the epoch's last step (see [`crate::schedule`]).
    #[serde(default)]
    pub lr: f64,
    /// The machine the epoch ran on ([`crate::device::machine`]): the CPU's
    /// kernels decide the weights a seed gives, and a resumed run may
    /// train its epochs on different machines. Empty in older checkpoints.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub machine: String,
}

/// A run's progress, in the checkpoint's JSON.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunMeta {
    /// `autoencoder`, `actaim` or `goal`.
    pub kind: String,
    /// Its settings.
    pub options: TrainOptions,
    /// The model's sizes (ActAIM and goal runs).
    pub model: Option<ModelConfig>,
    /// The encoder's description.
    pub encoder: EncoderDescription,
    /// One row per finished epoch.
    pub history: Vec<EpochLosses>,
}

/// What a run did.
#[derive(Clone, Debug, Serialize)]
pub struct RunSummary {
    /// `autoencoder`, `actaim` or `goal`.
    pub kind: String,
    /// Epochs done (resumed ones included).
    pub epochs: u32,
    /// The last epoch's losses.
    pub last: Option<EpochLosses>,
    /// The checkpoint.
    pub checkpoint: PathBuf,
    /// The encoder bundle (autoencoder runs) or the one used.
    pub encoder: PathBuf,
    /// The loss curves.
    pub curves: PathBuf,
}

/// The encoder bundle's file name in a run folder.
pub const ENCODER_FILE: &str = "encoder.safetensors";

/// The loss-curve CSV a run named `run` writes in its folder
/// (`losses.csv` for the autoencoder, `<run>_losses.csv` for the others).
pub fn curves_file(run: &str) -> String {
    if run == "autoencoder" {
        "losses.csv".into()
    } else {
        format!("{run}_losses.csv")
    }
}

fn prepare_out(out: &Path) -> Result<()> {
    std::fs::create_dir_all(out).map_err(io(out))
}

fn progress(len: u64, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(len);
    if let Ok(style) = ProgressStyle::with_template(
        "{prefix} [{bar:30}] {pos}/{len} batches {elapsed_precise} {msg}",
    ) {
        pb.set_style(style.progress_chars("=> "));
    }
    pb.set_prefix(what.to_string());
    pb
}

fn write_curves(path: &Path, history: &[EpochLosses]) -> Result<()> {
    let mut csv = String::from("epoch,step,train,validation,samples_per_s");
    if let Some(first) = history.first() {
        for (name, _) in &first.terms {
            csv.push(',');
            csv.push_str(name);
        }
    }
    csv.push_str(",lr\n");
    for h in history {
        let validation = h.validation.map_or(String::new(), |v| format!("{v:.6}"));
        csv.push_str(&format!(
            "{},{},{:.6},{validation},{:.1}",
            h.epoch, h.step, h.train, h.samples_per_s
        ));
        for (_, v) in &h.terms {
            csv.push_str(&format!(",{v:.6}"));
        }
        csv.push_str(&format!(",{:e}\n", h.lr));
    }
    std::fs::write(path, csv).map_err(io(path))
}

/// Resumes `meta` from `ck` if it exists and matches, else starts it.
fn resume(ck: &Checkpoint, fresh: RunMeta, vs: &VarStore, adam: &mut Adam) -> Result<RunMeta> {
    if !ck.exists() {
        return Ok(fresh);
    }
    let stored: RunMeta = ck.read_meta()?;
    let same = stored.kind == fresh.kind
        && stored.model == fresh.model
        && stored.encoder == fresh.encoder
        && TrainOptions {
            epochs: fresh.options.epochs,
            ..stored.options.clone()
        } == fresh.options;
    if !same {
        return Err(Error::Checkpoint {
            path: ck.meta.display().to_string(),
            message:
                "it belongs to a run with other settings; use another --out or the same settings"
                    .into(),
        });
    }
    ck.load_into(vs, &[], Some(adam))?;
    tracing::info!(
        epochs = stored.history.len(),
        "resuming from the checkpoint"
    );
    Ok(RunMeta {
        options: fresh.options,
        ..stored
    })
}

/// The learning rate of batch `step` of `epoch`, the first epoch's length
/// taken from the run's history (a resumed run included).
fn rate(options: &TrainOptions, meta: &RunMeta, epoch: u32, step: u64) -> f64 {
    let first = meta.history.first().map(|h| h.step.max(0) as u64);
    options.schedule().lr(epoch, step, first)
}

/// Batches of a pass over every interaction (the progress bar's length;
/// a split or a label filter makes the pass shorter).
fn batches_estimate(dataset: &Dataset) -> u64 {
    dataset
        .interactions()
        .div_ceil(dataset.config().batch_size.max(1) as u64)
        .max(1)
}

/// Copies the encoder bundle `from` into the run folder `out` (so that a
/// run folder is self-contained); returns the copy.
fn copy_bundle(from: &Path, out: &Path) -> Result<PathBuf> {
    let to = out.join(ENCODER_FILE);
    if std::fs::canonicalize(from).ok() != std::fs::canonicalize(&to).ok() {
        std::fs::copy(from, &to).map_err(io(&to))?;
    }
    Ok(to)
}

/// Records a finished epoch: logs it, checkpoints, rewrites the curves.
fn finish_epoch(
    meta: &mut RunMeta,
    mut row: EpochLosses,
    ck: &Checkpoint,
    vs: &VarStore,
    adam: &Adam,
    curves: &Path,
) -> Result<()> {
    tracing::info!(
        run = %meta.kind,
        epoch = row.epoch,
        train = row.train,
        validation = row.validation,
        "epoch done"
    );
    row.machine = crate::device::machine();
    meta.history.push(row);
    ck.save(vs, Some(adam), meta)?;
    write_curves(curves, &meta.history)
}

fn summary(meta: RunMeta, ck: Checkpoint, encoder: PathBuf, curves: PathBuf) -> RunSummary {
    RunSummary {
        epochs: meta.history.len() as u32,
        last: meta.history.last().cloned(),
        kind: meta.kind,
        checkpoint: ck.tensors,
        encoder,
        curves,
    }
}

/// Trains E_D / D_D on every depth image of the shards (bootstrap ones
/// included) and writes the bundle the workers read, with the change unit
/// of its label threshold measured on the same shards.
///
/// # Errors
/// On unreadable data, a checkpoint of another run, or libtorch errors.
pub fn train_autoencoder(
    shards: &Shards,
    out: &Path,
    options: &TrainOptions,
    image_side: u32,
    device: DeviceChoice,
) -> Result<RunSummary> {
    prepare_out(out)?;
    let device = device.device()?;
    tch::manual_seed(options.seed as i64);
    let description = EncoderDescription::default_for(image_side, image_side)?;
    let dataset = Dataset::open(Arc::clone(shards), description.input, options.loader())?;
    let vs = VarStore::new(device);
    let ae = AutoEncoder::new(&vs.root(), &description)?;
    let mut adam = Adam::new(&vs, options.lr, &[]);
    let ck = Checkpoint::new(out, "autoencoder");
    let fresh = RunMeta {
        kind: "autoencoder".into(),
        options: options.clone(),
        model: None,
        encoder: description.clone(),
        history: Vec::new(),
    };
    let mut meta = resume(&ck, fresh, &vs, &mut adam)?;
    let curves = out.join(curves_file("autoencoder"));
    let bundle = out.join(ENCODER_FILE);
    for epoch in meta.history.len() as u32..options.epochs {
        let pb = progress(
            batches_estimate(&dataset),
            &format!("autoencoder {}/{}", epoch + 1, options.epochs),
        );
        let start = Instant::now();
        let (mut sum, mut n, mut samples) = (0.0, 0u64, 0u64);
        for batch in dataset.batches(u64::from(epoch), Split::Train, Labels::Any) {
            let images = images_of(&batch, device);
            adam.set_lr(rate(options, &meta, epoch, n));
            adam.zero_grad();
            let loss = ae.loss(&images);
            loss.backward();
            adam.step();
            sum += loss.double_value(&[]);
            n += 1;
            samples += images.size()[0] as u64;
            pb.inc(1);
            pb.set_message(format!("mse {:.5}", sum / n as f64));
        }
        pb.finish_and_clear();
        let validation = tch::no_grad(|| {
            mean_over(
                dataset.batches(u64::from(epoch), Split::Validation, Labels::Any),
                |b| ae.loss(&images_of(b, device)).double_value(&[]),
            )
        });
        let row = EpochLosses {
            epoch: epoch + 1,
            step: adam.step,
            train: if n > 0 { sum / n as f64 } else { f64::NAN },
            validation,
            terms: Vec::new(),
            samples_per_s: samples as f64 / start.elapsed().as_secs_f64().max(1e-9),
            samples,
            lr: adam.lr(),
            machine: String::new(),
        };
        finish_epoch(&mut meta, row, &ck, &vs, &adam, &curves)?;
        let note = format!("autoencoder epoch {} of {}", epoch + 1, options.epochs);
        let bytes = ae.encoder.to_bundle(&note)?;
        std::fs::write(&bundle, bytes).map_err(io(&bundle))?;
    }
    if !bundle.exists() {
        let bytes = ae.encoder.to_bundle("autoencoder")?;
        std::fs::write(&bundle, bytes).map_err(io(&bundle))?;
    }
    // Measured on the bundle the workers will load, in their arithmetic.
    crate::calibrate::calibrate_bundle(&bundle, shards)?;
    Ok(summary(meta, ck, bundle, curves))
}

/// The depth images of a batch: every image after and each task's before.
fn images_of(batch: &Batch, device: Device) -> Tensor {
    let inputs = Inputs::of_batch(batch, device);
    Tensor::cat(&[inputs.depth_after, inputs.depth_before], 0)
}

fn mean_over(
    batches: impl Iterator<Item = Batch>,
    mut f: impl FnMut(&Batch) -> f64,
) -> Option<f64> {
    let (mut sum, mut n) = (0.0, 0usize);
    for b in batches {
        sum += f(&b);
        n += 1;
    }
    (n > 0).then(|| sum / n as f64)
}

/// Loads an encoder bundle into a frozen tch encoder (its own VarStore).
///
/// # Errors
/// If the bundle is unreadable or does not match its description.
pub fn load_encoder(bundle: &Path, device: Device) -> Result<(VarStore, Encoder)> {
    let bytes = std::fs::read(bundle).map_err(io(bundle))?;
    let enc = DepthEncoder::from_bytes(&bytes)?;
    let vs = VarStore::new(device);
    let encoder = Encoder::new(&(vs.root() / ENCODER_PATH), enc.description());
    tch::no_grad(|| -> Result<()> {
        for (name, mut var) in vs.variables() {
            let key = name.trim_start_matches(&format!("{ENCODER_PATH}."));
            let t = enc.weights().get(key).ok_or_else(|| Error::Checkpoint {
                path: bundle.display().to_string(),
                message: format!("no tensor '{key}'"),
            })?;
            let shape: Vec<i64> = t.shape.iter().map(|&s| s as i64).collect();
            var.copy_(
                &Tensor::from_slice(&t.values)
                    .view(shape.as_slice())
                    .to_device(device),
            );
        }
        Ok(())
    })?;
    let mut vs = vs;
    vs.freeze();
    Ok((vs, encoder))
}

/// E_D codes of each sample's image before (`[B, code]`) and after.
pub fn codes(encoder: &Encoder, inputs: &Inputs) -> (Tensor, Tensor) {
    tch::no_grad(|| {
        let before = encoder
            .forward(&inputs.depth_before)
            .index_select(0, &inputs.task_index);
        let after = encoder.forward(&inputs.depth_after);
        (before, after)
    })
}

/// The frozen E_D's codes of every image seen so far: the depth after by
/// action id, the depth before by task. E_D does not change during a
/// run, so each image is encoded once, not once per epoch (the validation
/// pass reuses them too).
#[derive(Default)]
struct CodeCache {
    after: std::collections::HashMap<u64, Tensor>,
    before: std::collections::HashMap<String, Tensor>,
}

impl CodeCache {
    /// The codes before `[B, code]` and after `[B, code]` of `batch`.
    fn codes(&mut self, encoder: &Encoder, batch: &Batch, inputs: &Inputs) -> (Tensor, Tensor) {
        tch::no_grad(|| {
            encode_missing(
                &mut self.after,
                &batch.action_ids,
                &inputs.depth_after,
                encoder,
            );
            let tasks: Vec<String> = batch.tasks.iter().map(|t| t.task_id.clone()).collect();
            encode_missing(&mut self.before, &tasks, &inputs.depth_before, encoder);
            let after: Vec<&Tensor> = batch.action_ids.iter().map(|id| &self.after[id]).collect();
            let before: Vec<&Tensor> = tasks.iter().map(|t| &self.before[t]).collect();
            (
                Tensor::stack(&before, 0).index_select(0, &inputs.task_index),
                Tensor::stack(&after, 0),
            )
        })
    }
}

/// Encodes the images (rows of `images`, one per key) whose key `cache`
/// lacks, in one forward pass, and keeps each code under its key.
fn encode_missing<K: Clone + Eq + std::hash::Hash>(
    cache: &mut std::collections::HashMap<K, Tensor>,
    keys: &[K],
    images: &Tensor,
    encoder: &Encoder,
) {
    let missing: Vec<i64> = (0..keys.len())
        .filter(|&i| !cache.contains_key(&keys[i]))
        .map(|i| i as i64)
        .collect();
    if missing.is_empty() {
        return;
    }
    let idx = Tensor::from_slice(&missing).to_device(images.device());
    let codes = encoder.forward(&images.index_select(0, &idx));
    for (row, &i) in missing.iter().enumerate() {
        cache.insert(keys[i as usize].clone(), codes.get(row as i64));
    }
}

fn term_rows(terms: &[(&str, f64)], n: f64) -> Vec<(String, f64)> {
    terms
        .iter()
        .map(|(k, v)| ((*k).to_string(), v / n))
        .collect()
}

/// The codes a run's losses need: E_D's (cached) for ActAIM; none for the
/// Where2Act-style baseline, whose latent is its primitive's code.
fn run_codes(
    cache: &mut CodeCache,
    run: ModelRun,
    encoder: &Encoder,
    batch: &Batch,
    inputs: &Inputs,
) -> (Tensor, Tensor) {
    match run {
        ModelRun::ActAim(_) => cache.codes(encoder, batch, inputs),
        ModelRun::Where2Act => {
            let none = Tensor::zeros([0], (Kind::Float, inputs.depth_after.device()));
            (none.shallow_clone(), none)
        }
    }
}

/// Which model a run of [`train_model`] trains.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModelRun {
    /// ActAIM with this point-feature backbone, on the self-supervised labels.
    ActAim(Backbone),
    /// The Where2Act-style baseline: fixed primitive codes instead of the
    /// learned latent, ground-truth success labels (see [`crate::where2act`]).
    Where2Act,
}

impl ModelRun {
    /// The run's name: its checkpoint and curve files are named after it.
    pub fn name(self) -> &'static str {
        match self {
            ModelRun::ActAim(Backbone::PointNet) => "actaim",
            ModelRun::ActAim(Backbone::TriPlane) => "actaim_triplane",
            ModelRun::Where2Act => "where2act",
        }
    }

    fn backbone(self) -> Backbone {
        match self {
            ModelRun::ActAim(b) => b,
            // Where2Act's own network is PointNet++, and sharing ActAIM's
            // backbone keeps the comparison one of method, not features.
            ModelRun::Where2Act => Backbone::default(),
        }
    }

    fn labels(self) -> Labels {
        match self {
            ModelRun::ActAim(_) => Labels::LabeledOnly,
            ModelRun::Where2Act => Labels::GroundTruthSuccess,
        }
    }

    /// The latent of a batch: `None` (the CVAE's posterior) or the
    /// primitives' codes.
    fn latent(self, inputs: &Inputs) -> Option<Tensor> {
        match self {
            ModelRun::ActAim(_) => None,
            ModelRun::Where2Act => Some(crate::where2act::codes_of_actions(&inputs.actions)),
        }
    }
}

/// Trains the ActAIM model on the labeled interactions of the shards with a
/// frozen depth encoder.
///
/// # Errors
/// On unreadable data or encoder, a checkpoint of another run, or libtorch
/// errors.
pub fn train_actaim(
    shards: &Shards,
    encoder_bundle: &Path,
    out: &Path,
    options: &TrainOptions,
    backbone: Backbone,
    device: DeviceChoice,
) -> Result<RunSummary> {
    train_model(
        shards,
        encoder_bundle,
        out,
        options,
        ModelRun::ActAim(backbone),
        device,
    )
}

/// Trains the Where2Act-style baseline on the interactions ActAIM trains on,
/// with ground-truth success labels (the baseline only: see
/// [`Labels::GroundTruthSuccess`]); writes `<out>/where2act.safetensors`.
///
/// # Errors
/// As [`train_actaim`].
pub fn train_where2act(
    shards: &Shards,
    encoder_bundle: &Path,
    out: &Path,
    options: &TrainOptions,
    device: DeviceChoice,
) -> Result<RunSummary> {
    train_model(
        shards,
        encoder_bundle,
        out,
        options,
        ModelRun::Where2Act,
        device,
    )
}

/// The model runs' shared loop (see [`ModelRun`]).
///
/// # Errors
/// As [`train_actaim`].
pub fn train_model(
    shards: &Shards,
    encoder_bundle: &Path,
    out: &Path,
    options: &TrainOptions,
    run: ModelRun,
    device: DeviceChoice,
) -> Result<RunSummary> {
    options.check()?;
    prepare_out(out)?;
    let device = device.device()?;
    tch::manual_seed(options.seed as i64);
    let (_enc_vs, encoder) = load_encoder(encoder_bundle, device)?;
    let description = encoder.description().clone();
    let local_bundle = copy_bundle(encoder_bundle, out)?;
    let dataset = Dataset::open(Arc::clone(shards), description.input, options.loader())?;
    let config = ModelConfig {
        backbone: run.backbone(),
        code_dim: description.code_dim as i64,
        hidden: 64,
    };
    let vs = VarStore::new(device);
    let model = ActAim::new(&vs.root(), config.clone());
    let mut adam = Adam::new(&vs, options.lr, &[paths::GOAL]).averaging(options.average_decay);
    let name = run.name();
    let labels = run.labels();
    let ck = Checkpoint::new(out, name);
    let fresh = RunMeta {
        kind: name.into(),
        options: options.clone(),
        model: Some(config),
        encoder: description,
        history: Vec::new(),
    };
    let mut meta = resume(&ck, fresh, &vs, &mut adam)?;
    let curves = out.join(curves_file(name));
    let estimate = batches_estimate(&dataset);
    let mut cache = CodeCache::default();
    for epoch in meta.history.len() as u32..options.epochs {
        let pb = progress(
            estimate,
            &format!("{name} {}/{}", epoch + 1, options.epochs),
        );
        let start = Instant::now();
        let (mut sum, mut n, mut samples) = (0.0, 0usize, 0usize);
        let mut terms = [
            ("q", 0.0),
            ("q_point", 0.0),
            ("policy", 0.0),
            ("kl", 0.0),
            ("recon", 0.0),
            ("accuracy", 0.0),
        ];
        for batch in dataset.batches(u64::from(epoch), Split::Train, labels) {
            let inputs = Inputs::of_batch(&batch, device);
            let (e0, e1) = run_codes(&mut cache, run, &encoder, &batch, &inputs);
            adam.set_lr(rate(options, &meta, epoch, n as u64));
            adam.zero_grad();
            let l = model.losses(&inputs, &e0, &e1, run.latent(&inputs), true);
            l.total.backward();
            adam.step();
            sum += l.total.double_value(&[]);
            n += 1;
            samples += batch.len();
            for (t, v) in terms
                .iter_mut()
                .zip([l.q, l.q_point, l.policy, l.kl, l.recon, l.accuracy])
            {
                t.1 += v;
            }
            pb.inc(1);
            pb.set_message(format!(
                "loss {:.4} (Q {:.3}, Qp {:.3}, pi {:.3}, kl {:.3}) acc {:.2}",
                sum / n as f64,
                terms[0].1 / n as f64,
                terms[1].1 / n as f64,
                terms[2].1 / n as f64,
                terms[3].1 / n as f64,
                terms[5].1 / n as f64
            ));
        }
        pb.finish_and_clear();
        if n == 0 {
            return Err(Error::Data(format!(
                "no labeled interaction in the training tasks of {}",
                shards.source()
            )));
        }
        // Validated and saved as published: the weights' average, if kept.
        adam.with_average(|adam| {
            let validation = tch::no_grad(|| {
                mean_over(
                    dataset.batches(u64::from(epoch), Split::Validation, labels),
                    |b| {
                        let inputs = Inputs::of_batch(b, device);
                        let (e0, e1) = run_codes(&mut cache, run, &encoder, b, &inputs);
                        model
                            .losses(&inputs, &e0, &e1, run.latent(&inputs), false)
                            .total
                            .double_value(&[])
                    },
                )
            });
            let row = EpochLosses {
                epoch: epoch + 1,
                step: adam.step,
                train: sum / n as f64,
                validation,
                terms: term_rows(&terms, n as f64),
                samples_per_s: samples as f64 / start.elapsed().as_secs_f64().max(1e-9),
                samples: samples as u64,
                lr: adam.lr(),
                machine: String::new(),
            };
            finish_epoch(&mut meta, row, &ck, &vs, adam, &curves)
        })?;
    }
    Ok(summary(meta, ck, local_bundle, curves))
}

/// A trained ActAIM model read back from its run folder.
pub struct LoadedModel {
    /// Its variables (the goal net's too, if fine-tuned).
    pub vs: VarStore,
    /// The model.
    pub model: ActAim,
    /// The goal-conditional mode net, if the checkpoint has one.
    pub goal: Option<GoalNet>,
    /// The goal-cue heads, if its goal run trained them.
    pub cue: Option<CueHeads>,
    /// Its frozen depth encoder.
    pub encoder: Encoder,
    /// Keeps the encoder's variables alive.
    pub encoder_vs: VarStore,
    /// The run's metadata.
    pub meta: RunMeta,
}

/// Loads the checkpoint file `checkpoint` (`<dir>/<name>.safetensors`) and
/// the encoder bundle beside it.
///
/// # Errors
/// If a file is missing or does not match.
pub fn load_model(checkpoint: &Path, device: DeviceChoice) -> Result<LoadedModel> {
    let device = device.device()?;
    let ck = Checkpoint::from_file(checkpoint)?;
    let meta: RunMeta = ck.read_meta()?;
    let config = meta.model.clone().ok_or_else(|| Error::Checkpoint {
        path: ck.meta.display().to_string(),
        message: "it is not an ActAIM model's checkpoint".into(),
    })?;
    let (encoder_vs, encoder) = load_encoder(&ck.dir().join(ENCODER_FILE), device)?;
    let vs = VarStore::new(device);
    let model = ActAim::new(&vs.root(), config.clone());
    let tensors = ck.read_tensors()?;
    let has = |prefix: &str| tensors.keys().any(|k| k.starts_with(&format!("{prefix}.")));
    let goal = has(paths::GOAL).then(|| GoalNet::new(&(vs.root() / paths::GOAL), config.code_dim));
    let cue = has(paths::CUE).then(|| CueHeads::new(&(vs.root() / paths::CUE), config.hidden));
    ck.load_into(&vs, &[], None)?;
    Ok(LoadedModel {
        vs,
        model,
        goal,
        cue,
        encoder,
        encoder_vs,
        meta,
    })
}

/// XORed into the goal run's seed for the cue heads' start and random
/// actions.
const CUE_SEED: u64 = 0x00c0_e5ee;

/// Fine-tunes a goal-conditional mode net z = f(E_D(D0), E_D(goal)) with the
/// rest of the model frozen, and beside it the goal-cue heads (see
/// [`crate::goal_cue`]); writes `<out>/goal.safetensors`.
///
/// # Errors
/// As [`train_actaim`].
pub fn train_goal(
    checkpoint: &Path,
    shards: &Shards,
    out: &Path,
    options: &TrainOptions,
    device_choice: DeviceChoice,
) -> Result<RunSummary> {
    prepare_out(out)?;
    let device = device_choice.device()?;
    let base_ck = Checkpoint::from_file(checkpoint)?;
    let base: RunMeta = base_ck.read_meta()?;
    let config = base.model.clone().ok_or_else(|| {
        Error::Config(format!(
            "{}: not an ActAIM model's checkpoint",
            checkpoint.display()
        ))
    })?;
    let vs = VarStore::new(device);
    // The cue heads first, from a seed of their own, so that everything
    // after them (the goal net's start, its batches' random draws) is what
    // it was before they were there.
    tch::manual_seed((options.seed ^ CUE_SEED) as i64);
    let cue = CueHeads::new(&(vs.root() / paths::CUE), config.hidden);
    tch::manual_seed(options.seed as i64);
    let (_enc_vs, encoder) = load_encoder(&base_ck.dir().join(ENCODER_FILE), device)?;
    let local_bundle = copy_bundle(&base_ck.dir().join(ENCODER_FILE), out)?;
    let model = ActAim::new(&vs.root(), config.clone());
    let goal = GoalNet::new(&(vs.root() / paths::GOAL), config.code_dim);
    // Everything but the goal net and the cue heads comes from the trained
    // model, frozen: no gradients are computed for it at all.
    let frozen = ["modes", "triplane", "pointnet", "q", "policy"];
    base_ck.load_into(&vs, &frozen, None)?;
    for (name, t) in vs.variables() {
        if frozen.iter().any(|f| name.starts_with(f)) {
            let _ = t.set_requires_grad(false);
        }
    }
    let nets = GoalNets {
        model: &model,
        goal: &goal,
        cue: Some(&cue),
        seed: options.seed ^ CUE_SEED,
    };
    let mut adam = Adam::new(&vs, options.lr, &frozen);
    let dataset = Dataset::open(Arc::clone(shards), base.encoder.input, options.loader())?;
    let ck = Checkpoint::new(out, "goal");
    let fresh = RunMeta {
        kind: "goal".into(),
        options: options.clone(),
        model: Some(config),
        encoder: base.encoder.clone(),
        history: Vec::new(),
    };
    let mut meta = resume(&ck, fresh, &vs, &mut adam)?;
    let curves = out.join(curves_file("goal"));
    for epoch in meta.history.len() as u32..options.epochs {
        let pb = progress(
            batches_estimate(&dataset),
            &format!("goal {}/{}", epoch + 1, options.epochs),
        );
        let start = Instant::now();
        let (mut sum, mut cue_sum, mut n, mut samples) = (0.0, 0.0, 0usize, 0usize);
        for batch in dataset.batches(u64::from(epoch), Split::Train, Labels::LabeledOnly) {
            adam.set_lr(rate(options, &meta, epoch, n as u64));
            adam.zero_grad();
            let key = (u64::from(epoch) << 32) | n as u64;
            let (l, cue_loss, rows) = goal_batch_losses(&batch, nets, &encoder, device, key, true);
            // Separate parameters and detached inputs: the cue heads'
            // gradients reach only them.
            (&l.total + &cue_loss).backward();
            adam.step();
            sum += l.total.double_value(&[]);
            cue_sum += cue_loss.double_value(&[]);
            n += 1;
            samples += rows;
            pb.inc(1);
            pb.set_message(format!(
                "loss {:.4} acc {:.2} cue {:.4}",
                sum / n as f64,
                l.accuracy,
                cue_sum / n as f64
            ));
        }
        pb.finish_and_clear();
        if n == 0 {
            return Err(Error::Data("no labeled interaction to fine-tune on".into()));
        }
        let held_out = goal_pass_loss(&dataset, Split::Validation, nets, &encoder, device);
        let mut terms = vec![("cue".to_string(), cue_sum / n as f64)];
        if let Some((_, c)) = held_out {
            terms.push(("cue_validation".to_string(), c));
        }
        let row = EpochLosses {
            epoch: epoch + 1,
            step: adam.step,
            train: sum / n as f64,
            validation: held_out.map(|(g, _)| g),
            terms,
            samples_per_s: samples as f64 / start.elapsed().as_secs_f64().max(1e-9),
            samples: samples as u64,
            lr: adam.lr(),
            machine: String::new(),
        };
        finish_epoch(&mut meta, row, &ck, &vs, &adam, &curves)?;
    }
    Ok(summary(meta, ck, local_bundle, curves))
}

/// What a goal run trains and reads: the frozen model, the goal net, the
/// cue heads and the seed of the heads' random actions.
#[derive(Clone, Copy)]
struct GoalNets<'a> {
    model: &'a ActAim,
    goal: &'a GoalNet,
    cue: Option<&'a CueHeads>,
    seed: u64,
}

/// The goal-conditional loss over the labeled interactions of `split`, in
/// epoch 0's order, so that every call sees the same batches and so the
/// same in-batch negatives: the goal run's validation curve, and a fixed
/// yardstick where the epochs' training means (other batches, other
/// negatives) are too noisy to compare. With it, the cue heads' loss on
/// the same batches. None if `split` is empty.
fn goal_pass_loss(
    dataset: &Dataset,
    split: Split,
    nets: GoalNets<'_>,
    encoder: &Encoder,
    device: Device,
) -> Option<(f64, f64)> {
    tch::no_grad(|| {
        let (mut goal, mut cue, mut n) = (0.0, 0.0, 0u64);
        for b in dataset.batches(0, split, Labels::LabeledOnly) {
            let (l, c, _) = goal_batch_losses(&b, nets, encoder, device, n, false);
            goal += l.total.double_value(&[]);
            cue += c.double_value(&[]);
            n += 1;
        }
        (n > 0).then(|| (goal / n as f64, cue / n as f64))
    })
}

/// One batch's goal-conditional losses, its negatives added, the cue
/// heads' loss on its hindsight pairs (random actions from `key`, the
/// batch's place in the run), and how many rows the goal losses saw.
fn goal_batch_losses(
    batch: &Batch,
    nets: GoalNets<'_>,
    encoder: &Encoder,
    device: Device,
    key: u64,
    train: bool,
) -> (crate::model::Losses, Tensor, usize) {
    let inputs = Inputs::of_batch(batch, device);
    let (e0, e1) = codes(encoder, &inputs);
    let (aug, e0a, goal_codes) = crate::goal::with_negatives(&inputs, &e0, &e1);
    let z = nets.goal.forward(&e0a, &goal_codes);
    let rows = aug.labels.size()[0] as usize;
    let losses = nets
        .model
        .losses(&aug, &e0a, &goal_codes, Some(z.shallow_clone()), train);
    // The batch's own rows come first in the augmented batch.
    let own = z.narrow(0, 0, batch.len() as i64).detach();
    let mut rng = ChaCha8Rng::seed_from_u64(nets.seed ^ key.wrapping_mul(0x9e37_79b9_7f4a_7c15));
    let cue = cue_batch_loss(batch, &inputs, nets, &own, &mut rng);
    (losses, cue, rows)
}

/// The cue heads' loss on a batch's hindsight pairs (0 without any, or
/// without the heads).
fn cue_batch_loss(
    batch: &Batch,
    inputs: &Inputs,
    nets: GoalNets<'_>,
    z: &Tensor,
    rng: &mut ChaCha8Rng,
) -> Tensor {
    let side = batch.depth_after.len() / batch.len().max(1);
    let changes: Vec<Vec<f32>> = (0..batch.len())
        .map(|i| {
            let task = &batch.tasks[batch.task_index[i] as usize];
            let after = &batch.depth_after[i * side..(i + 1) * side];
            after
                .iter()
                .zip(&task.depth_before)
                .map(|(a, b)| a - b)
                .collect()
        })
        .collect();
    let found = pairs(&changes, &batch.task_index, &batch.labels);
    let device = inputs.labels.device();
    let Some(heads) = nets.cue.filter(|_| !found.is_empty()) else {
        return Tensor::zeros([], (Kind::Float, device));
    };
    let cue: Vec<f32> = found
        .iter()
        .flat_map(|p| {
            let task = &batch.tasks[batch.task_index[p.action] as usize];
            let a = &batch.actions[p.action];
            let goal = &batch.depth_after[p.goal * side..(p.goal + 1) * side];
            cues(task, goal, &[[a[4], a[5], a[6]]])
        })
        .collect();
    let cue = Tensor::from_slice(&cue)
        .view([found.len() as i64, crate::goal_cue::CUE_DIM])
        .to_device(device);
    let points = inputs.actions.narrow(1, 4, 3);
    let vp = tch::no_grad(|| {
        nets.model
            .point_features(inputs, &inputs.task_index, &points)
    });
    heads
        .losses(&vp, z, &inputs.actions, &found, &cue, rng)
        .total
}

/// The goal-conditional loss of a fine-tuned model on `split` of `shards`,
/// held out as its goal run held out (see [`goal_pass_loss`]).
///
/// # Errors
/// If the model has no goal net, or the shards cannot be read.
pub fn goal_loss(loaded: &LoadedModel, shards: &Shards, split: Split) -> Result<Option<f64>> {
    Ok(goal_losses(loaded, shards, split)?.map(|(goal, _)| goal))
}

/// The goal-cue heads' loss on the hindsight pairs of `split` of `shards`,
/// in the same fixed order as [`goal_loss`].
///
/// # Errors
/// If the model has no goal net or no cue heads, or the shards cannot be
/// read.
pub fn goal_cue_loss(loaded: &LoadedModel, shards: &Shards, split: Split) -> Result<Option<f64>> {
    if loaded.cue.is_none() {
        return Err(Error::Config(
            "the checkpoint has no goal-cue heads: its goal run predates them".into(),
        ));
    }
    Ok(goal_losses(loaded, shards, split)?.map(|(_, cue)| cue))
}

/// Both of a fine-tuned model's goal losses, the goal net's and the cue
/// heads' (0 without heads).
fn goal_losses(loaded: &LoadedModel, shards: &Shards, split: Split) -> Result<Option<(f64, f64)>> {
    let goal = loaded.goal.as_ref().ok_or_else(|| {
        Error::Config("the checkpoint has no goal net: run `actaim train goal` first".into())
    })?;
    let device = loaded.vs.device();
    let dataset = Dataset::open(
        Arc::clone(shards),
        loaded.meta.encoder.input,
        loaded.meta.options.loader(),
    )?;
    let nets = GoalNets {
        model: &loaded.model,
        goal,
        cue: loaded.cue.as_ref(),
        seed: loaded.meta.options.seed ^ CUE_SEED,
    };
    Ok(goal_pass_loss(
        &dataset,
        split,
        nets,
        &loaded.encoder,
        device,
    ))
}
