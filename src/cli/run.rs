//! `actaim run`: the main job. A coordinator and local workers collect the
//! embedded campaign (bootstrap, the depth autoencoder trained and published
//! in between, adaptive rounds), the trainer learns ActAIM, its PointNet++
//! ablation, the Where2Act-style baseline and the goal-conditional
//! fine-tuning, the harness evaluates them all against random interaction
//! on the three test splits, and the report is written.
//!
//! Every stage writes its own folder of the run folder and is its own
//! subcommand (`collect`, `train ...`, `eval`, `report`); rerun, the job
//! resumes where it stopped: the campaign from its redb state, training
//! from its checkpoints, the evaluation from its outcomes file.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use actaim_coordinator::CampaignConfig;
use actaim_trainer::device::DeviceChoice;
use actaim_trainer::model::Backbone;
use actaim_trainer::train::{
    ModelRun, RunSummary, TrainOptions, train_autoencoder, train_goal, train_model,
};
use anyhow::Context;
use clap::Args;

use super::eval::{EvalArgs, OutcomesFile, ReportArgs, RunLayout, write_json};

#[derive(Args, Debug)]
pub struct RunArgs {
    /// Run folder (default: runs/default, or runs/seed-N with --seed N).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Campaign file (default: the embedded campaign of the main job,
    /// coordinator/campaigns/pipeline.toml).
    #[arg(long)]
    campaign: Option<PathBuf>,
    /// Local worker processes.
    #[arg(long, default_value_t = 2)]
    workers: usize,
    /// Autoencoder epochs.
    #[arg(long, default_value_t = TrainOptions::autoencoder().epochs)]
    ae_epochs: u32,
    /// Epochs of ActAIM, its PointNet++ ablation and the Where2Act-style
    /// baseline: one flag, so that the three compared models train on the
    /// same budget (the same samples, batch size and learning rate). The
    /// default was chosen on the validation split (README, Training).
    #[arg(long, default_value_t = TrainOptions::actaim().epochs)]
    epochs: u32,
    /// The last of those epochs, over which their learning rate falls
    /// linearly towards zero (0: constant; the same for the three).
    #[arg(long, default_value_t = TrainOptions::actaim().decay_epochs)]
    decay_epochs: u32,
    /// Decay per step of the moving average of their weights, which they
    /// publish (0: the last weights; the same for the three).
    #[arg(long, default_value_t = TrainOptions::actaim().average_decay)]
    average_decay: f64,
    /// Goal-conditional fine-tuning epochs.
    #[arg(long, default_value_t = TrainOptions::goal().epochs)]
    goal_epochs: u32,
    /// The evaluation (proposals, observations, seed).
    #[command(flatten)]
    eval: PipelineEval,
}

/// The evaluation's settings in the main job (every test observation by
/// default).
#[derive(Args, Debug)]
struct PipelineEval {
    /// Proposals per observation and method (Table I).
    #[arg(long, default_value_t = 100)]
    proposals: usize,
    /// Proposals per observation, goal and method (Table II).
    #[arg(long, default_value_t = 50)]
    goal_proposals: usize,
    /// At most this many observations per split and category (0: all).
    #[arg(long, default_value_t = 0)]
    per_category: usize,
    /// Seeds the whole job: the campaign (in place of its file's seed),
    /// training and evaluation. Without it: the campaign's seed, and the
    /// run folder runs/default.
    #[arg(long)]
    seed: Option<u64>,
    #[command(flatten)]
    proposal: super::eval::ProposalArgs,
}

/// Seconds spent per stage, summed over every invocation (`stages.json`).
struct Stages {
    path: PathBuf,
    seconds: Vec<(String, f64)>,
}

impl Stages {
    fn open(path: PathBuf) -> Self {
        let seconds = std::fs::read_to_string(&path)
            .ok()
            .and_then(|s| serde_json::from_str(&s).ok())
            .unwrap_or_default();
        Self { path, seconds }
    }

    fn time<T>(&mut self, name: &str, f: impl FnOnce() -> anyhow::Result<T>) -> anyhow::Result<T> {
        let start = Instant::now();
        tracing::info!(stage = name, "stage starts");
        let result = f();
        let s = start.elapsed().as_secs_f64();
        match self.seconds.iter_mut().find(|(n, _)| n == name) {
            Some((_, total)) => *total += s,
            None => self.seconds.push((name.to_string(), s)),
        }
        write_json(&self.path, &self.seconds)?;
        println!("stage {name}: {s:.0} s");
        result
    }

