//! The PNG figures under `figures/`.

#[allow(clippy::wildcard_imports)]
use super::*;

pub(super) struct Figure {
    pub(super) path: PathBuf,
    pub(super) caption: String,
}

#[derive(Default)]
pub(super) struct Figures {
    pub(super) written: Vec<Figure>,
    /// Figures skipped, and why.
    pub(super) notes: Vec<String>,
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

pub(super) fn figures(
    dir: &Path,
    inputs: &ReportInputs,
    t1: &Table1,
    t2: &Table2,
    rounds: &[RoundSummary],
) -> Result<Figures> {
    let mut figs = Figures::default();
    table1_figures(dir, t1, &mut figs)?;
    table2_figure(dir, t2, &mut figs)?;
    mode_pies(dir, &inputs.collection, &mut figs)?;
    rounds_figure(dir, rounds, &mut figs)?;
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

/// Fig. 2 per task: each round's per-task means side by side.
fn rounds_figure(dir: &Path, rounds: &[RoundSummary], figs: &mut Figures) -> Result<()> {
    if rounds.is_empty() {
        figs.notes
            .push("collection_rounds.png: no labeled rounds in the shards".into());
        return Ok(());
    }
    let groups: Vec<String> = ["success rate", "mode coverage", "normalized entropy"]
        .map(String::from)
        .to_vec();
    let series: Vec<(String, Vec<f64>)> = rounds
        .iter()
        .map(|r| {
            let name = if r.round == 0 {
                "round 0 (random)".to_string()
            } else {
                format!("round {} (GMM)", r.round)
            };
            (
                name,
                vec![
                    r.success_rate.value,
                    r.mode_coverage.value,
                    r.normalized_entropy.value,
                ],
            )
        })
        .collect();
    let path = dir.join("collection_rounds.png");
    let result = actaim_plots::grouped_bars(
        &path,
        "Collection per task: random against GMM rounds",
        "mean over tasks",
        &groups,
        &series,
    );
    figs.add(
        result,
        &path,
        "Fig. 2 per task: success rate, mode coverage and normalized mode entropy per round (equal interactions per task and round)".into(),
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
