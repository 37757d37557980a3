//! `actaim bench train`: training samples per second of the autoencoder and
//! the ActAIM model on this machine, the autoencoder's step in eager PyTorch
//! in the same run (the ratio), and the data loader's rate against what a
//! training step consumes.

use std::path::Path;
use std::process::Command;
use std::sync::Arc;
use std::time::Instant;

use actaim_encoder::EncoderDescription;
use serde::Serialize;
use tch::nn::VarStore;
use tch::{Device, Kind, Tensor};

use crate::autoencoder::AutoEncoder;
use crate::data::{Dataset, Labels, LoaderConfig, Split};
use crate::error::{Error, Result};
use crate::model::{ActAim, Backbone, Inputs, ModelConfig};
use crate::optim::Adam;
use crate::train::{TrainOptions, codes};

/// The figures.
#[derive(Clone, Debug, Serialize)]
pub struct TrainBench {
    /// Autoencoder training samples/s (batch 16, 128x128).
    pub ae_samples_per_s: f64,
    /// ActAIM (tri-plane) training samples/s (batch 64, real batches drawn
    /// as training draws them).
    pub actaim_samples_per_s: f64,
    /// The same autoencoder step in eager PyTorch, samples/s.
    pub pytorch_ae_samples_per_s: f64,
    /// tch step time over PyTorch step time (<= 1.1: not slower).
    pub tch_vs_pytorch_ratio: f64,
    /// Samples/s the loader delivers (decode, shuffle, batch).
    pub loader_samples_per_s: f64,
    /// Loader rate over the faster training step's consumption.
    pub loader_headroom: f64,
    /// libtorch's intra-op threads.
    pub threads: i64,
}

const AE_BATCH: i64 = 16;
const ROUNDS: usize = 3;

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}
const STEPS: usize = 20;
const WARMUP: usize = 3;

fn ae_rate() -> Result<f64> {
    tch::manual_seed(0);
    let d = EncoderDescription::default_for(128, 128)?;
    let vs = VarStore::new(Device::Cpu);
    let ae = AutoEncoder::new(&vs.root(), &d)?;
    let mut adam = Adam::new(&vs, 1e-3, &[]);
    let x = Tensor::rand([AE_BATCH, 1, 128, 128], (Kind::Float, Device::Cpu));
    let mut start = Instant::now();
    for i in 0..WARMUP + STEPS {
        if i == WARMUP {
            start = Instant::now();
        }
        adam.zero_grad();
        let loss = ae.loss(&x);
        loss.backward();
        adam.step();
    }
    Ok(AE_BATCH as f64 * STEPS as f64 / start.elapsed().as_secs_f64())
}

fn actaim_rate(dataset: &Dataset) -> Result<f64> {
    tch::manual_seed(0);
    let batch = dataset
        .batches(0, Split::All, Labels::LabeledOnly)
        .next()
        .ok_or_else(|| Error::Data("no labeled batch to time".into()))?;
    let vs_enc = VarStore::new(Device::Cpu);
    let d = EncoderDescription::default_for(128, 128)?;
    let encoder = crate::autoencoder::Encoder::new(&vs_enc.root(), &d);
    let vs = VarStore::new(Device::Cpu);
    let model = ActAim::new(
        &vs.root(),
        ModelConfig {
            backbone: Backbone::default(),
            code_dim: 128,
            hidden: 64,
        },
    );
    let mut adam = Adam::new(&vs, 1e-4, &[]);
    let steps = STEPS / 2;
    let mut start = Instant::now();
    for i in 0..WARMUP + steps {
        if i == WARMUP {
            start = Instant::now();
        }
        let inputs = Inputs::of_batch(&batch, Device::Cpu);
        let (e0, e1) = codes(&encoder, &inputs);
        adam.zero_grad();
        let l = model.losses(&inputs, &e0, &e1, None, true);
        l.total.backward();
        adam.step();
    }
    Ok(batch.len() as f64 * steps as f64 / start.elapsed().as_secs_f64())
}

fn loader_rate(dataset: &Dataset) -> f64 {
    let start = Instant::now();
    let n: usize = dataset
        .batches(1, Split::All, Labels::Any)
        .map(|b| b.len())
        .sum();
    n as f64 / start.elapsed().as_secs_f64()
}

