//! `actaim eval` and `actaim report`: the evaluation of a run folder's
//! trained models on the three test splits, and its report.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use actaim_coordinator::CampaignConfig;
use actaim_eval::harness::{EvalConfig, EvalResults, GOAL_REGION_M, Models, evaluate};
use actaim_eval::report::{ModelInfo, ReportInputs, write_report};
use actaim_objects::folder::FolderSelection;
use actaim_trainer::device::DeviceChoice;
use actaim_trainer::propose::ProposalSettings;
use actaim_trainer::train::{LoadedModel, load_model};
use anyhow::Context;
use clap::Args;
use serde::{Deserialize, Serialize};

/// Where a run folder keeps each stage's output.
pub struct RunLayout {
    /// The run folder.
    pub root: PathBuf,
}

impl RunLayout {
    pub fn new(root: &Path) -> Self {
        Self {
            root: root.to_path_buf(),
        }
    }
    pub fn shards(&self) -> PathBuf {
        self.root.join("shards")
    }
    /// A training run's folder: `autoencoder`, `actaim`, `actaim_triplane`,
    /// `where2act`, `goal`.
    pub fn model_dir(&self, name: &str) -> PathBuf {
        self.root.join(name)
    }
    /// A model's checkpoint file (the trainer's naming).
    pub fn checkpoint(&self, name: &str) -> PathBuf {
        actaim_trainer::checkpoint::Checkpoint::new(&self.model_dir(name), name).tensors
    }
    pub fn outcomes(&self) -> PathBuf {
        self.root.join("eval").join("outcomes.json")
    }
    pub fn stages(&self) -> PathBuf {
        self.root.join("stages.json")
    }
}

#[derive(Args, Debug, Clone)]
pub struct EvalArgs {
    /// Run folder: models are read from its actaim/, actaim_triplane/,
    /// where2act/ and goal/ folders (those present), outcomes written to
    /// eval/outcomes.json.
    #[arg(long, default_value = "runs/default")]
    pub run: PathBuf,
    /// The campaign file the run collected: when it collects over a folder
    /// of URDF objects (`tasks.urdf_dir`), the test observations are that
    /// folder's, split by its `[tasks.split]`; without it, or for a library
    /// campaign, the library's three test splits.
    #[arg(long)]
    pub campaign: Option<PathBuf>,
    /// Proposals per observation and method (Table I).
    #[arg(long, default_value_t = 100)]
    pub proposals: usize,
    /// Proposals per observation, goal and method (Table II; the main
    /// job's default too).
    #[arg(long, default_value_t = 50)]
    pub goal_proposals: usize,
    /// At most this many observations per split and category (default and
    /// 0: all).
    #[arg(long)]
    pub per_category: Option<usize>,
    /// Camera views of each (object, state).
    #[arg(long, value_delimiter = ',', default_value = "2")]
    pub views: Vec<u32>,
    /// Seeds every draw.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// cpu, cuda or auto.
    #[arg(long, default_value = "cpu")]
    pub device: DeviceChoice,
    #[command(flatten)]
    pub proposal: ProposalArgs,
}

/// How the models' proposals are drawn; the defaults were chosen on the
/// validation split (`actaim tune`; README, Evaluation).
#[derive(Args, Debug, Clone, Copy)]
pub struct ProposalArgs {
    /// The share of the visible points, best Q_p first, that each of
    /// ActAIM's proposals' point is drawn from (weighted by Q_p).
    #[arg(long, default_value_t = ProposalSettings::default().top_fraction)]
    pub top_fraction: f64,
    /// The standard deviation of ActAIM's prior latents (1: the prior).
    #[arg(long, default_value_t = ProposalSettings::default().latent_scale)]
    pub latent_scale: f32,
    /// Prior latents drawn per kept one, weighted by the mean Q_p of
    /// their top-fraction points (1: every drawn latent is kept).
    #[arg(long, default_value_t = ProposalSettings::default().latent_candidates)]
    pub latent_candidates: usize,
    /// (R, F) candidates per proposal, the best by the model's critic Q
    /// kept (1: the policy's own); the same for every model, Where2Act's
    /// included.
    #[arg(long, default_value_t = ProposalSettings::default().action_candidates)]
    pub action_candidates: usize,
    /// The top fraction of the Where2Act-style baseline.
    #[arg(long, default_value_t = ProposalSettings::where2act().top_fraction)]
    pub where2act_top_fraction: f64,
    /// The top fraction of ActAIM's goal model (Table II).
    #[arg(long, default_value_t = ProposalSettings::goal().top_fraction)]
    pub goal_top_fraction: f64,
    /// The goal model's proposals draw their points from the visible
    /// points whose surface the goal image shows moved by more than this
    /// many metres (0: from all of them).
    #[arg(long, default_value_t = GOAL_REGION_M)]
    pub goal_region_m: f32,
    /// The goal model's proposals from ActAIM's own heads, not from the
    /// goal-cue heads its goal run trained (Table II as before them).
    #[arg(long)]
    pub no_goal_cue: bool,
}

