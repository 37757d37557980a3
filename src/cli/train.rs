//! `actaim train autoencoder|actaim|where2act|goal`: the learner's runs over
//! committed shards, each resumable in its output folder, with progress
//! bars, loss curves (CSV and PNG) and a summary table at the end.

use std::path::{Path, PathBuf};

use actaim_proto::v1 as pb;
use actaim_trainer::device::DeviceChoice;
use actaim_trainer::model::Backbone;
use actaim_trainer::train::{
    RunSummary, TrainOptions, train_actaim, train_autoencoder, train_goal, train_where2act,
};
use anyhow::Context;
use clap::{Args, Subcommand};

use super::access::AccessArgs;
use super::store::ShardsArgs;

/// The runs.
#[derive(Subcommand, Debug)]
pub enum TrainCommand {
    /// The depth autoencoder E_D / D_D, on every depth image of the shards;
    /// writes OUT/encoder.safetensors and can publish it to a coordinator.
    Autoencoder(AutoencoderArgs),
    /// The ActAIM model on the labeled interactions, with a frozen encoder.
    Actaim(ActaimArgs),
    /// The Where2Act-style baseline (push and pull primitives, ground-truth
    /// success labels) on the same interactions.
    Where2act(ActaimArgs),
    /// Goal-conditional fine-tuning of a trained ActAIM model.
    Goal(GoalArgs),
    /// The trainer's part of a cluster campaign: wait for the bootstrap,
    /// train and publish the autoencoder, wait for the end, train ActAIM
    /// from the coordinator's committed list.
    Campaign(super::train_campaign::CampaignArgs),
}

/// Settings every run takes.
#[derive(Args, Debug, Clone)]
pub struct Common {
    /// Passes over the training tasks (default: the run's own).
    #[arg(long)]
    epochs: Option<u32>,
    /// Adam's learning rate (default: the run's own).
    #[arg(long)]
    lr: Option<f64>,
    /// The last epochs, over which the learning rate falls linearly towards
    /// zero (default: the run's own; 0: constant).
    #[arg(long)]
    decay_epochs: Option<u32>,
    /// Decay per step of the moving average of the weights the run
    /// publishes (default: the run's own; 0: the last weights).
    #[arg(long)]
    average_decay: Option<f64>,
    /// Samples per batch (default: the run's own).
    #[arg(long)]
    batch_size: Option<usize>,
    /// Seeds weights, shuffling and sampling.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// cpu, cuda or auto.
    #[arg(long, default_value = "cpu")]
    pub(super) device: DeviceChoice,
}

impl Common {
    pub(super) fn options(&self, mut base: TrainOptions) -> TrainOptions {
        if let Some(e) = self.epochs {
            base.epochs = e;
        }
        if let Some(lr) = self.lr {
            base.lr = lr;
        }
        if let Some(d) = self.decay_epochs {
            base.decay_epochs = d;
        }
        if let Some(d) = self.average_decay {
            base.average_decay = d;
        }
        if let Some(b) = self.batch_size {
            base.batch_size = b;
        }
        base.seed = self.seed;
        base
    }
}

/// `actaim train autoencoder`.
#[derive(Args, Debug)]
pub struct AutoencoderArgs {
    #[command(flatten)]
    shards: ShardsArgs,
    /// Run folder (checkpoint, curves, encoder bundle).
    #[arg(long)]
    out: PathBuf,
    /// Publish the trained encoder to this coordinator, e.g. http://127.0.0.1:50051.
    #[arg(long)]
    publish: Option<String>,
    #[command(flatten)]
    access: AccessArgs,
    #[command(flatten)]
    common: Common,
}

/// `actaim train actaim`.
#[derive(Args, Debug)]
pub struct ActaimArgs {
    #[command(flatten)]
    shards: ShardsArgs,
    /// The encoder bundle (an autoencoder run's encoder.safetensors).
    #[arg(long)]
    encoder: PathBuf,
    /// Run folder.
    #[arg(long)]
    out: PathBuf,
    /// The tri-plane ablation (the paper's backbone) instead of PointNet++
    /// point features; writes `actaim_triplane.safetensors` (not for
    /// `where2act`).
    #[arg(long)]
    triplane: bool,
    #[command(flatten)]
    access: AccessArgs,
    #[command(flatten)]
    common: Common,
}

/// `actaim train goal`.
#[derive(Args, Debug)]
pub struct GoalArgs {
    /// A trained model's checkpoint (`actaim.safetensors` of its run folder).
    #[arg(long)]
    checkpoint: PathBuf,
    #[command(flatten)]
    shards: ShardsArgs,
    /// Run folder.
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    access: AccessArgs,
    #[command(flatten)]
    common: Common,
}

