//! The run's report: `metrics.json` (the numbers), `report.md` (the paper's
//! tables next to the paper's own numbers, the collection statistics, how
//! the run was made) and PNG figures under `figures/`.

use crate::error::{Error, Result, io};
use crate::metrics::{self, AVG, METRIC_NAMES, ModesDefinition, Table1, Table2};
use crate::outcome::{
    CollectionStats, GoalOutcomes, GoalTask, ObservationOutcomes, PointScores, TEST_SPLITS,
};
use crate::paper;
use crate::summary::{AVG_PAPER, BootstrapConfig, RoundSummary, Summary, summarize};
use actaim_objects::{Category, Split};
use actaim_plots::{HeatmapOptions, LineOptions, Series};
use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

mod figures;
mod markdown;

use figures::{Figures, figures};
use markdown::markdown;

/// Table I's rows, in the paper's order.
const TABLE1_ROWS: [&str; 4] = ["random", "where2act", "actaim_triplane", "actaim"];
/// The paper's Table I rows, by its names: its `actaim` is the tri-plane
/// model (our `actaim_triplane`), its `actaim_pn2` the PointNet++ ablation
/// (the backbone of our `actaim`).
const PAPER_TABLE1_ROWS: [&str; 4] = ["random", "where2act", "actaim_pn2", "actaim"];
/// Table II's rows within a task, in the paper's order.
const TABLE2_ROWS: [&str; 2] = ["where2act", "actaim"];

/// Everything the report is made from.
#[derive(Clone, Debug, Default)]
pub struct ReportInputs {
    /// The run's name (the report's title).
    pub run_name: String,
    /// Per method and observation, what each proposal did (Table I).
    pub table1_outcomes: Vec<ObservationOutcomes>,
    /// Per method and goal, whether each proposal reached it (Table II).
    pub table2_outcomes: Vec<GoalOutcomes>,
    /// The campaign's collection statistics.
    pub collection: CollectionStats,
    /// Point scores Q_p to draw as heatmaps (Fig. 4).
    pub point_scores: Vec<PointScores>,
    /// (run name, losses CSV with header `epoch,step,train,validation,...`).
    pub curves: Vec<(String, PathBuf)>,
    /// (stage name, seconds) of the pipeline.
    pub stages: Vec<(String, f64)>,
    /// The machine the evaluation ran on, e.g. "2 cores, AMD EPYC, AVX2".
    pub machine: String,
    /// The trained models: digests and training budgets.
    pub models: Vec<ModelInfo>,
    /// Proposals per observation.
    pub proposals: usize,
    /// The evaluation's seed.
    pub seed: u64,
    /// How each method's proposals were drawn, one line each (report.md
    /// only; see [`crate::harness::EvalConfig::proposal_lines`]).
    pub proposal_settings: Vec<String>,
}

/// A trained model, as the report names it.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct ModelInfo {
    /// Its run folder's name (`actaim`, `where2act`, ...).
    pub name: String,
    /// SHA-256 of its weights now.
    pub sha256: String,
    /// SHA-256 of the weights the outcomes were made with (None: not
    /// evaluated).
    pub evaluated: Option<String>,
    /// Epochs trained.
    pub epochs: u32,
    /// Training samples presented, over all epochs.
    pub samples: u64,
    /// Optimizer steps.
    pub steps: i64,
    /// Samples per batch.
    pub batch_size: usize,
    /// Adam's learning rate.
    pub lr: f64,
    /// The last epochs, over which the rate fell towards zero (0: constant;
    /// left out of metrics.json then, so constant runs' files stay as they
    /// were).
    #[serde(skip_serializing_if = "is_zero")]
    pub decay_epochs: u32,
    /// Decay per step of the moving average of the weights it published
    /// (0: its last weights; left out of metrics.json then, likewise).
    #[serde(skip_serializing_if = "is_zero_f64")]
    pub average_decay: f64,
    /// The machines its epochs ran on, each once, first epoch's first
    /// (empty for checkpoints older than the record).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub trained_on: Vec<String>,
}

/// Each non-empty string of `items` once, in first-seen order (the
/// machines of a model's epochs, or of all models).
pub fn distinct<'a>(items: impl Iterator<Item = &'a str>) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for s in items {
        if !s.is_empty() && !out.iter().any(|o| o == s) {
            out.push(s.to_string());
        }
    }
    out
}

fn is_zero(n: &u32) -> bool {
    *n == 0
}

fn is_zero_f64(x: &f64) -> bool {
    *x == 0.0
}

/// The files [`write_report`] wrote.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ReportFiles {
    /// `report.md`.
    pub report: PathBuf,
    /// `metrics.json`.
    pub metrics: PathBuf,
    /// The PNG figures, under `figures/`.
    pub figures: Vec<PathBuf>,
}

