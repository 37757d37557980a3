//! The run's report: `metrics.json` (the numbers), `report.md` (the paper's
//! tables next to the paper's own numbers, the collection statistics, how
//! the run was made) and PNG figures under `figures/`.

use crate::error::{Error, Result, io};
use crate::metrics::{self, AVG, METRIC_NAMES, Table1, Table2};
use crate::outcome::{
    CollectionStats, GoalOutcomes, GoalTask, ObservationOutcomes, PointScores, TEST_SPLITS,
};
use crate::paper;
use actaim_objects::{Category, Split};
use actaim_plots::{HeatmapOptions, LineOptions, Series};
use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Table I's rows, in the paper's order.
const TABLE1_ROWS: [&str; 4] = ["random", "where2act", "actaim_pn2", "actaim"];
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
    /// The machine it ran on, e.g. "2-core Xeon VM".
    pub machine: String,
    /// Proposals per observation.
    pub proposals: usize,
    /// The evaluation's seed.
    pub seed: u64,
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
/// ([`metrics::table2`]), `collection`, `proposals`, `seed`, `stages`
/// (name -> seconds), `run_name` and `machine`.
pub fn write_report(dir: &Path, inputs: &ReportInputs) -> Result<ReportFiles> {
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let t1 = metrics::table1(&inputs.table1_outcomes);
    let t2 = metrics::table2(&inputs.table2_outcomes);

    let metrics_path = dir.join("metrics.json");
    let json = metrics_json(inputs, &t1, &t2)?;
    write_atomic(&metrics_path, json.as_bytes())?;

    let figures_dir = dir.join("figures");
    std::fs::create_dir_all(&figures_dir).map_err(io(&figures_dir))?;
    let figs = figures(&figures_dir, inputs, &t1, &t2)?;

    let report_path = dir.join("report.md");
    let md = markdown(inputs, &t1, &t2, &figs);
    write_atomic(&report_path, md.as_bytes())?;

    Ok(ReportFiles {
        report: report_path,
        metrics: metrics_path,
        figures: figs.written.iter().map(|f| f.path.clone()).collect(),
    })
}