/// How the benches load: batches of 64, every task.
fn bench_loader() -> LoaderConfig {
    LoaderConfig {
        batch_size: 64,
        validation_every: 0,
        ..LoaderConfig::default()
    }
}

/// The loader over `shards` against the ActAIM training step on its own
/// batches, in one run: (loader samples/s, training samples/s).
///
/// # Errors
/// If the shards hold no labeled batch, or libtorch fails.
pub fn loader_against_step(shards: crate::data::Shards) -> Result<(f64, f64)> {
    let input = EncoderDescription::default_for(128, 128)?.input;
    let loader = Dataset::open(Arc::clone(&shards), input, bench_loader())?;
    // The step on batches as ActAIM's training draws them (several samples
    // of a task together).
    let training = Dataset::open(shards, input, TrainOptions::actaim().loader())?;
    Ok((loader_rate(&loader), actaim_rate(&training)?))
}

/// The venv python that libtorch came from (`.libtorch` -> `<root>/libtorch`,
/// python in `<root>/venv`).
fn torch_python(repo_root: &Path) -> Result<std::path::PathBuf> {
    let link = repo_root.join(".libtorch");
    let target = std::fs::canonicalize(&link)
        .map_err(|e| Error::Config(format!("{}: {e} (run scripts/torch-env)", link.display())))?;
    let python = target
        .parent()
        .map(|r| r.join("venv/bin/python"))
        .filter(|p| p.exists())
        .ok_or_else(|| Error::Config(format!("no venv python beside {}", target.display())))?;
    Ok(python)
}

fn pytorch_ae_rate(repo_root: &Path) -> Result<f64> {
    let python = torch_python(repo_root)?;
    let script = repo_root.join("trainer/bench/autoencoder_step.py");
    let out = Command::new(&python)
        .env("GLIBC_TUNABLES", crate::device::MALLOC_TUNABLES)
        .arg("-W")
        .arg("ignore")
        .arg(&script)
        .args([AE_BATCH.to_string(), STEPS.to_string(), WARMUP.to_string()])
        .output()
        .map_err(|e| Error::Config(format!("{}: {e}", python.display())))?;
    if !out.status.success() {
        return Err(Error::Config(format!(
            "{} failed: {}",
            script.display(),
            String::from_utf8_lossy(&out.stderr)
        )));
    }
    let line = String::from_utf8_lossy(&out.stdout);
    let v: serde_json::Value = serde_json::from_str(line.trim())?;
    v["samples_per_s"]
        .as_f64()
        .ok_or_else(|| Error::Config(format!("unexpected output: {line}")))
}

/// Runs every measurement on the shards under `shards` (for the loader and
/// real ActAIM batches); `repo_root` locates the PyTorch twin.
///
/// # Errors
/// If the shards cannot be read or PyTorch cannot be run.
pub fn run(shards: &Path, repo_root: &Path) -> Result<TrainBench> {
    let input = EncoderDescription::default_for(128, 128)?.input;
    let dataset = Dataset::open_folder(shards, input, bench_loader())?;
    let loader = loader_rate(&dataset);
    // Alternate the two a few times and compare medians: this machine's
    // speed drifts by ~10 % between runs of a few seconds.
    let (mut ours, mut theirs) = (Vec::new(), Vec::new());
    for _ in 0..ROUNDS {
        ours.push(ae_rate()?);
        theirs.push(pytorch_ae_rate(repo_root)?);
    }
    let ae = median(&mut ours);
    let torch_ae = median(&mut theirs);
    // The step on batches as ActAIM's training draws them (samples of a
    // task together): batches of 64 distinct tasks run the tri-plane
    // encoder 64 times and would time another workload.
    let training = Dataset::open_folder(shards, input, TrainOptions::actaim().loader())?;
    let actaim = actaim_rate(&training)?;
    Ok(TrainBench {
        ae_samples_per_s: ae,
        actaim_samples_per_s: actaim,
        pytorch_ae_samples_per_s: torch_ae,
        tch_vs_pytorch_ratio: torch_ae / ae,
        loader_samples_per_s: loader,
        loader_headroom: loader / ae.max(actaim),
        threads: i64::from(tch::get_num_threads()),
    })
}