impl ProposalArgs {
    pub fn settings(&self) -> ProposalSettings {
        ProposalSettings {
            top_fraction: self.top_fraction,
            latent_scale: self.latent_scale,
            latent_candidates: self.latent_candidates,
            action_candidates: self.action_candidates,
        }
    }

    /// The goal model's: its own top fraction; its latent is the goal's,
    /// so the prior's settings do not apply.
    pub fn goal_settings(&self) -> ProposalSettings {
        ProposalSettings::goal().drawing(self.goal_top_fraction, self.action_candidates)
    }

    pub fn where2act_settings(&self) -> ProposalSettings {
        ProposalSettings::where2act().drawing(self.where2act_top_fraction, self.action_candidates)
    }
}

impl EvalArgs {
    pub fn config(&self) -> anyhow::Result<EvalConfig> {
        let objects = folder_of(self.campaign.as_deref())?;
        let mut c = EvalConfig {
            proposals: self.proposals,
            goal_proposals: self.goal_proposals,
            seed: self.seed,
            proposal: self.proposal.settings(),
            goal_proposal: self.proposal.goal_settings(),
            where2act_proposal: self.proposal.where2act_settings(),
            goal_region_m: self.proposal.goal_region_m,
            goal_cue: !self.proposal.no_goal_cue,
            ..EvalConfig::default()
        };
        c.selection.views = self.views.clone();
        c.selection.per_category = self.per_category;
        c.selection.seed = self.seed;
        c.selection.objects = objects;
        Ok(c)
    }
}

/// The folder objects and splits of the campaign file `campaign`, if it
/// collects over a folder (`None`: the library's).
pub fn folder_of(campaign: Option<&Path>) -> anyhow::Result<Option<FolderSelection>> {
    Ok(match campaign {
        Some(path) => CampaignConfig::from_toml_file(path)?.folder_selection(),
        None => None,
    })
}

/// What `eval/outcomes.json` holds: the settings, the checkpoints
/// evaluated (name -> SHA-256 of its weights) and every outcome.
#[derive(Serialize, Deserialize)]
pub struct OutcomesFile {
    pub config: EvalConfig,
    #[serde(default)]
    pub checkpoints: BTreeMap<String, String>,
    /// The machine the outcomes were made on (empty in older files): the
    /// proposals' networks run on libtorch's CPU kernels too.
    #[serde(default)]
    pub machine: String,
    pub results: EvalResults,
}

/// The models the evaluation reads, by their run folder's names.
pub const EVALUATED: [&str; 4] = ["actaim", "actaim_triplane", "where2act", "goal"];

/// The SHA-256 of each evaluated checkpoint present in the run folder:
/// the outcomes file is valid for exactly these weights.
pub fn checkpoint_digests(layout: &RunLayout) -> anyhow::Result<BTreeMap<String, String>> {
    let mut out = BTreeMap::new();
    for name in EVALUATED {
        let path = layout.checkpoint(name);
        if path.exists() {
            let bytes =
                std::fs::read(&path).with_context(|| format!("reading {}", path.display()))?;
            out.insert(name.to_string(), actaim_store::sha256_hex(&bytes));
        }
    }
    Ok(out)
}

/// Each trained model of the run folder: its digest and training budget.
fn model_infos(layout: &RunLayout, evaluated: &BTreeMap<String, String>) -> Vec<ModelInfo> {
    let mut out = Vec::new();
    for name in [
        "autoencoder",
        "actaim",
        "actaim_triplane",
        "where2act",
        "goal",
    ] {
        let ck = actaim_trainer::checkpoint::Checkpoint::new(&layout.model_dir(name), name);
        let Some(meta) = std::fs::read_to_string(&ck.meta)
            .ok()
            .and_then(|t| serde_json::from_str::<actaim_trainer::train::RunMeta>(&t).ok())
        else {
            continue;
        };
        let sha256 = std::fs::read(&ck.tensors)
            .map(|b| actaim_store::sha256_hex(&b))
            .unwrap_or_default();
        out.push(ModelInfo {
            name: name.to_string(),
            evaluated: evaluated.get(name).cloned(),
            epochs: meta.history.len() as u32,
            samples: meta.history.iter().map(|h| h.samples).sum(),
            steps: meta.history.last().map_or(0, |h| h.step),
            batch_size: meta.options.batch_size,
            lr: meta.options.lr,
            decay_epochs: meta.options.decay_epochs,
            average_decay: meta.options.average_decay,
            trained_on: actaim_eval::report::distinct(
                meta.history.iter().map(|h| h.machine.as_str()),
            ),
            sha256,
        });
    }
    out
}