/// Writes `dir/metrics.json`, `dir/report.md` and the figures under
/// `dir/figures/` (created as needed). The JSON and markdown are written
/// atomically (a temporary file in `dir`, then renamed).
///
/// metrics.json holds `table1` ([`metrics::table1`]), `table2`
/// ([`metrics::table2`]), `intervals` ([`summarize`], seeded by the run's
/// seed), `models` (digests and budgets), `collection`,
/// `collection_rounds`, `proposals`, `seed` and `machine`: numbers only,
/// no timings or folder names, so that two runs with the same seed give
/// the same file byte for byte (stage times are in report.md and
/// stages.json).
pub fn write_report(dir: &Path, inputs: &ReportInputs) -> Result<ReportFiles> {
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let t1 = metrics::table1(&inputs.table1_outcomes);
    let t2 = metrics::table2(&inputs.table2_outcomes);
    let summary = summarize(
        &inputs.table1_outcomes,
        &inputs.table2_outcomes,
        &BootstrapConfig {
            seed: inputs.seed,
            ..BootstrapConfig::default()
        },
    );

    let rounds = crate::summary::rounds(
        &inputs.collection,
        &BootstrapConfig {
            seed: inputs.seed,
            ..BootstrapConfig::default()
        },
    );

    let metrics_path = dir.join("metrics.json");
    let json = metrics_json(inputs, &t1, &t2, &summary, &rounds)?;
    write_atomic(&metrics_path, json.as_bytes())?;

    let figures_dir = dir.join("figures");
    std::fs::create_dir_all(&figures_dir).map_err(io(&figures_dir))?;
    let figs = figures(&figures_dir, inputs, &t1, &t2, &rounds)?;

    let report_path = dir.join("report.md");
    let md = markdown(inputs, &t1, &t2, &summary, &rounds, &figs);
    write_atomic(&report_path, md.as_bytes())?;

    Ok(ReportFiles {
        report: report_path,
        metrics: metrics_path,
        figures: figs.written.iter().map(|f| f.path.clone()).collect(),
    })
}

/// The content of metrics.json.
fn metrics_json(
    inputs: &ReportInputs,
    t1: &Table1,
    t2: &Table2,
    summary: &Summary,
    rounds: &[RoundSummary],
) -> Result<String> {
    let json_err = |e: serde_json::Error| Error::Config(format!("metrics.json: {e}"));
    let value = serde_json::json!({
        "machine": inputs.machine,
        "table1": serde_json::to_value(t1).map_err(json_err)?,
        "table2": serde_json::to_value(t2).map_err(json_err)?,
        "intervals": serde_json::to_value(summary).map_err(json_err)?,
        "models": serde_json::to_value(&inputs.models).map_err(json_err)?,
        "collection": serde_json::to_value(&inputs.collection).map_err(json_err)?,
        "collection_rounds": serde_json::to_value(rounds).map_err(json_err)?,
        "proposals": inputs.proposals,
        "seed": inputs.seed,
    });
    let mut s = serde_json::to_string_pretty(&value).map_err(json_err)?;
    s.push('\n');
    Ok(s)
}

/// Writes `bytes` to a temporary file next to `path`, then renames it.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".to_string());
    let tmp = path.with_file_name(format!(".{name}.tmp.{}", std::process::id()));
    std::fs::write(&tmp, bytes).map_err(io(&tmp))?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io(path)(e)
    })
}

// ---------------------------------------------------------------------------
// Layout helpers
// ---------------------------------------------------------------------------

/// The split's heading, as in the paper.
fn split_title(split: Split) -> &'static str {
    match split {
        Split::Train => "Training set",
        Split::UnseenStates => "Unseen states of training objects",
        Split::UnseenInstances => "Unseen instances of training categories",
        Split::UnseenCategories => "Unseen categories",
    }
}

/// A one-letter split name for the labels of the all-metrics figure.
fn split_letter(split: Split) -> &'static str {
    match split {
        Split::Train => "T",
        Split::UnseenStates => "S",
        Split::UnseenInstances => "I",
        Split::UnseenCategories => "C",
    }
}

/// A short split name for figure labels.
fn split_short(split: Split) -> &'static str {
    match split {
        Split::Train => "train",
        Split::UnseenStates => "states",
        Split::UnseenInstances => "instances",
        Split::UnseenCategories => "categories",
    }
}

/// A short column label for figures.
fn column_short(column: &str) -> &str {
    match column {
        "storage_furniture" => "storage",
        "refrigerator" => "fridge",
        "kitchen_pot" => "pot",
        "trash_can" => "trash can",
        other => other,
    }
}

/// Category names ordered as [`Category::ALL`] (unknown names last,
/// alphabetically), then [`AVG`] if `with_avg`.
fn ordered_columns(names: &BTreeSet<String>, with_avg: bool) -> Vec<String> {
    let mut out: Vec<String> = Category::ALL
        .iter()
        .map(|c| c.name())
        .filter(|n| names.contains(*n))
        .map(str::to_string)
        .collect();
    for n in names {
        if n != AVG && !out.contains(n) {
            out.push(n.clone());
        }
    }
    if with_avg {
        out.push(AVG.to_string());
    }
    out
}

