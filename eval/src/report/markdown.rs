//! report.md: the tables in the paper's layout, beside the paper's numbers.

#[allow(clippy::wildcard_imports)]
use super::*;

pub(super) fn markdown(
    inputs: &ReportInputs,
    t1: &Table1,
    t2: &Table2,
    summary: &Summary,
    rounds: &[RoundSummary],
    figs: &Figures,
) -> String {
    let mut md = String::new();
    let title = if inputs.run_name.is_empty() {
        "ActAIM evaluation".to_string()
    } else {
        format!("ActAIM evaluation: {}", inputs.run_name)
    };
    let _ = writeln!(md, "# {title}\n");
    how_it_was_made(&mut md, inputs);
    collection(&mut md, &inputs.collection);
    rounds_section(&mut md, rounds);
    headline_section(&mut md, summary);
    table1_section(&mut md, t1, summary);
    table2_section(&mut md, t2, summary);
    ratio_section(&mut md, summary);
    figures_section(&mut md, figs);
    md
}

fn how_it_was_made(md: &mut String, inputs: &ReportInputs) {
    let _ = writeln!(md, "## How it was made\n");
    let _ = writeln!(md, "- proposals per observation: {}", inputs.proposals);
    let _ = writeln!(md, "- seed: {}", inputs.seed);
    for line in &inputs.proposal_settings {
        let _ = writeln!(md, "- {line}");
    }
    if !inputs.machine.is_empty() {
        let _ = writeln!(md, "- machine: {}", inputs.machine);
    }
    trained_on(md, inputs);
    let observations: BTreeSet<_> = inputs
        .table1_outcomes
        .iter()
        .map(|o| {
            let k = &o.key;
            (
                k.split,
                k.category.clone(),
                k.object.clone(),
                k.state,
                k.view,
            )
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
    if !inputs.models.is_empty() {
        let _ = writeln!(
            md,
            "| model | epochs | samples presented | steps | batch | lr | weights (SHA-256) | evaluated |"
        );
        let _ = writeln!(md, "|---|---:|---:|---:|---:|---:|---|---|");
        for m in &inputs.models {
            let evaluated = match &m.evaluated {
                None => "-".to_string(),
                Some(d) if *d == m.sha256 => "these weights".to_string(),
                Some(d) => format!("**other weights** ({}): rerun `actaim eval`", short(d)),
            };
            let mut lr = match m.decay_epochs {
                0 => format!("{}", m.lr),
                n => format!("{}, falling over the last {n} epochs", m.lr),
            };
            if m.average_decay > 0.0 {
                lr.push_str(&format!(
                    "; weights averaged at {} per step",
                    m.average_decay
                ));
            }
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} | {lr} | `{}` | {evaluated} |",
                m.name,
                m.epochs,
                m.samples,
                m.steps,
                m.batch_size,
                short(&m.sha256)
            );
        }
        md.push('\n');
    }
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

/// Where the models trained, when it is recorded and is not simply the
/// evaluation's machine: libtorch's CPU kernels decide the weights one
/// seed gives (README, Reproducible).
fn trained_on(md: &mut String, inputs: &ReportInputs) {
    let machines = super::distinct(
        inputs
            .models
            .iter()
            .flat_map(|m| &m.trained_on)
            .map(String::as_str),
    );
    match machines.as_slice() {
        [] => {}
        [one] if *one == inputs.machine => {
            let _ = writeln!(md, "- trained on: the same machine");
        }
        [one] => {
            let _ = writeln!(md, "- trained on: {one}");
        }
        _ => {
            for m in &inputs.models {
                if !m.trained_on.is_empty() {
                    let _ = writeln!(md, "- {} trained on: {}", m.name, m.trained_on.join("; "));
                }
            }
        }
    }
}

/// The first 12 hex digits of a digest.
fn short(digest: &str) -> &str {
    digest.get(..12).unwrap_or(digest)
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
        "| labeled positives share | {} |",
        rate(c.labeled_positive, c.labeled)
    );
    let a = &c.label_agreement;
    let _ = writeln!(
        md,
        "| labels against ground truth: true / false positives, false / true negatives | {} / {} / {} / {} |",
        a.true_positive, a.false_positive, a.false_negative, a.true_negative
    );
    let _ = writeln!(
        md,
        "| label precision / recall (a DoF moved >= 10 % of its range) | {} / {} |\n",
        rate(a.true_positive, a.true_positive + a.false_positive),
        rate(a.true_positive, a.true_positive + a.false_negative)
    );
}