pub fn load_if_present(path: &Path, device: DeviceChoice) -> anyhow::Result<Option<LoadedModel>> {
    if !path.exists() {
        tracing::warn!(checkpoint = %path.display(), "not trained; left out of the evaluation");
        return Ok(None);
    }
    Ok(Some(
        load_model(path, device).with_context(|| format!("loading {}", path.display()))?,
    ))
}

/// Evaluates the run folder's models; returns the outcomes file's path.
pub fn eval(a: &EvalArgs) -> anyhow::Result<PathBuf> {
    let layout = RunLayout::new(&a.run);
    let models = Models {
        actaim: load_if_present(&layout.checkpoint("actaim"), a.device)?,
        actaim_triplane: load_if_present(&layout.checkpoint("actaim_triplane"), a.device)?,
        where2act: load_if_present(&layout.checkpoint("where2act"), a.device)?,
        goal: load_if_present(&layout.checkpoint("goal"), a.device)?,
        without_random: false,
    };
    let config = a.config()?;
    let checkpoints = checkpoint_digests(&layout)?;
    let start = std::time::Instant::now();
    let results = evaluate(&models, &config)?;
    let path = layout.outcomes();
    write_json(
        &path,
        &OutcomesFile {
            config,
            checkpoints,
            machine: actaim_trainer::device::machine(),
            results,
        },
    )?;
    println!(
        "evaluated in {:.0} s; outcomes in {}",
        start.elapsed().as_secs_f64(),
        path.display()
    );
    Ok(path)
}

/// Writes `value` as JSON to `path` atomically (temporary file, rename).
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> anyhow::Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let tmp = path.with_extension("json.tmp");
    std::fs::write(&tmp, serde_json::to_vec_pretty(value)?)
        .with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

#[derive(Args, Debug, Clone)]
pub struct ReportArgs {
    /// Run folder (eval/outcomes.json, shards/, the training runs' curves).
    #[arg(long, default_value = "runs/default")]
    pub run: PathBuf,
    /// The campaign's name, for the report.
    #[arg(long, default_value = "pipeline")]
    pub campaign: String,
    /// Where the collection statistics read the shards from: a folder or
    /// store URL (default: the run folder's shards/).
    #[arg(long)]
    pub shards: Option<String>,
    #[command(flatten)]
    pub s3: super::store::S3Args,
}

/// Writes the run folder's report from its outcomes; returns report.md.
pub fn report(a: &ReportArgs) -> anyhow::Result<PathBuf> {
    let layout = RunLayout::new(&a.run);
    let path = layout.outcomes();
    let text = std::fs::read_to_string(&path).with_context(|| {
        format!(
            "reading {} (run `actaim eval --run {}` first)",
            path.display(),
            a.run.display()
        )
    })?;
    let outcomes: OutcomesFile =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
    let source = a
        .shards
        .clone()
        .unwrap_or_else(|| layout.shards().display().to_string());
    let shards = actaim_store::ShardSet::from_store(&source, &a.s3.options())
        .with_context(|| format!("listing the shards of {source}"))?;
    let collection = actaim_eval::collection::collection_stats(&shards, &a.campaign)?;
    let curves = [
        "autoencoder",
        "actaim",
        "actaim_triplane",
        "where2act",
        "goal",
    ]
    .into_iter()
    .map(|name| {
        let file = actaim_trainer::train::curves_file(name);
        (name.to_string(), layout.model_dir(name).join(file))
    })
    .filter(|(_, p)| p.exists())
    .collect();
    let stages: Vec<(String, f64)> = std::fs::read_to_string(layout.stages())
        .ok()
        .and_then(|s| serde_json::from_str(&s).ok())
        .unwrap_or_default();
    let inputs = ReportInputs {
        run_name: a
            .run
            .file_name()
            .map_or("run".into(), |n| n.to_string_lossy().into_owned()),
        table1_outcomes: outcomes.results.table1,
        table2_outcomes: outcomes.results.table2,
        collection,
        point_scores: outcomes.results.point_scores,
        curves,
        stages,
        machine: if outcomes.machine.is_empty() {
            actaim_trainer::device::machine()
        } else {
            outcomes.machine.clone()
        },
        models: model_infos(&layout, &outcomes.checkpoints),
        proposals: outcomes.config.proposals,
        seed: outcomes.config.seed,
        proposal_settings: outcomes.config.proposal_lines(),
    };
    let files = write_report(&a.run, &inputs)?;
    println!(
        "report {}\nmetrics {}\n{} figures under {}",
        files.report.display(),
        files.metrics.display(),
        files.figures.len(),
        a.run.join("figures").display()
    );
    Ok(files.report)
}
