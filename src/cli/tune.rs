//! `actaim tune`: the inference settings (how proposals are drawn from a
//! trained model) scored on the validation split — training objects seen
//! from camera views the campaign did not collect — so that they are
//! chosen without looking at the three test splits.

use std::collections::BTreeMap;
use std::path::PathBuf;

use actaim_eval::harness::{EvalConfig, GOAL_REGION_M, Models, evaluate_on};
use actaim_eval::metrics::{Metrics, goal_success_rate, table1};
use actaim_eval::outcome::{GoalOutcomes, GoalTask, ObservationKey};
use actaim_eval::testset::{TestSelection, test_observations};
use actaim_objects::Split;
use actaim_objects::folder::FolderSelection;
use actaim_trainer::device::DeviceChoice;
use actaim_trainer::propose::ProposalSettings;
use anyhow::Context;
use clap::Args;
use serde::{Deserialize, Serialize};

use super::eval::{RunLayout, load_if_present, write_json};

#[derive(Args, Debug, Clone)]
pub struct TuneArgs {
    /// Run folder: its actaim/, goal/ and where2act/ models are scored
    /// (Where2Act with each row's top fraction); the sweep is
    /// written to tune/validation.json and tune/validation.md.
    #[arg(long, default_value = "runs/default")]
    pub run: PathBuf,
    /// Which ActAIM model of the run to score: `actaim` or the tri-plane
    /// ablation `actaim_triplane` (whose sweep goes to
    /// tune/actaim_triplane/).
    #[arg(long, default_value = "actaim", value_parser = ["actaim", "actaim_triplane"])]
    pub model: String,
    /// The campaign file the run collected: for a campaign over a folder of
    /// URDF objects, the validation observations are that folder's
    /// training objects (default: the library's).
    #[arg(long)]
    pub campaign: Option<PathBuf>,
    /// Camera views of the training objects (the main job's campaign
    /// collects view 2 only).
    #[arg(long, value_delimiter = ',', default_value = "1,3")]
    pub views: Vec<u32>,
    /// Validation observations per category, drawn with the seed (0: all
    /// 162 x views).
    #[arg(long, default_value_t = 6)]
    pub per_category: usize,
    /// Top fractions to try.
    #[arg(long, value_delimiter = ',', default_value = "0.01,0.02,0.05,0.1,0.2")]
    pub top_fractions: Vec<f64>,
    /// Latent scales to try (each with every top fraction).
    #[arg(long, value_delimiter = ',', default_value = "0.5,0.75,1")]
    pub latent_scales: Vec<f32>,
    /// Prior latents drawn per kept one to try (each with every scale and
    /// top fraction; 1: every drawn latent is kept).
    #[arg(long, value_delimiter = ',', default_value = "1")]
    pub latent_candidates: Vec<usize>,
    /// (R, F) candidates per proposal, the best by the critic kept, to try
    /// (each with every other setting; 1: the policy's own). Where2Act's
    /// proposals use the row's value too.
    #[arg(long, value_delimiter = ',', default_value = "1")]
    pub action_candidates: Vec<usize>,
    /// Goal regions (m) of the goal model to try (each with every other
    /// setting; 0: off; see `actaim eval --goal-region-m`).
    #[arg(long, value_delimiter = ',', default_values_t = [GOAL_REGION_M])]
    pub goal_regions: Vec<f32>,
    /// Give the Where2Act-style baseline's goal proposals the goal region
    /// too (what it would gain from the goal image it does not see).
    #[arg(long)]
    pub where2act_goal_region: bool,
    /// The goal model's proposals from ActAIM's own heads, not from the
    /// goal-cue heads its goal run trained.
    #[arg(long)]
    pub no_goal_cue: bool,
    /// Proposals per observation (Table I).
    #[arg(long, default_value_t = 100)]
    pub proposals: usize,
    /// Proposals per observation and goal (Table II).
    #[arg(long, default_value_t = 50)]
    pub goal_proposals: usize,
    /// Seeds the draw of observations and every proposal.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

/// One setting's scores on the validation split (metrics as fractions,
/// goal successes in percent).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TuneRow {
    pub settings: ProposalSettings,
    /// The goal model's goal region (m; 0: none, as in rows from before
    /// it was there).
    #[serde(default)]
    pub goal_region_m: f32,
    /// Whether Where2Act's goal proposals had it too.
    #[serde(default)]
    pub where2act_goal_region: bool,
    /// Whether the goal model proposed from its goal-cue heads (false in
    /// rows from before them, which had none).
    #[serde(default)]
    pub goal_cue: bool,
    /// ActAIM's Table I averages (feasible modes).
    pub actaim: Metrics,
    /// ActAIM's ssr over random's.
    pub ratio: f64,
    /// The Where2Act-style baseline's Table I averages, when trained.
    pub where2act: Option<Metrics>,
    /// The goal model's mode-match success per task, `dec_dof` / `inc_dof`.
    pub goal: BTreeMap<String, f64>,
    /// The same, strict ("reaches the goal").
    pub goal_strict: BTreeMap<String, f64>,
    /// Where2Act's push (`dec_dof`) and pull (`inc_dof`), mode match.
    pub where2act_goal: BTreeMap<String, f64>,
}