/// The content of metrics.json.
fn metrics_json(inputs: &ReportInputs, t1: &Table1, t2: &Table2) -> Result<String> {
    let json_err = |e: serde_json::Error| Error::Config(format!("metrics.json: {e}"));
    let mut stages = serde_json::Map::new();
    for (name, seconds) in &inputs.stages {
        let total = stages.get(name).and_then(|v| v.as_f64()).unwrap_or(0.0) + seconds;
        stages.insert(name.clone(), serde_json::json!(total));
    }
    let value = serde_json::json!({
        "run_name": inputs.run_name,
        "machine": inputs.machine,
        "table1": serde_json::to_value(t1).map_err(json_err)?,
        "table2": serde_json::to_value(t2).map_err(json_err)?,
        "collection": serde_json::to_value(&inputs.collection).map_err(json_err)?,
        "proposals": inputs.proposals,
        "seed": inputs.seed,
        "stages": stages,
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

/// One row of a markdown table: its label cells and its values (fractions).
type TableRow = (Vec<String>, Vec<Option<f64>>);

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
    for (i, (label, values)) in rows.iter().enumerate() {
        let section = sections
            .iter()
            .position(|&(start, end)| (start..end).contains(&i));
        let mut cells = label.clone();
        for (c, v) in values.iter().enumerate() {
            cells.push(match v {
                None => "-".to_string(),
                Some(v) => {
                    let is_best = section.and_then(|s| best[s][c]).is_some_and(|b| *v == b);
                    if is_best {
                        format!("**{}**", pct(*v))
                    } else {
                        pct(*v)
                    }
                }
            });
        }
        let _ = writeln!(md, "| {} |", cells.join(" | "));
    }
    md.push('\n');
}

// ---------------------------------------------------------------------------
// report.md
// ---------------------------------------------------------------------------

fn markdown(inputs: &ReportInputs, t1: &Table1, t2: &Table2, figs: &Figures) -> String {
    let mut md = String::new();
    let title = if inputs.run_name.is_empty() {
        "ActAIM evaluation".to_string()
    } else {
        format!("ActAIM evaluation: {}", inputs.run_name)
    };
    let _ = writeln!(md, "# {title}\n");
    how_it_was_made(&mut md, inputs);
    collection(&mut md, &inputs.collection);
    table1_section(&mut md, t1);
    table2_section(&mut md, t2);
    ratio_section(&mut md, t1);
    figures_section(&mut md, figs);
    md
}

fn how_it_was_made(md: &mut String, inputs: &ReportInputs) {
    let _ = writeln!(md, "## How it was made\n");
    let _ = writeln!(md, "- proposals per observation: {}", inputs.proposals);
    let _ = writeln!(md, "- seed: {}", inputs.seed);
    if !inputs.machine.is_empty() {
        let _ = writeln!(md, "- machine: {}", inputs.machine);
    }
    let observations: BTreeSet<_> = inputs
        .table1_outcomes
        .iter()
        .map(|o| {
            let k = &o.key;
            (k.split, k.category, k.object.clone(), k.state, k.view)
        })
        .collect();
    let _ = writeln!(
        md,
        "- Table I: {} observations, {} (method, observation) pairs; Table II: {} (method, goal) pairs",
        observations.len(),
        inputs.table1_outcomes.len(),
        inputs.table2_outcomes.len()
    );
    let _ = writeln!(
        md,
        "- a proposal succeeds when any DoF moves by at least 10 % of its range; its mode is the DoF that moved most and its direction (ground truth, used only here)\n"
    );
    if !inputs.stages.is_empty() {
        let total: f64 = inputs.stages.iter().map(|(_, s)| s).sum();
        let _ = writeln!(md, "| stage | seconds | share |");
        let _ = writeln!(md, "|---|---:|---:|");
        for (name, s) in &inputs.stages {
            let share = if total > 0.0 { s / total } else { 0.0 };
            let _ = writeln!(md, "| {name} | {s:.1} | {} % |", pct(share));
        }
        let _ = writeln!(md, "| **total** | **{total:.1}** | 100.0 % |\n");
    }
}

fn rate(successes: u64, tried: u64) -> String {
    if tried == 0 {
        "-".to_string()
    } else {
        format!("{} %", pct(successes as f64 / tried as f64))
    }
}

fn collection(md: &mut String, c: &CollectionStats) {
    let _ = writeln!(md, "## Collection\n");
    if !c.campaign.is_empty() {
        let _ = writeln!(md, "Campaign `{}`.\n", c.campaign);
    }
    let _ = writeln!(md, "| quantity | value |");
    let _ = writeln!(md, "|---|---:|");
    let _ = writeln!(md, "| tasks (object x state x view) | {} |", c.tasks);
    let _ = writeln!(md, "| committed shards | {} |", c.shards);
    let _ = writeln!(
        md,
        "| bootstrap interactions (unlabeled) | {} |",
        c.bootstrap
    );
    let _ = writeln!(
        md,
        "| random-round interactions / successes | {} / {} |",
        c.random_tried, c.random_successes
    );
    let _ = writeln!(
        md,
        "| random-round success rate | {} |",
        rate(c.random_successes, c.random_tried)
    );
    let _ = writeln!(
        md,
        "| adaptive-round interactions / successes | {} / {} |",
        c.adaptive_tried, c.adaptive_successes
    );
    let _ = writeln!(
        md,
        "| adaptive-round success rate | {} |",
        rate(c.adaptive_successes, c.adaptive_tried)
    );
    let _ = writeln!(
        md,
        "| labeled positives / labeled | {} / {} |",
        c.labeled_positive, c.labeled
    );
    let _ = writeln!(
        md,
        "| labeled positives share | {} |\n",
        rate(c.labeled_positive, c.labeled)
    );
}

fn metric_title(metric: &str) -> &'static str {
    match metric {
        "ssr" => "Sample success rate (ssr, %)",
        "eta" => "Weighted modes ratio (eta, %)",
        _ => "Weighted normalized entropy (H, %)",
    }
}

fn table1_section(md: &mut String, t1: &Table1) {
    let _ = writeln!(
        md,
        "## Table I: self-supervised affordance mode discovery\n"
    );
    let _ = writeln!(
        md,
        "Percent. Per category the mean over its observations; `avg` is the mean over the split's categories (each category weighs the same). Best per column in **bold**. Below each table, the paper's numbers for orientation (`-`: not in the paper, or no observation here).\n"
    );
    if t1.is_empty() {
        let _ = writeln!(md, "No Table I outcomes were recorded.\n");
        return;
    }
    let paper_t1 = paper::paper_table1();
    let methods = ordered_methods(&TABLE1_ROWS, t1.keys());
    for metric in METRIC_NAMES {
        let _ = writeln!(md, "### {}\n", metric_title(metric));
        for split in TEST_SPLITS {
            let _ = writeln!(md, "#### {}\n", split_title(split));
            let ours = table1_categories(t1, split);
            if ours.is_empty() {
                let _ = writeln!(md, "No observations on this split.\n");
                continue;
            }
            let columns = ordered_columns(&ours, true);
            let mut head = vec!["method".to_string()];
            head.extend(columns.iter().cloned());
            let rows: Vec<_> = methods
                .iter()
                .map(|m| {
                    let values = columns
                        .iter()
                        .map(|c| table1_value(t1, m, split, c, metric))
                        .collect();
                    (vec![m.clone()], values)
                })
                .collect();
            push_table(md, &head, &rows, &[(0, rows.len())]);

            let mut paper_names = ours.clone();
            paper_names.extend(
                paper::table1_columns(split)
                    .iter()
                    .filter(|c| **c != AVG)
                    .map(|c| c.to_string()),
            );
            let columns = ordered_columns(&paper_names, true);
            let mut head = vec!["paper".to_string()];
            head.extend(columns.iter().cloned());
            let rows: Vec<_> = TABLE1_ROWS
                .iter()
                .map(|m| {
                    let values = columns
                        .iter()
                        .map(|c| table1_value(&paper_t1, m, split, c, metric))
                        .collect();
                    (vec![m.to_string()], values)
                })
                .collect();
            push_table(md, &head, &rows, &[(0, rows.len())]);
        }
    }
}

fn table2_label(task: GoalTask, method: &str) -> String {
    match (task, method) {
        (GoalTask::DecDof, "where2act") => "where2act (push)".to_string(),
        (GoalTask::IncDof, "where2act") => "where2act (pull)".to_string(),
        _ => method.to_string(),
    }
}

fn table2_rows(
    table: &Table2,
    methods: &[String],
    split: Split,
    columns: &[String],
) -> (Vec<TableRow>, Vec<(usize, usize)>) {
    let mut rows = Vec::new();
    let mut sections = Vec::new();
    for task in GoalTask::ALL {
        let start = rows.len();
        for m in methods {
            let values = columns
                .iter()
                .map(|c| table2_value(table, m, task, split, c))
                .collect();
            rows.push((vec![task.name().to_string(), table2_label(task, m)], values));
        }
        sections.push((start, rows.len()));
    }
    (rows, sections)
}

fn table2_section(md: &mut String, t2: &Table2) {
    let _ = writeln!(md, "## Table II: goal-conditional success rate\n");
    let _ = writeln!(
        md,
        "Percent of proposals that reached the goal (the goal DoF moved the goal's way by at least 10 % of its range); per category the mean over its goals, `avg` the mean over categories. `dec_dof` is the common mode (Where2Act-Push), `inc_dof` the rare one (Where2Act-Pull). Best per task and column in **bold**. The paper's unseen-categories columns are named as in its caption (box, trash_can, safe).\n"
    );
    if t2.is_empty() {
        let _ = writeln!(md, "No Table II outcomes were recorded.\n");
        return;
    }
    let paper_t2 = paper::paper_table2();
    let methods = ordered_methods(&TABLE2_ROWS, t2.keys());
    let paper_methods: Vec<String> = TABLE2_ROWS.iter().map(|m| m.to_string()).collect();
    for split in TEST_SPLITS {
        let _ = writeln!(md, "#### {}\n", split_title(split));
        let ours = table2_categories(t2, split);
        if ours.is_empty() {
            let _ = writeln!(md, "No goals on this split.\n");
            continue;
        }
        let columns = ordered_columns(&ours, true);
        let mut head = vec!["task".to_string(), "method".to_string()];
        head.extend(columns.iter().cloned());
        let (rows, sections) = table2_rows(t2, &methods, split, &columns);
        push_table(md, &head, &rows, &sections);

        let mut paper_names = ours.clone();
        paper_names.extend(
            paper::table2_columns(split)
                .iter()
                .filter(|c| **c != AVG)
                .map(|c| c.to_string()),
        );
        let columns = ordered_columns(&paper_names, true);
        let mut head = vec!["paper task".to_string(), "method".to_string()];
        head.extend(columns.iter().cloned());
        let (rows, sections) = table2_rows(&paper_t2, &paper_methods, split, &columns);
        push_table(md, &head, &rows, &sections);
    }
}

fn ratio(t: &Table1, split: Split) -> Option<f64> {
    let actaim = table1_value(t, "actaim", split, AVG, "ssr")?;
    let random = table1_value(t, "random", split, AVG, "ssr")?;
    (random > 0.0).then(|| actaim / random)
}

fn ratio_section(md: &mut String, t1: &Table1) {
    let _ = writeln!(md, "## ActAIM vs random interaction\n");
    let _ = writeln!(
        md,
        "Ratio of ActAIM's average ssr to random interaction's, per split (the paper: 3.99, 3.05, 2.35).\n"
    );
    let _ = writeln!(md, "| split | ours | paper |");
    let _ = writeln!(md, "|---|---:|---:|");
    let paper_t1 = paper::paper_table1();
    for (i, split) in TEST_SPLITS.into_iter().enumerate() {
        let ours = ratio(t1, split).map_or("-".to_string(), |r| format!("{r:.2}"));
        let theirs = paper::SSR_RATIO_ACTAIM_RANDOM
            .get(i)
            .copied()
            .or_else(|| ratio(&paper_t1, split))
            .map_or("-".to_string(), |r| format!("{r:.2}"));
        let _ = writeln!(md, "| {} | {ours} | {theirs} |", split_title(split));
    }
    md.push('\n');
}

fn figures_section(md: &mut String, figs: &Figures) {
    let _ = writeln!(md, "## Figures\n");
    for f in &figs.written {
        let name = f
            .path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let _ = writeln!(md, "### {}\n", f.caption);
        let _ = writeln!(md, "![{}](figures/{name})\n", f.caption);
    }
    if !figs.notes.is_empty() {
        let _ = writeln!(md, "Not drawn:\n");
        for n in &figs.notes {
            let _ = writeln!(md, "- {n}");
        }
        md.push('\n');
    }
}

// ---------------------------------------------------------------------------
// Figures
// ---------------------------------------------------------------------------

struct Figure {
    path: PathBuf,
    caption: String,
}

#[derive(Default)]
struct Figures {
    written: Vec<Figure>,
    /// Figures skipped, and why.
    notes: Vec<String>,
}

impl Figures {
    fn add(
        &mut self,
        result: actaim_plots::Result<PathBuf>,
        path: &Path,
        caption: String,
    ) -> Result<()> {
        let path_out = result.map_err(|e| Error::Plot {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        self.written.push(Figure {
            path: path_out,
            caption,
        });
        Ok(())
    }
}

fn figures(dir: &Path, inputs: &ReportInputs, t1: &Table1, t2: &Table2) -> Result<Figures> {
    let mut figs = Figures::default();
    table1_figures(dir, t1, &mut figs)?;
    table2_figure(dir, t2, &mut figs)?;
    mode_pies(dir, &inputs.collection, &mut figs)?;
    point_score_figures(dir, &inputs.point_scores, &mut figs)?;
    curves_figure(dir, &inputs.curves, &mut figs)?;
    Ok(figs)
}

fn table1_figures(dir: &Path, t1: &Table1, figs: &mut Figures) -> Result<()> {
    if t1.is_empty() {
        figs.notes
            .push("Table I figures: no Table I outcomes".to_string());
        return Ok(());
    }
    let methods = ordered_methods(&TABLE1_ROWS, t1.keys());
    for split in TEST_SPLITS {
        let ours = table1_categories(t1, split);
        if ours.is_empty() {
            continue;
        }
        let columns = ordered_columns(&ours, true);
        let groups: Vec<String> = columns
            .iter()
            .map(|c| column_short(c).to_string())
            .collect();
        let series: Vec<(String, Vec<f64>)> = methods
            .iter()
            .filter(|m| t1.get(*m).is_some_and(|s| s.contains_key(split.name())))
            .map(|m| {
                let values = columns
                    .iter()
                    .map(|c| table1_value(t1, m, split, c, "ssr").unwrap_or(0.0))
                    .collect();
                (m.clone(), values)
            })
            .collect();
        let path = dir.join(format!("table1_{}.png", split.name()));
        let title = format!("Table I ssr: {}", split_title(split).to_lowercase());
        let result = actaim_plots::grouped_bars(&path, &title, "ssr", &groups, &series);
        figs.add(
            result,
            &path,
            format!("Table I, ssr per category: {}", split_title(split)),
        )?;
    }

    // All metrics, the avg column of each split.
    let mut groups = Vec::new();
    let mut keys = Vec::new();
    for split in TEST_SPLITS {
        if table1_categories(t1, split).is_empty() {
            continue;
        }
        for (metric, label) in METRIC_NAMES.iter().zip(["ssr", "eta", "H"]) {
            groups.push(format!("{label} {}", split_letter(split)));
            keys.push((split, *metric));
        }
    }
    let series: Vec<(String, Vec<f64>)> = methods
        .iter()
        .filter(|m| t1.contains_key(*m))
        .map(|m| {
            let values = keys
                .iter()
                .map(|(split, metric)| table1_value(t1, m, *split, AVG, metric).unwrap_or(0.0))
                .collect();
            (m.clone(), values)
        })
        .collect();
    if !groups.is_empty() && !series.is_empty() {
        let path = dir.join("table1_avg.png");
        let result = actaim_plots::grouped_bars(
            &path,
            "Table I averages (S states, I instances, C categories)",
            "fraction",
            &groups,
            &series,
        );
        figs.add(
            result,
            &path,
            "Table I, all metrics, split averages".to_string(),
        )?;
    }
    Ok(())
}

fn table2_figure(dir: &Path, t2: &Table2, figs: &mut Figures) -> Result<()> {
    if t2.is_empty() {
        figs.notes
            .push("table2.png: no Table II outcomes".to_string());
        return Ok(());
    }
    let methods = ordered_methods(&TABLE2_ROWS, t2.keys());
    let mut groups = Vec::new();
    let mut keys = Vec::new();
    for task in GoalTask::ALL {
        for split in TEST_SPLITS {
            let present = t2.values().any(|tasks| {
                tasks
                    .get(task.name())
                    .is_some_and(|s| s.contains_key(split.name()))
            });
            if present {
                let t = match task {
                    GoalTask::DecDof => "dec",
                    GoalTask::IncDof => "inc",
                };
                groups.push(format!("{t} {}", split_short(split)));
                keys.push((task, split));
            }
        }
    }
    let series: Vec<(String, Vec<f64>)> = methods
        .iter()
        .filter(|m| t2.contains_key(*m))
        .map(|m| {
            let values = keys
                .iter()
                .map(|(task, split)| table2_value(t2, m, *task, *split, AVG).unwrap_or(0.0))
                .collect();
            (m.clone(), values)
        })
        .collect();
    let path = dir.join("table2.png");
    let result = actaim_plots::grouped_bars(
        &path,
        "Table II: goal success rate (split averages)",
        "success rate",
        &groups,
        &series,
    );
    figs.add(
        result,
        &path,
        "Table II, goal success rate, split averages".to_string(),
    )
}

fn mode_pies(dir: &Path, c: &CollectionStats, figs: &mut Figures) -> Result<()> {
    for (name, what, modes) in [
        ("modes_random.png", "random rounds", &c.random_modes),
        ("modes_adaptive.png", "adaptive rounds", &c.adaptive_modes),
    ] {
        let slices: Vec<(String, f64)> = modes
            .iter()
            .filter(|(_, n)| **n > 0)
            .map(|(m, n)| (m.clone(), *n as f64))
            .collect();
        if slices.is_empty() {
            figs.notes.push(format!(
                "{name}: no successful interactions per mode in the {what}"
            ));
            continue;
        }
        let path = dir.join(name);
        let title = format!("Successful interactions per mode, {what}");
        let result = actaim_plots::pie(&path, &title, &slices);
        figs.add(
            result,
            &path,
            format!("Mode shares of the successes, {what}"),
        )?;
    }
    Ok(())
}

fn point_score_figures(dir: &Path, scores: &[PointScores], figs: &mut Figures) -> Result<()> {
    for (i, ps) in scores.iter().enumerate() {
        let name = format!("qp_{i}.png");
        if ps.points_2d.is_empty() || ps.points_2d.len() != ps.scores.len() {
            tracing::warn!(
                "point scores {} ({}): {} points, {} scores; not drawn",
                i,
                ps.name,
                ps.points_2d.len(),
                ps.scores.len()
            );
            figs.notes.push(format!(
                "{name} ({}): {} points but {} scores",
                ps.name,
                ps.points_2d.len(),
                ps.scores.len()
            ));
            continue;
        }
        // Image y points down: flip it so the figure is upright.
        let points: Vec<(f64, f64, f64)> = ps
            .points_2d
            .iter()
            .zip(&ps.scores)
            .map(|(&(x, y), &s)| (x, -y, s))
            .collect();
        let opts = HeatmapOptions {
            x_label: "image x (px)".into(),
            y_label: "-image y (px)".into(),
            score_label: "Q_p".into(),
            equal_aspect: true,
            ..HeatmapOptions::default()
        };
        let path = dir.join(&name);
        let title = format!("Point score Q_p: {}", ps.name);
        let result = actaim_plots::scatter_heatmap_with(&path, &title, &points, &opts);
        figs.add(result, &path, format!("Point score Q_p: {}", ps.name))?;
    }
    Ok(())
}

/// (epoch, train loss) from a losses CSV; `None` when it cannot be read.
fn read_curve(path: &Path) -> Option<Vec<(f64, f64)>> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) => {
            tracing::warn!("training curve {}: {e}; skipped", path.display());
            return None;
        }
    };
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next()?.split(',').map(str::trim).collect();
    let epoch = header.iter().position(|h| *h == "epoch");
    let train = header.iter().position(|h| *h == "train");
    let (Some(epoch), Some(train)) = (epoch, train) else {
        tracing::warn!(
            "training curve {}: no epoch/train columns; skipped",
            path.display()
        );
        return None;
    };
    let points: Vec<(f64, f64)> = lines
        .filter_map(|line| {
            let cells: Vec<&str> = line.split(',').map(str::trim).collect();
            let x = cells.get(epoch)?.parse::<f64>().ok()?;
            let y = cells.get(train)?.parse::<f64>().ok()?;
            (x.is_finite() && y.is_finite()).then_some((x, y))
        })
        .collect();
    if points.is_empty() {
        tracing::warn!("training curve {}: no rows; skipped", path.display());
        return None;
    }
    Some(points)
}

fn curves_figure(dir: &Path, curves: &[(String, PathBuf)], figs: &mut Figures) -> Result<()> {
    let mut series = Vec::new();
    let mut missing = Vec::new();
    for (run, path) in curves {
        match read_curve(path) {
            Some(points) => series.push(Series::new(run.clone(), points)),
            None => missing.push(format!("{run} ({})", path.display())),
        }
    }
    if !missing.is_empty() {
        figs.notes
            .push(format!("training curves not read: {}", missing.join(", ")));
    }
    if series.is_empty() {
        figs.notes
            .push("training_curves.png: no training curve".to_string());
        return Ok(());
    }
    let log_y = series.iter().all(|s| s.points.iter().all(|p| p.1 > 0.0));
    let opts = LineOptions {
        log_y,
        ..LineOptions::default()
    };
    let path = dir.join("training_curves.png");
    let result = actaim_plots::line_chart_with(
        &path,
        "Training loss",
        "epoch",
        if log_y {
            "train loss (log)"
        } else {
            "train loss"
        },
        &series,
        &opts,
    );
    figs.add(result, &path, "Training loss per run".to_string())
}