/// Runs a training command.
pub fn run(c: TrainCommand) -> anyhow::Result<()> {
    let summary = match c {
        TrainCommand::Autoencoder(a) => {
            let options = a.common.options(TrainOptions::autoencoder());
            let shards = a.shards.set(&a.access)?;
            let s = train_autoencoder(&shards, &a.out, &options, 128, a.common.device)?;
            if let Some(url) = &a.publish {
                let version = publish(url, &a.access.access()?, &s.encoder)?;
                println!(
                    "published {} to {url} as encoder version {version}",
                    s.encoder.display()
                );
            }
            s
        }
        TrainCommand::Actaim(a) => {
            let options = a.common.options(TrainOptions::actaim());
            let backbone = if a.triplane {
                Backbone::TriPlane
            } else {
                Backbone::PointNet
            };
            train_actaim(
                &a.shards.set(&a.access)?,
                &a.encoder,
                &a.out,
                &options,
                backbone,
                a.common.device,
            )?
        }
        TrainCommand::Where2act(a) => {
            if a.triplane {
                anyhow::bail!(
                    "--triplane is an ActAIM ablation; the Where2Act baseline uses ActAIM's PointNet++ features"
                );
            }
            let options = a.common.options(TrainOptions::actaim());
            let shards = a.shards.set(&a.access)?;
            train_where2act(&shards, &a.encoder, &a.out, &options, a.common.device)?
        }
        TrainCommand::Campaign(a) => return super::train_campaign::run(&a),
        TrainCommand::Goal(a) => {
            let options = a.common.options(TrainOptions::goal());
            let shards = a.shards.set(&a.access)?;
            train_goal(&a.checkpoint, &shards, &a.out, &options, a.common.device)?
        }
    };
    let png = plot_curves(&summary)?;
    print_summary(&summary, &png);
    Ok(())
}

pub(super) fn plot_curves(s: &RunSummary) -> anyhow::Result<PathBuf> {
    let csv = std::fs::read_to_string(&s.curves)
        .with_context(|| format!("reading {}", s.curves.display()))?;
    let mut header = csv.lines().next().unwrap_or_default().split(',');
    let _ = header.next();
    let mut train = Vec::new();
    let mut validation = Vec::new();
    for line in csv.lines().skip(1) {
        let cols: Vec<&str> = line.split(',').collect();
        let (Some(e), Some(t)) = (cols.first(), cols.get(2)) else {
            continue;
        };
        let epoch: f64 = e.parse().unwrap_or(0.0);
        if let Ok(v) = t.parse() {
            train.push((epoch, v));
        }
        if let Some(Ok(v)) = cols.get(3).map(|x| x.parse()) {
            validation.push((epoch, v));
        }
    }
    let png = s.curves.with_extension("png");
    let mut series = vec![actaim_plots::Series {
        name: "train".into(),
        points: train,
    }];
    if !validation.is_empty() {
        series.push(actaim_plots::Series {
            name: "validation".into(),
            points: validation,
        });
    }
    actaim_plots::line_chart(&png, &format!("{} loss", s.kind), "epoch", "loss", &series)?;
    Ok(png)
}

pub(super) fn print_summary(s: &RunSummary, png: &Path) {
    let mut t = comfy_table::Table::new();
    t.load_preset(comfy_table::presets::UTF8_FULL_CONDENSED);
    t.set_header([
        "run",
        "epochs",
        "train loss",
        "validation loss",
        "samples / s",
    ]);
    let last = s.last.clone().unwrap_or_default();
    t.add_row([
        s.kind.clone(),
        s.epochs.to_string(),
        format!("{:.5}", last.train),
        last.validation.map_or("-".into(), |v| format!("{v:.5}")),
        format!("{:.0}", last.samples_per_s),
    ]);
    println!("{t}");
    for (name, v) in &last.terms {
        println!("  {name}: {v:.4}");
    }
    println!(
        "checkpoint {}\nencoder {}\ncurves {} and {}",
        s.checkpoint.display(),
        s.encoder.display(),
        s.curves.display(),
        png.display()
    );
}

/// Streams an encoder bundle to a coordinator; returns its version.
pub(super) fn publish(
    url: &str,
    access: &actaim_worker::client::Access,
    bundle: &Path,
) -> anyhow::Result<u32> {
    let bytes = std::fs::read(bundle).with_context(|| format!("reading {}", bundle.display()))?;
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    rt.block_on(async {
        let mut client = actaim_worker::client::connect(url, access)?;
        let chunks: Vec<pb::EncoderChunk> = bytes
            .chunks(1 << 20)
            .map(|c| pb::EncoderChunk {
                version: 0,
                data: c.to_vec(),
            })
            .collect();
        let r = client
            .publish_encoder(tokio_stream::iter(chunks))
            .await
            .map_err(actaim_worker::client::call_error)
            .with_context(|| format!("publishing to {url}"))?;
        anyhow::Ok(r.into_inner().version)
    })
}