fn rounds_section(md: &mut String, rounds: &[RoundSummary]) {
    if rounds.is_empty() {
        return;
    }
    let _ = writeln!(md, "### Random against adaptive collection, per task\n");
    let _ = writeln!(
        md,
        "Each labeled round gives every task the same number of interactions: round 0 eps-random, the later ones sampled from the task's GMM. Per task (ground truth), then the mean over tasks with its 95 % bootstrap interval over tasks: the success rate, the distinct feasible modes reached, their share of the task's feasible modes, and the entropy of the successes' modes over ln(feasible modes). The last column: of all successes, the share on a DoF other than the first.\n"
    );
    let _ = writeln!(
        md,
        "| round | tasks | interactions | success rate % | distinct modes | mode coverage % | normalized entropy % | other-DoF share % |"
    );
    let _ = writeln!(md, "|---|---:|---:|---:|---:|---:|---:|---:|");
    for r in rounds {
        let kind = if r.round == 0 {
            "0 (random)".to_string()
        } else {
            format!("{} (GMM)", r.round)
        };
        let count =
            |e: &crate::summary::Estimate| format!("{:.2} [{:.2}, {:.2}]", e.value, e.lo, e.hi);
        let share = |e: &crate::summary::Estimate| pct_ci(e.value, Some((e.lo, e.hi)), false);
        let _ = writeln!(
            md,
            "| {kind} | {} | {} | {} | {} | {} | {} | {} |",
            r.tasks,
            r.interactions,
            share(&r.success_rate),
            count(&r.distinct_modes),
            share(&r.mode_coverage),
            share(&r.normalized_entropy),
            pct(r.other_dof_share)
        );
    }
    md.push('\n');
}

fn metric_title(metric: &str) -> &'static str {
    match metric {
        "ssr" => "Sample success rate (ssr, %)",
        "eta" => "Weighted modes ratio (eta, %)",
        _ => "Weighted normalized entropy (H, %)",
    }
}

/// The interval of a Table I cell (feasible modes).
fn t1_ci(
    s: &Summary,
    method: &str,
    split: Split,
    metric: &str,
    column: &str,
) -> Option<(f64, f64)> {
    let e = s
        .table1
        .get(ModesDefinition::Feasible.name())?
        .get(method)?
        .get(split.name())?
        .get(metric)?
        .get(column)?;
    Some((e.lo, e.hi))
}

/// The interval of a Table II cell (mode match).
fn t2_ci(
    s: &Summary,
    method: &str,
    task: GoalTask,
    split: Split,
    column: &str,
) -> Option<(f64, f64)> {
    let e = s
        .table2
        .get("mode")?
        .get(method)?
        .get(task.name())?
        .get(split.name())?
        .get(column)?;
    Some((e.lo, e.hi))
}