/// What tune/validation.json holds. A later sweep on the same
/// observations with the same budget adds its settings to it (and skips
/// those scored already).
#[derive(Serialize, Deserialize)]
pub struct TuneFile {
    /// Proposals per observation (Table I) and per goal (Table II), and
    /// the seed.
    pub budget: (usize, usize, u64),
    /// The validation observations.
    pub observations: Vec<ObservationKey>,
    /// Random's Table I averages on them.
    pub random: Metrics,
    pub rows: Vec<TuneRow>,
}

/// The validation split's observations: training objects from `views`.
pub fn validation_observations(
    views: &[u32],
    per_category: usize,
    seed: u64,
    objects: Option<FolderSelection>,
) -> anyhow::Result<Vec<ObservationKey>> {
    let selection = TestSelection {
        views: views.to_vec(),
        per_category: Some(per_category),
        seed,
        objects,
    };
    Ok(test_observations(Split::Train, &selection)?)
}

fn average(
    outcomes: &[actaim_eval::outcome::ObservationOutcomes],
    method: &str,
) -> Option<Metrics> {
    table1(outcomes)
        .get(method)
        .and_then(|s| s.get(Split::Train.name()))
        .and_then(|c| c.get(actaim_eval::metrics::AVG))
        .copied()
}

/// Per task, the mean success of `method`'s goal proposals (percent).
fn goal_rates(goals: &[GoalOutcomes], method: &str, strict: bool) -> BTreeMap<String, f64> {
    let mut out = BTreeMap::new();
    for task in GoalTask::ALL {
        let rates: Vec<f64> = goals
            .iter()
            .filter(|g| g.task == task && g.method == method)
            .map(|g| {
                let hits = if strict {
                    g.reached_strict()
                } else {
                    g.reached.clone()
                };
                100.0 * goal_success_rate(&hits)
            })
            .collect();
        // No outcomes (no goal model in the run): no entry, shown as "-".
        if rates.is_empty() {
            continue;
        }
        let mean = rates.iter().sum::<f64>() / rates.len() as f64;
        out.insert(task.name().to_string(), mean);
    }
    out
}