/// The categories of `split` with at least one observation in Table I.
fn table1_categories(t1: &Table1, split: Split) -> BTreeSet<String> {
    t1.values()
        .filter_map(|splits| splits.get(split.name()))
        .flat_map(|cats| cats.keys().filter(|k| *k != AVG).cloned())
        .collect()
}

/// The categories of `split` with at least one goal in Table II.
fn table2_categories(t2: &Table2, split: Split) -> BTreeSet<String> {
    t2.values()
        .flat_map(|tasks| tasks.values())
        .filter_map(|splits| splits.get(split.name()))
        .flat_map(|cats| cats.keys().filter(|k| *k != AVG).cloned())
        .collect()
}

/// Methods in `preferred` order, then any others present in `present`.
fn ordered_methods<'a>(
    preferred: &[&str],
    present: impl Iterator<Item = &'a String>,
) -> Vec<String> {
    let mut out: Vec<String> = preferred.iter().map(|m| m.to_string()).collect();
    for m in present {
        if !out.contains(m) {
            out.push(m.clone());
        }
    }
    out
}

fn table1_value(
    t1: &Table1,
    method: &str,
    split: Split,
    column: &str,
    metric: &str,
) -> Option<f64> {
    t1.get(method)?.get(split.name())?.get(column)?.get(metric)
}

fn table2_value(
    t2: &Table2,
    method: &str,
    task: GoalTask,
    split: Split,
    column: &str,
) -> Option<f64> {
    t2.get(method)?
        .get(task.name())?
        .get(split.name())?
        .get(column)
        .copied()
}

/// A fraction as percent with one decimal.
fn pct(v: f64) -> String {
    // `+ 0.0`: no "-0.0".
    format!("{:.1}", v * 100.0 + 0.0)
}

/// One row of a markdown table: its label cells, its values (fractions)
/// and their intervals where known.
type TableRow = (Vec<String>, Vec<Option<f64>>, Vec<Option<(f64, f64)>>);

/// A fraction as percent, with its interval when there is one.
fn pct_ci(v: f64, ci: Option<(f64, f64)>, bold: bool) -> String {
    let value = if bold {
        format!("**{}**", pct(v))
    } else {
        pct(v)
    };
    match ci {
        Some((lo, hi)) => format!("{value} [{}, {}]", pct(lo), pct(hi)),
        None => value,
    }
}

/// Appends a markdown table: `head` columns, then `rows` of (labels, values)
/// with values in percent, the best of each value column in bold within each
/// of `sections` (row index ranges `(start, end)`, end exclusive).
fn push_table(md: &mut String, head: &[String], rows: &[TableRow], sections: &[(usize, usize)]) {
    let _ = writeln!(md, "| {} |", head.join(" | "));
    let labels = rows.first().map_or(1, |r| r.0.len());
    let align: Vec<&str> = (0..head.len())
        .map(|i| if i < labels { "---" } else { "---:" })
        .collect();
    let _ = writeln!(md, "|{}|", align.join("|"));
    let columns = rows.first().map_or(0, |r| r.1.len());
    // best[section][column]
    let best: Vec<Vec<Option<f64>>> = sections
        .iter()
        .map(|&(start, end)| {
            (0..columns)
                .map(|c| {
                    rows[start..end]
                        .iter()
                        .filter_map(|r| r.1[c])
                        .fold(None, |acc: Option<f64>, v| {
                            Some(acc.map_or(v, |a| a.max(v)))
                        })
                })
                .collect()
        })
        .collect();
    for (i, (label, values, intervals)) in rows.iter().enumerate() {
        let section = sections
            .iter()
            .position(|&(start, end)| (start..end).contains(&i));
        let mut cells = label.clone();
        for (c, v) in values.iter().enumerate() {
            cells.push(match v {
                None => "-".to_string(),
                Some(v) => {
                    let is_best = section.and_then(|s| best[s][c]).is_some_and(|b| *v == b);
                    pct_ci(*v, intervals.get(c).copied().flatten(), is_best)
                }
            });
        }
        let _ = writeln!(md, "| {} |", cells.join(" | "));
    }
    md.push('\n');
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_rates_and_last_weights_stay_out_of_metrics_json() {
        let constant = serde_json::to_value(ModelInfo::default()).unwrap_or_default();
        assert!(constant.get("decay_epochs").is_none(), "{constant}");
        let falling = ModelInfo {
            decay_epochs: 1,
            ..ModelInfo::default()
        };
        let falling = serde_json::to_value(falling).unwrap_or_default();
        assert_eq!(falling["decay_epochs"], 1, "{falling}");
        assert!(constant.get("average_decay").is_none(), "{constant}");
        let averaged = ModelInfo {
            average_decay: 0.995,
            ..ModelInfo::default()
        };
        let averaged = serde_json::to_value(averaged).unwrap_or_default();
        assert_eq!(averaged["average_decay"], 0.995, "{averaged}");
    }
}