fn table1_section(md: &mut String, t1: &Table1, summary: &Summary) {
    let _ = writeln!(
        md,
        "## Table I: self-supervised affordance mode discovery\n"
    );
    let _ = writeln!(
        md,
        "Percent. Per category the mean over its observations; `avg` is the mean over the split's categories (each category weighs the same). Best per column in **bold**. Below each table, the paper's numbers for orientation (`-`: not in the paper, or no observation here). Our `actaim` has PointNet++ point features, which scored higher on the validation split; `actaim_triplane` has the tri-plane features of the paper's `actaim`, whose PointNet++ ablation is its `actaim_pn2`.\n"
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
                    let intervals = columns
                        .iter()
                        .map(|c| t1_ci(summary, m, split, metric, c))
                        .collect();
                    (vec![m.clone()], values, intervals)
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
            let rows: Vec<_> = PAPER_TABLE1_ROWS
                .iter()
                .map(|m| {
                    let values: Vec<_> = columns
                        .iter()
                        .map(|c| table1_value(&paper_t1, m, split, c, metric))
                        .collect();
                    let none = vec![None; values.len()];
                    (vec![m.to_string()], values, none)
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
    summary: Option<&Summary>,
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
            let intervals = columns
                .iter()
                .map(|c| summary.and_then(|s| t2_ci(s, m, task, split, c)))
                .collect();
            rows.push((
                vec![task.name().to_string(), table2_label(task, m)],
                values,
                intervals,
            ));
        }
        sections.push((start, rows.len()));
    }
    (rows, sections)
}

fn table2_section(md: &mut String, t2: &Table2, summary: &Summary) {
    let _ = writeln!(md, "## Table II: goal-conditional success rate\n");
    let _ = writeln!(
        md,
        "Percent of proposals that reached the goal (the goal DoF moved the goal's way by at least 10 % of its range); per category the mean over its goals, `avg` the mean over categories. `dec_dof` is the common mode (Where2Act-Push), `inc_dof` the rare one (Where2Act-Pull). Best per task and column in **bold**. The paper's unseen-categories columns are named as in its caption (box, trash_can, safe). Our goal model fine-tunes our `actaim` (PointNet++ features), the paper's its tri-plane model.\n"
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
        let (rows, sections) = table2_rows(t2, Some(summary), &methods, split, &columns);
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
        let (rows, sections) = table2_rows(&paper_t2, None, &paper_methods, split, &columns);
        push_table(md, &head, &rows, &sections);
    }
}

fn ratio(t: &Table1, split: Split) -> Option<f64> {
    let actaim = table1_value(t, "actaim", split, AVG, "ssr")?;
    let random = table1_value(t, "random", split, AVG, "ssr")?;
    (random > 0.0).then(|| actaim / random)
}

fn ratio_cell(summary: &Summary, name: &str, split: Split, column: &str) -> String {
    summary
        .ratios
        .get(name)
        .and_then(|s| s.get(split.name()))
        .and_then(|c| c.get(column))
        .map_or("-".to_string(), |e| {
            format!("{:.2} [{:.2}, {:.2}]", e.value, e.lo, e.hi)
        })
}

fn ratio_section(md: &mut String, summary: &Summary) {
    let _ = writeln!(md, "## ActAIM vs random interaction\n");
    let _ = writeln!(
        md,
        "Ratio of ActAIM's average ssr to random interaction's, per split, with its 95 % bootstrap interval (the paper: 3.99, 3.05, 2.35). `avg`: our categories of the split; `avg_paper6`: the paper's six seen columns.\n"
    );
    let _ = writeln!(md, "| split | ours (avg) | ours (avg_paper6) | paper |");
    let _ = writeln!(md, "|---|---:|---:|---:|");
    let paper_t1 = paper::paper_table1();
    for (i, split) in TEST_SPLITS.into_iter().enumerate() {
        let theirs = paper::SSR_RATIO_ACTAIM_RANDOM
            .get(i)
            .copied()
            .or_else(|| ratio(&paper_t1, split))
            .map_or("-".to_string(), |r| format!("{r:.2}"));
        let _ = writeln!(
            md,
            "| {} | {} | {} | {theirs} |",
            split_title(split),
            ratio_cell(summary, "actaim/random ssr", split, AVG),
            ratio_cell(summary, "actaim/random ssr", split, AVG_PAPER),
        );
    }
    md.push('\n');
}

/// The averages of every method under both definitions, with intervals.
fn headline_section(md: &mut String, summary: &Summary) {
    if summary.table1.is_empty() {
        return;
    }
    let _ = writeln!(md, "## Averages with 95 % intervals\n");
    if let Some(b) = summary.bootstrap {
        let _ = writeln!(
            md,
            "Percent; [2.5th, 97.5th] percentiles of {} bootstrap replicates (seed {}) over observations, resampled within each category, all methods on the same draws. `avg`: the split's categories; `avg_paper6`: the paper's six seen columns (faucet, table, cabinet, door, window, fridge). Feasible modes: eta and H count the modes feasible from the observation's state; total modes: every mode of the object, as the paper writes \"total GT modes\".\n",
            b.replicates, b.seed
        );
    }
    for split in TEST_SPLITS {
        let _ = writeln!(md, "#### {}\n", split_title(split));
        let _ = writeln!(md, "| definition | column | method | ssr | eta | H |");
        let _ = writeln!(md, "|---|---|---|---:|---:|---:|");
        for def in ModesDefinition::ALL {
            let Some(methods) = summary.table1.get(def.name()) else {
                continue;
            };
            for column in [AVG, AVG_PAPER] {
                for method in ordered_methods(&TABLE1_ROWS, methods.keys()) {
                    let Some(metrics) = methods.get(&method).and_then(|m| m.get(split.name()))
                    else {
                        continue;
                    };
                    let cells: Vec<String> = METRIC_NAMES
                        .iter()
                        .map(|k| {
                            metrics
                                .get(*k)
                                .and_then(|c| c.get(column))
                                .map_or("-".into(), |e| pct_ci(e.value, Some((e.lo, e.hi)), false))
                        })
                        .collect();
                    if cells.iter().all(|c| c == "-") {
                        continue;
                    }
                    let _ = writeln!(
                        md,
                        "| {} | {column} | {method} | {} |",
                        def.name().replace('_', " "),
                        cells.join(" | ")
                    );
                }
            }
        }
        md.push('\n');
    }
    let _ = writeln!(
        md,
        "Table II averages under both success definitions: `mode` (the goal's DoF moved most, the goal's way, by >= 10 % of its range) and `strict` (the goal's DoF moved the goal's way by at least half of the goal's change, no other DoF moved >= 10 % of its range).\n"
    );
    let _ = writeln!(
        md,
        "| definition | task | method | unseen states | unseen instances | unseen categories |"
    );
    let _ = writeln!(md, "|---|---|---|---:|---:|---:|");
    for def in crate::summary::GOAL_DEFINITIONS {
        let Some(methods) = summary.table2.get(def) else {
            continue;
        };
        for task in GoalTask::ALL {
            for method in ordered_methods(&TABLE2_ROWS, methods.keys()) {
                let cells: Vec<String> = TEST_SPLITS
                    .iter()
                    .map(|split| {
                        methods
                            .get(&method)
                            .and_then(|t| t.get(task.name()))
                            .and_then(|s| s.get(split.name()))
                            .and_then(|c| c.get(AVG))
                            .map_or("-".into(), |e| pct_ci(e.value, Some((e.lo, e.hi)), false))
                    })
                    .collect();
                let _ = writeln!(
                    md,
                    "| {def} | {} | {} | {} |",
                    task.name(),
                    table2_label(task, &method),
                    cells.join(" | ")
                );
            }
        }
    }
    md.push('\n');
    let names: Vec<&String> = summary.ratios.keys().collect();
    if !names.is_empty() {
        let _ = writeln!(md, "Ratios of averages (`avg` column):\n");
        let _ = writeln!(
            md,
            "| ratio | unseen states | unseen instances | unseen categories |"
        );
        let _ = writeln!(md, "|---|---:|---:|---:|");
        for name in names {
            let cells: Vec<String> = TEST_SPLITS
                .iter()
                .map(|split| ratio_cell(summary, name, *split, AVG))
                .collect();
            let _ = writeln!(md, "| {name} | {} |", cells.join(" | "));
        }
        md.push('\n');
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::ModelInfo;

    fn made_with(machine: &str, trained: &[(&str, &[&str])]) -> String {
        let inputs = ReportInputs {
            machine: machine.into(),
            models: trained
                .iter()
                .map(|(name, on)| ModelInfo {
                    name: (*name).into(),
                    trained_on: on.iter().map(|m| (*m).to_string()).collect(),
                    ..ModelInfo::default()
                })
                .collect(),
            ..ReportInputs::default()
        };
        let mut md = String::new();
        how_it_was_made(&mut md, &inputs);
        md
    }

    #[test]
    fn the_report_says_where_the_models_trained() {
        let same = made_with("2 cores, X", &[("actaim", &["2 cores, X"])]);
        assert!(same.contains("- trained on: the same machine\n"), "{same}");
        let other = made_with(
            "2 cores, X",
            &[("actaim", &["2 cores, Y"]), ("goal", &["2 cores, Y"])],
        );
        assert!(other.contains("- trained on: 2 cores, Y\n"), "{other}");
        let mixed = made_with(
            "2 cores, X",
            &[
                ("actaim", &["2 cores, X", "2 cores, Y"]),
                ("goal", &["2 cores, X"]),
            ],
        );
        assert!(
            mixed.contains("- actaim trained on: 2 cores, X; 2 cores, Y\n"),
            "{mixed}"
        );
        assert!(mixed.contains("- goal trained on: 2 cores, X\n"), "{mixed}");
        let unrecorded = made_with("2 cores, X", &[("actaim", &[])]);
        assert!(!unrecorded.contains("trained on"), "{unrecorded}");
    }
}