/// Scores every setting of the grid; prints and writes the table.
pub fn tune(a: &TuneArgs) -> anyhow::Result<PathBuf> {
    let layout = RunLayout::new(&a.run);
    let actaim =
        load_if_present(&layout.checkpoint(&a.model), DeviceChoice::Cpu)?.with_context(|| {
            format!(
                "no {} model in {}: train it first",
                a.model,
                a.run.display()
            )
        })?;
    let goal = load_if_present(&layout.checkpoint("goal"), DeviceChoice::Cpu)?;
    let where2act = load_if_present(&layout.checkpoint("where2act"), DeviceChoice::Cpu)?;
    let objects = super::eval::folder_of(a.campaign.as_deref())?;
    let keys = validation_observations(&a.views, a.per_category, a.seed, objects.clone())?;
    anyhow::ensure!(
        !keys.is_empty(),
        "no validation observations for views {:?}",
        a.views
    );
    let dir = match a.model.as_str() {
        "actaim" => a.run.join("tune"),
        other => a.run.join("tune").join(other),
    };
    let json = dir.join("validation.json");
    let budget = (a.proposals, a.goal_proposals, a.seed);
    // The rows of an earlier sweep on the same observations and budget.
    let earlier = std::fs::read_to_string(&json)
        .ok()
        .and_then(|t| serde_json::from_str::<TuneFile>(&t).ok())
        .filter(|f| f.observations == keys && f.budget == budget);
    let base = EvalConfig {
        proposals: a.proposals,
        goal_proposals: a.goal_proposals,
        seed: a.seed,
        heatmaps: 0,
        selection: TestSelection {
            objects,
            ..TestSelection::default()
        },
        ..EvalConfig::default()
    };
    let random = match &earlier {
        Some(f) => f.random,
        None => {
            let r = evaluate_on(&Models::default(), &base, &keys)?;
            average(&r.table1, "random").unwrap_or_default()
        }
    };
    let models = Models {
        actaim: Some(actaim),
        goal,
        where2act,
        without_random: true,
        ..Models::default()
    };
    let mut file = TuneFile {
        budget,
        observations: keys,
        random,
        rows: earlier.map(|f| f.rows).unwrap_or_default(),
    };
    let mut grid = Vec::new();
    for &action_candidates in &a.action_candidates {
        for &latent_candidates in &a.latent_candidates {
            for &latent_scale in &a.latent_scales {
                for &top_fraction in &a.top_fractions {
                    for &goal_region_m in &a.goal_regions {
                        let settings = ProposalSettings {
                            top_fraction,
                            latent_scale,
                            latent_candidates,
                            action_candidates,
                        };
                        grid.push((settings, goal_region_m));
                    }
                }
            }
        }
    }
    let where2act_goal_region = a.where2act_goal_region;
    let goal_cue = !a.no_goal_cue;
    for (settings, goal_region_m) in grid {
        let ProposalSettings {
            top_fraction,
            latent_scale,
            latent_candidates,
            action_candidates,
        } = settings;
        settings.check().map_err(anyhow::Error::msg)?;
        if file.rows.iter().any(|r| {
            r.settings == settings
                && r.goal_region_m == goal_region_m
                && r.where2act_goal_region == where2act_goal_region
                && r.goal_cue == goal_cue
        }) {
            println!(
                "top fraction {top_fraction}, latent scale {latent_scale}, \
                 {latent_candidates} latent candidates, {action_candidates} action \
                 candidates, goal region {goal_region_m} m: scored already"
            );
            continue;
        }
        let config = EvalConfig {
            proposal: settings,
            // The goal model too: its columns are its scores at the row's
            // top fraction (its own default is chosen from them).
            goal_proposal: ProposalSettings::goal().drawing(top_fraction, action_candidates),
            // Where2Act is tuned alike: the row's top fraction and action
            // candidates.
            where2act_proposal: ProposalSettings::where2act()
                .drawing(top_fraction, action_candidates),
            goal_region_m,
            where2act_goal_region,
            goal_cue,
            ..base.clone()
        };
        let results = evaluate_on(&models, &config, &file.observations)?;
        let actaim = average(&results.table1, "actaim").unwrap_or_default();
        let row = TuneRow {
            settings,
            goal_region_m,
            where2act_goal_region,
            goal_cue,
            actaim,
            ratio: actaim.ssr / random.ssr.max(1e-9),
            where2act: average(&results.table1, "where2act"),
            goal: goal_rates(&results.table2, "actaim", false),
            goal_strict: goal_rates(&results.table2, "actaim", true),
            where2act_goal: goal_rates(&results.table2, "where2act", false),
        };
        tracing::info!(
            top_fraction,
            latent_scale,
            latent_candidates,
            action_candidates,
            ssr = actaim.ssr,
            ratio = row.ratio,
            "scored"
        );
        file.rows.push(row);
        file.rows.sort_by(|x, y| {
            let key = |r: &TuneRow| {
                (
                    r.settings.action_candidates as f64,
                    r.settings.latent_candidates as f64,
                    r.settings.latent_scale,
                    r.settings.top_fraction,
                    f64::from(r.goal_region_m),
                    f64::from(u8::from(r.where2act_goal_region)),
                    f64::from(u8::from(r.goal_cue)),
                )
            };
            key(x)
                .partial_cmp(&key(y))
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        // Written after every setting: an interrupted sweep resumes.
        write_json(&json, &file)?;
    }
    let table = markdown(&file);
    std::fs::write(dir.join("validation.md"), &table)
        .with_context(|| format!("writing {}", dir.join("validation.md").display()))?;
    println!("{table}\nwritten to {}", json.display());
    Ok(json)
}

/// The sweep as a markdown table.
fn markdown(file: &TuneFile) -> String {
    let views: std::collections::BTreeSet<u32> = file.observations.iter().map(|k| k.view).collect();
    let views: Vec<String> = views.iter().map(u32::to_string).collect();
    let mut s = format!(
        "Validation split: {} observations of training objects from view(s) {} (the main job \
         collects view 2 only). Random: ssr {:.1}, eta {:.1}, H {:.1}.\n\n\
         Percent; the goal columns are ActAIM's goal model (mode match, then strict) and \
         Where2Act's push / pull (mode match); the goal model and Where2Act draw with the \
         row's top fraction (the latent scale is ActAIM's prior's only).\n\n\
         | top fraction | latent scale | latent candidates | action candidates | goal region (m) | \
         ssr | eta | H | ssr / random | where2act ssr | goal dec | goal inc | strict dec | \
         strict inc | w2a push | w2a pull |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
        file.observations.len(),
        views.join(", "),
        100.0 * file.random.ssr,
        100.0 * file.random.eta,
        100.0 * file.random.entropy
    );
    for r in &file.rows {
        let g = |m: &BTreeMap<String, f64>, k: &str| {
            m.get(k).map_or("-".to_string(), |v| format!("{v:.1}"))
        };
        s.push_str(&format!(
            "| {} | {} | {} | {} | {}{}{} | {:.1} | {:.1} | {:.1} | {:.2} | {} | {} | {} | {} | {} | {} | {} |\n",
            r.settings.top_fraction,
            r.settings.latent_scale,
            r.settings.latent_candidates,
            r.settings.action_candidates,
            r.goal_region_m,
            if r.where2act_goal_region { " (Where2Act's too)" } else { "" },
            if r.goal_cue { ", goal cue" } else { "" },
            100.0 * r.actaim.ssr,
            100.0 * r.actaim.eta,
            100.0 * r.actaim.entropy,
            r.ratio,
            r.where2act
                .map_or("-".to_string(), |m| format!("{:.1}", 100.0 * m.ssr)),
            g(&r.goal, "dec_dof"),
            g(&r.goal, "inc_dof"),
            g(&r.goal_strict, "dec_dof"),
            g(&r.goal_strict, "inc_dof"),
            g(&r.where2act_goal, "dec_dof"),
            g(&r.where2act_goal, "inc_dof"),
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_validation_split_holds_training_objects_only_from_the_asked_views() {
        let keys = validation_observations(&[1, 3], 6, 0, None).unwrap();
        assert_eq!(keys.len(), 9 * 6);
        assert!(keys.iter().all(|k| k.split == Split::Train));
        assert!(keys.iter().all(|k| k.view == 1 || k.view == 3));
        assert_eq!(keys, validation_observations(&[1, 3], 6, 0, None).unwrap());
    }

    #[test]
    fn a_run_without_goal_or_where2act_models_shows_dashes_not_zeros() {
        let row = TuneRow {
            settings: ProposalSettings::default(),
            goal_region_m: 0.0,
            where2act_goal_region: false,
            goal_cue: false,
            actaim: Metrics::default(),
            ratio: 1.0,
            where2act: None,
            goal: goal_rates(&[], "actaim", false),
            goal_strict: goal_rates(&[], "actaim", true),
            where2act_goal: goal_rates(&[], "where2act", false),
        };
        assert!(row.goal.is_empty());
        let file = TuneFile {
            budget: (1, 1, 0),
            observations: Vec::new(),
            random: Metrics::default(),
            rows: vec![row],
        };
        let table = markdown(&file);
        let last = table.lines().last().unwrap_or_default();
        assert!(last.ends_with("| - | - | - | - | - | - | - |"), "{last}");
        assert!(!table.contains("-0.0"), "{table}");
    }
}