    /// Forgets `name`'s seconds: its earlier result was discarded (an
    /// evaluation of other settings or checkpoints), so the time of the
    /// one that replaces it is the stage's, not the sum of both.
    fn restart(&mut self, name: &str) {
        self.seconds.retain(|(n, _)| n != name);
    }

    #[cfg(test)]
    fn seconds(&self, name: &str) -> Option<f64> {
        self.seconds
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, s)| *s)
    }
}

fn options(base: TrainOptions, epochs: u32, seed: u64) -> TrainOptions {
    TrainOptions {
        epochs,
        seed,
        ..base
    }
}

fn after_training(s: &RunSummary) -> anyhow::Result<()> {
    let png = super::train::plot_curves(s)?;
    super::train::print_summary(s, &png);
    Ok(())
}

/// Trains the autoencoder on the bootstrap shards and publishes it.
fn bootstrap_encoder(
    layout: &RunLayout,
    a: &RunArgs,
    seed: u64,
    shared: &actaim_coordinator::Shared,
) -> anyhow::Result<()> {
    let opts = options(TrainOptions::autoencoder(), a.ae_epochs, seed);
    // Exactly what the coordinator counted, promoted or not yet.
    let s = train_autoencoder(
        &super::store::committed_in(shared, "the bootstrap"),
        &layout.model_dir("autoencoder"),
        &opts,
        128,
        DeviceChoice::Cpu,
    )?;
    after_training(&s)?;
    let bytes =
        std::fs::read(&s.encoder).with_context(|| format!("reading {}", s.encoder.display()))?;
    let version = shared.lock().publish_encoder(bytes)?;
    println!("published the trained encoder as version {version}");
    Ok(())
}

pub fn run(a: RunArgs) -> anyhow::Result<()> {
    let out = a.out.clone().unwrap_or_else(|| match a.eval.seed {
        None => PathBuf::from("runs/default"),
        Some(n) => PathBuf::from(format!("runs/seed-{n}")),
    });
    let layout = RunLayout::new(&out);
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let mut config = match &a.campaign {
        Some(p) => CampaignConfig::from_toml_file(p)?,
        None => CampaignConfig::embedded_pipeline()?,
    };
    if let Some(seed) = a.eval.seed {
        config.seed = seed;
    }
    let seed = config.seed;
    if config.bootstrap_actions_per_task == 0 {
        anyhow::bail!(
            "campaign '{}' has no bootstrap (bootstrap_actions_per_task = 0): the main job trains its depth autoencoder on the bootstrap's interactions before the labeled rounds",
            config.name
        );
    }
    let campaign = config.name.clone();
    let mut stages = Stages::open(layout.stages());
    let total = Instant::now();

    let shards = stages.time("collect", || {
        let (s, shards) =
            super::collect::collect_campaign(config, &out, a.workers, None, |shared| {
                bootstrap_encoder(&layout, &a, seed, shared)
            })?;
        println!(
            "collected {} interactions ({} successes by the labels) over {} tasks into {shards} shards",
            s.actions_completed,
            s.successes,
            s.tasks.len(),
            shards = shards.entries().len()
        );
        Ok(shards)
    })?;
    let encoder = layout
        .model_dir("autoencoder")
        .join(actaim_trainer::train::ENCODER_FILE);
    for run in [
        ModelRun::ActAim(Backbone::PointNet),
        ModelRun::ActAim(Backbone::TriPlane),
        ModelRun::Where2Act,
    ] {
        stages.time(&format!("train {}", run.name()), || {
            let s = train_model(
                &shards,
                &encoder,
                &layout.model_dir(run.name()),
                &TrainOptions {
                    decay_epochs: a.decay_epochs,
                    average_decay: a.average_decay,
                    ..options(TrainOptions::actaim(), a.epochs, seed)
                },
                run,
                DeviceChoice::Cpu,
            )?;
            after_training(&s)
        })?;
    }
    stages.time("train goal", || {
        let opts = options(TrainOptions::goal(), a.goal_epochs, seed);
        let s = train_goal(
            &layout.checkpoint("actaim"),
            &shards,
            &layout.model_dir("goal"),
            &opts,
            DeviceChoice::Cpu,
        )?;
        after_training(&s)
    })?;
    let eval_args = EvalArgs {
        run: out.clone(),
        campaign: a.campaign.clone(),
        proposals: a.eval.proposals,
        goal_proposals: a.eval.goal_proposals,
        per_category: (a.eval.per_category > 0).then_some(a.eval.per_category),
        views: vec![2],
        seed,
        device: DeviceChoice::Cpu,
        proposal: a.eval.proposal,
    };
    let evaluated = outcomes_match(&layout, &eval_args)?;
    if !evaluated {
        stages.restart("eval");
    }
    stages.time("eval", || {
        if evaluated {
            println!("evaluation already done: {}", layout.outcomes().display());
            return Ok(());
        }
        super::eval::eval(&eval_args).map(|_| ())
    })?;
    let report = super::eval::report(&ReportArgs {
        run: out.clone(),
        campaign,
        shards: None,
        s3: super::store::S3Args::default(),
    })?;
    print_table(&out.join("metrics.json"))?;
    println!(
        "done in {:.0} s (this invocation); report {}",
        total.elapsed().as_secs_f64(),
        report.display()
    );
    Ok(())
}

/// Whether the outcomes file exists and was made with these settings from
/// exactly the checkpoints there now (a retrained model is re-evaluated).
fn outcomes_match(layout: &RunLayout, a: &EvalArgs) -> anyhow::Result<bool> {
    let Some(file) = std::fs::read_to_string(layout.outcomes())
        .ok()
        .and_then(|s| serde_json::from_str::<OutcomesFile>(&s).ok())
    else {
        return Ok(false);
    };
    Ok(file.config == a.config()? && file.checkpoints == super::eval::checkpoint_digests(layout)?)
}

/// Prints Table I's averages from metrics.json.
fn print_table(metrics: &Path) -> anyhow::Result<()> {
    let text = std::fs::read_to_string(metrics)
        .with_context(|| format!("reading {}", metrics.display()))?;
    let v: serde_json::Value = serde_json::from_str(&text)?;
    type Avg = BTreeMap<String, BTreeMap<String, BTreeMap<String, BTreeMap<String, f64>>>>;
    let table: Avg = serde_json::from_value(v["table1"].clone()).unwrap_or_default();
    let mut t = comfy_table::Table::new();
    t.load_preset(comfy_table::presets::UTF8_FULL_CONDENSED);
    let splits = ["unseen_states", "unseen_instances", "unseen_categories"];
    let mut header = vec!["method (ssr / eta / H, %)".to_string()];
    header.extend(splits.iter().map(|s| s.to_string()));
    t.set_header(header);
    for method in ["random", "where2act", "actaim_triplane", "actaim"] {
        let Some(m) = table.get(method) else { continue };
        let mut row = vec![method.to_string()];
        for split in splits {
            row.push(
                m.get(split)
                    .and_then(|s| s.get("avg"))
                    .map_or("-".into(), |x| {
                        let g = |k: &str| 100.0 * x.get(k).copied().unwrap_or(0.0);
                        format!("{:.1} / {:.1} / {:.1}", g("ssr"), g("eta"), g("entropy"))
                    }),
            );
        }
        t.add_row(row);
    }
    println!("{t}");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::Stages;

    #[test]
    fn a_resumed_stage_adds_up_and_a_restarted_one_starts_over() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("stages.json");
        let mut stages = Stages::open(path.clone());
        let pause = || {
            std::thread::sleep(std::time::Duration::from_millis(20));
            Ok(())
        };
        stages.time("eval", pause).unwrap();
        let first = stages.seconds("eval").unwrap();
        // Resumed (another invocation, the same file): the seconds add.
        let mut stages = Stages::open(path.clone());
        stages.time("eval", pause).unwrap();
        let both = stages.seconds("eval").unwrap();
        assert!(both >= first + 0.02, "{first} then {both}");
        // Restarted: the stage's time is the new run's alone.
        stages.restart("eval");
        stages.time("eval", || Ok(())).unwrap();
        let again = Stages::open(path).seconds("eval").unwrap();
        assert!(again < first, "{again} is not below {first}");
    }
}
