//! Every average of Table I and II with a 95 % interval, under both
//! definitions of each metric, and the headline ratios.
//!
//! Intervals are percentile intervals of a seeded bootstrap over
//! observations (goals for Table II), resampled within each category so
//! that every replicate keeps the tables' weighting (a category's mean
//! over its observations, `avg` the mean over categories). All methods are
//! resampled together (paired), so a ratio's interval reflects the shared
//! observations, not two independent draws.
//!
//! Columns: each category, [`AVG`] (the split's categories) and
//! [`AVG_PAPER`] (the paper's six seen columns: faucet, table, cabinet,
//! door, window, fridge; on the splits that have them).

use std::collections::BTreeMap;

use actaim_objects::{Category, CategoryName, Split};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::metrics::{
    AVG, METRIC_NAMES, ModesDefinition, goal_success_rate, observation_metrics_with,
};
use crate::outcome::{GoalOutcomes, GoalTask, ObservationOutcomes, TEST_SPLITS};

/// The column of the average over the paper's six seen categories.
pub const AVG_PAPER: &str = "avg_paper6";

/// The paper's six seen columns (its cabinet is our storage_furniture, its
/// fridge our refrigerator).
pub const PAPER_SEEN: [Category; 6] = [
    Category::Faucet,
    Category::Table,
    Category::StorageFurniture,
    Category::Door,
    Category::Window,
    Category::Refrigerator,
];

/// The two definitions of a Table II success.
pub const GOAL_DEFINITIONS: [&str; 2] = ["mode", "strict"];

/// A value and its 95 % interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    /// On the observations as evaluated.
    pub value: f64,
    /// 2.5th percentile of the bootstrap replicates.
    pub lo: f64,
    /// 97.5th percentile.
    pub hi: f64,
}

/// How the intervals were drawn.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BootstrapConfig {
    /// Bootstrap replicates.
    pub replicates: usize,
    /// Seeds the resampling.
    pub seed: u64,
}

impl Default for BootstrapConfig {
    fn default() -> Self {
        Self {
            replicates: 2000,
            seed: 0,
        }
    }
}

/// column -> Estimate.
pub type Columns = BTreeMap<String, Estimate>;
/// Four levels of names above [`Columns`] (see [`Summary`]'s fields).
pub type Nested4 = BTreeMap<String, BTreeMap<String, BTreeMap<String, BTreeMap<String, Columns>>>>;

/// Everything with intervals (metrics.json's `intervals`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// How the intervals were drawn.
    pub bootstrap: Option<BootstrapConfig>,
    /// Table I: definition (`feasible_modes` | `total_modes`) -> method ->
    /// split -> metric -> column -> estimate.
    pub table1: Nested4,
    /// Table II: success definition (`mode` | `strict`) -> method -> task
    /// -> split -> column -> estimate.
    pub table2: Nested4,
    /// Ratios of averages: name (e.g. `actaim/random ssr`, `inc_dof
    /// actaim/where2act strict`) -> split -> column ([`AVG`],
    /// [`AVG_PAPER`]) -> estimate. Left out where the denominator is 0.
    pub ratios: BTreeMap<String, BTreeMap<String, Columns>>,
}

/// One resampling unit: its category and its values (NaN: absent).
struct Item {
    category: CategoryName,
    values: Vec<f64>,
}

/// Per column, per value: the mean (NaN where no item has the value).
type ColumnMeans = BTreeMap<String, Vec<f64>>;

fn column_means(items: &[&Item], width: usize) -> ColumnMeans {
    let mut per_category: BTreeMap<&CategoryName, (Vec<f64>, Vec<usize>)> = BTreeMap::new();
    for item in items {
        let (sum, n) = per_category
            .entry(&item.category)
            .or_insert_with(|| (vec![0.0; width], vec![0; width]));
        for (k, v) in item.values.iter().enumerate() {
            if !v.is_nan() {
                sum[k] += v;
                n[k] += 1;
            }
        }
    }
    let mut out = ColumnMeans::new();
    let mut all: Vec<(&CategoryName, Vec<f64>)> = Vec::new();
    for (category, (sum, n)) in per_category {
        let means: Vec<f64> = sum
            .iter()
            .zip(&n)
            .map(|(s, &n)| if n == 0 { f64::NAN } else { s / n as f64 })
            .collect();
        out.insert(category.to_string(), means.clone());
        all.push((category, means));
    }
    let average = |keep: &dyn Fn(&CategoryName) -> bool| -> Option<Vec<f64>> {
        let chosen: Vec<&Vec<f64>> = all
            .iter()
            .filter(|(c, _)| keep(c))
            .map(|(_, m)| m)
            .collect();
        if chosen.is_empty() {
            return None;
        }
        Some(
            (0..width)
                .map(|k| {
                    let xs: Vec<f64> = chosen
                        .iter()
                        .map(|m| m[k])
                        .filter(|x| !x.is_nan())
                        .collect();
                    if xs.is_empty() {
                        f64::NAN
                    } else {
                        xs.iter().sum::<f64>() / xs.len() as f64
                    }
                })
                .collect(),
        )
    };
    if let Some(avg) = average(&|_| true) {
        out.insert(AVG.to_string(), avg);
    }
    if let Some(avg) = average(&|c| c.library().is_some_and(|c| PAPER_SEEN.contains(&c))) {
        out.insert(AVG_PAPER.to_string(), avg);
    }
    out
}

/// The point means and `replicates` resampled ones (stratified by
/// category).
fn bootstrap(
    items: &[Item],
    width: usize,
    config: &BootstrapConfig,
    salt: &str,
) -> (ColumnMeans, Vec<ColumnMeans>) {
    let all: Vec<&Item> = items.iter().collect();
    let point = column_means(&all, width);
    let mut strata: BTreeMap<&CategoryName, Vec<&Item>> = BTreeMap::new();
    for item in items {
        strata.entry(&item.category).or_default().push(item);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed ^ actaim_objects::stable_hash(salt));
    let replicates = (0..config.replicates)
        .map(|_| {
            let mut drawn = Vec::with_capacity(items.len());
            for members in strata.values() {
                for _ in 0..members.len() {
                    drawn.push(members[rng.random_range(0..members.len())]);
                }
            }
            column_means(&drawn, width)
        })
        .collect();
    (point, replicates)
}

/// The 2.5th and 97.5th percentiles of `xs` (NaN dropped).
fn interval(mut xs: Vec<f64>) -> Option<(f64, f64)> {
    xs.retain(|x| x.is_finite());
    if xs.is_empty() {
        return None;
    }
    xs.sort_by(f64::total_cmp);
    let at = |q: f64| xs[((q * (xs.len() - 1) as f64).round() as usize).min(xs.len() - 1)];
    Some((at(0.025), at(0.975)))
}

/// The estimate of `f` over the point means and the replicates.
fn estimate(
    point: &ColumnMeans,
    replicates: &[ColumnMeans],
    column: &str,
    f: impl Fn(&[f64]) -> f64,
) -> Option<Estimate> {
    let value = f(point.get(column)?);
    if !value.is_finite() {
        return None;
    }
    let (lo, hi) = interval(
        replicates
            .iter()
            .filter_map(|r| r.get(column).map(|v| f(v)))
            .collect(),
    )?;
    Some(Estimate { value, lo, hi })
}

fn ratio(num: f64, den: f64) -> f64 {
    if den > 0.0 { num / den } else { f64::NAN }
}

/// Every Table I and II average with its interval, and the ratios.
pub fn summarize(
    table1: &[ObservationOutcomes],
    table2: &[GoalOutcomes],
    config: &BootstrapConfig,
) -> Summary {
    let mut s = Summary {
        bootstrap: Some(*config),
        ..Summary::default()
    };
    for split in TEST_SPLITS {
        summarize_table1(&mut s, table1, split, config);
        for task in GoalTask::ALL {
            summarize_table2(&mut s, table2, split, task, config);
        }
    }
    s
}

fn methods_of<'a>(names: impl Iterator<Item = &'a String>) -> Vec<String> {
    let set: std::collections::BTreeSet<&String> = names.collect();
    set.into_iter().cloned().collect()
}

fn summarize_table1(
    s: &mut Summary,
    outcomes: &[ObservationOutcomes],
    split: Split,
    config: &BootstrapConfig,
) {
    let ours: Vec<&ObservationOutcomes> =
        outcomes.iter().filter(|o| o.key.split == split).collect();
    if ours.is_empty() {
        return;
    }
    let methods = methods_of(ours.iter().map(|o| &o.method));
    // Value index: (definition, method, metric).
    let index = |d: usize, m: usize, k: usize| (d * methods.len() + m) * METRIC_NAMES.len() + k;
    let width = ModesDefinition::ALL.len() * methods.len() * METRIC_NAMES.len();
    let mut items: BTreeMap<String, Item> = BTreeMap::new();
    for o in ours {
        let k = &o.key;
        let id = format!("{}/s{}/v{}", k.object, k.state, k.view);
        let item = items.entry(id).or_insert_with(|| Item {
            category: k.category.clone(),
            values: vec![f64::NAN; width],
        });
        let m = methods.iter().position(|x| *x == o.method).unwrap_or(0);
        for (d, def) in ModesDefinition::ALL.into_iter().enumerate() {
            let metrics = observation_metrics_with(o, def);
            for (j, name) in METRIC_NAMES.iter().enumerate() {
                item.values[index(d, m, j)] = metrics.get(name).unwrap_or(f64::NAN);
            }
        }
    }
    let items: Vec<Item> = items.into_values().collect();
    let (point, reps) = bootstrap(&items, width, config, &format!("table1/{}", split.name()));
    for (d, def) in ModesDefinition::ALL.into_iter().enumerate() {
        for (m, method) in methods.iter().enumerate() {
            for (j, metric) in METRIC_NAMES.iter().enumerate() {
                let columns: Columns = point
                    .keys()
                    .filter_map(|c| {
                        estimate(&point, &reps, c, |v| v[index(d, m, j)]).map(|e| (c.clone(), e))
                    })
                    .collect();
                s.table1
                    .entry(def.name().to_string())
                    .or_default()
                    .entry(method.clone())
                    .or_default()
                    .entry(split.name().to_string())
                    .or_default()
                    .insert(metric.to_string(), columns);
            }
        }
    }
    let ssr = METRIC_NAMES.iter().position(|m| *m == "ssr").unwrap_or(0);
    let Some(random) = methods.iter().position(|m| m == "random") else {
        return;
    };
    for method in ["actaim", "actaim_triplane", "where2act"] {
        let Some(m) = methods.iter().position(|x| x == method) else {
            continue;
        };
        let columns: Columns = [AVG, AVG_PAPER]
            .into_iter()
            .filter_map(|c| {
                estimate(&point, &reps, c, |v| {
                    ratio(v[index(0, m, ssr)], v[index(0, random, ssr)])
                })
                .map(|e| (c.to_string(), e))
            })
            .collect();
        if !columns.is_empty() {
            s.ratios
                .entry(format!("{method}/random ssr"))
                .or_default()
                .insert(split.name().to_string(), columns);
        }
    }
}

fn summarize_table2(
    s: &mut Summary,
    outcomes: &[GoalOutcomes],
    split: Split,
    task: GoalTask,
    config: &BootstrapConfig,
) {
    let ours: Vec<&GoalOutcomes> = outcomes
        .iter()
        .filter(|g| g.key.split == split && g.task == task)
        .collect();
    if ours.is_empty() {
        return;
    }
    let methods = methods_of(ours.iter().map(|g| &g.method));
    // Value index: (definition, method).
    let index = |d: usize, m: usize| d * methods.len() + m;
    let width = GOAL_DEFINITIONS.len() * methods.len();
    let mut items: BTreeMap<String, Item> = BTreeMap::new();
    for g in ours {
        let k = &g.key;
        let id = format!("{}/s{}/v{}", k.object, k.state, k.view);
        let item = items.entry(id).or_insert_with(|| Item {
            category: k.category.clone(),
            values: vec![f64::NAN; width],
        });
        let m = methods.iter().position(|x| *x == g.method).unwrap_or(0);
        item.values[index(0, m)] = goal_success_rate(&g.reached);
        item.values[index(1, m)] = goal_success_rate(&g.reached_strict());
    }
    let items: Vec<Item> = items.into_values().collect();
    let salt = format!("table2/{}/{}", split.name(), task.name());
    let (point, reps) = bootstrap(&items, width, config, &salt);
    for (d, def) in GOAL_DEFINITIONS.into_iter().enumerate() {
        for (m, method) in methods.iter().enumerate() {
            let columns: Columns = point
                .keys()
                .filter_map(|c| {
                    estimate(&point, &reps, c, |v| v[index(d, m)]).map(|e| (c.clone(), e))
                })
                .collect();
            s.table2
                .entry(def.to_string())
                .or_default()
                .entry(method.clone())
                .or_default()
                .entry(task.name().to_string())
                .or_default()
                .insert(split.name().to_string(), columns);
        }
        let (Some(a), Some(w)) = (
            methods.iter().position(|m| m == "actaim"),
            methods.iter().position(|m| m == "where2act"),
        ) else {
            continue;
        };
        let columns: Columns = [AVG, AVG_PAPER]
            .into_iter()
            .filter_map(|c| {
                estimate(&point, &reps, c, |v| ratio(v[index(d, a)], v[index(d, w)]))
                    .map(|e| (c.to_string(), e))
            })
            .collect();
        if !columns.is_empty() {
            s.ratios
                .entry(format!("{} actaim/where2act {def}", task.name()))
                .or_default()
                .insert(split.name().to_string(), columns);
        }
    }
}

/// One collection round over every task that has it, with intervals over
/// tasks (Fig. 2 per task).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RoundSummary {
    /// The round (0: eps-random; later: sampled from each task's GMM).
    pub round: u32,
    /// Tasks with interactions in it.
    pub tasks: usize,
    /// Interactions in it, all tasks.
    pub interactions: u64,
    /// Per task: the share of its interactions that succeeded.
    pub success_rate: Estimate,
    /// Per task: distinct feasible ground-truth modes reached.
    pub distinct_modes: Estimate,
    /// Per task: those as a share of the task's feasible modes.
    pub mode_coverage: Estimate,
    /// Per task: the entropy of its successes' modes over ln(feasible
    /// modes) (1 with one feasible mode once reached; 0 without success).
    pub normalized_entropy: Estimate,
    /// All tasks: the share of successes on a DoF other than the first.
    pub other_dof_share: f64,
}

/// Fig. 2 per task: each labeled round's per-task means, with bootstrap
/// intervals over tasks (rounds hold the same number of interactions per
/// task, so they compare at equal budgets).
pub fn rounds(
    stats: &crate::outcome::CollectionStats,
    config: &BootstrapConfig,
) -> Vec<RoundSummary> {
    let mut by_round: BTreeMap<u32, Vec<&crate::outcome::TaskRound>> = BTreeMap::new();
    for rounds in stats.task_rounds.values() {
        for (r, t) in rounds {
            by_round.entry(*r).or_default().push(t);
        }
    }
    let mut out = Vec::new();
    for (round, tasks) in by_round {
        // Per task: success rate, distinct modes, coverage, entropy.
        let rows: Vec<[f64; 4]> = tasks.iter().map(|t| task_round_values(t)).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(
            config.seed ^ actaim_objects::stable_hash(&format!("round/{round}")),
        );
        let n = rows.len();
        let mean = |idx: &mut dyn Iterator<Item = usize>, k: usize| {
            let (mut sum, mut count) = (0.0, 0usize);
            for i in idx {
                sum += rows[i][k];
                count += 1;
            }
            if count == 0 {
                f64::NAN
            } else {
                sum / count as f64
            }
        };
        let draws: Vec<Vec<usize>> = (0..config.replicates)
            .map(|_| (0..n).map(|_| rng.random_range(0..n)).collect())
            .collect();
        let est = |k: usize| {
            let value = mean(&mut (0..n), k);
            let (lo, hi) = interval(
                draws
                    .iter()
                    .map(|d| mean(&mut d.iter().copied(), k))
                    .collect(),
            )
            .unwrap_or((value, value));
            Estimate { value, lo, hi }
        };
        let (mut successes, mut other) = (0u64, 0u64);
        for t in &tasks {
            for (m, c) in &t.modes {
                successes += c;
                if !m.starts_with("dof0") {
                    other += c;
                }
            }
        }
        out.push(RoundSummary {
            round,
            tasks: n,
            interactions: tasks.iter().map(|t| t.tried).sum(),
            success_rate: est(0),
            distinct_modes: est(1),
            mode_coverage: est(2),
            normalized_entropy: est(3),
            other_dof_share: if successes == 0 {
                0.0
            } else {
                other as f64 / successes as f64
            },
        });
    }
    out
}

/// A task round's success rate, distinct feasible modes reached, their
/// share of the feasible ones, and the normalized entropy of its successes.
fn task_round_values(t: &crate::outcome::TaskRound) -> [f64; 4] {
    let successes: u64 = t.modes.values().sum();
    let rate = if t.tried == 0 {
        0.0
    } else {
        successes as f64 / t.tried as f64
    };
    let reached = t
        .feasible
        .iter()
        .filter(|m| t.modes.contains_key(*m))
        .count();
    let coverage = if t.feasible.is_empty() {
        0.0
    } else {
        reached as f64 / t.feasible.len() as f64
    };
    let entropy = if successes == 0 || t.feasible.is_empty() {
        0.0
    } else if t.feasible.len() == 1 {
        if reached > 0 { 1.0 } else { 0.0 }
    } else {
        let h: f64 = t
            .modes
            .values()
            .map(|&c| {
                let p = c as f64 / successes as f64;
                -p * p.ln()
            })
            .sum();
        (h / (t.feasible.len() as f64).ln()).clamp(0.0, 1.0)
    };
    [rate, reached as f64, coverage, entropy]
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::metrics;
    use crate::outcome::ObservationKey;
    use actaim_objects::modes::{Direction, Mode, all_modes};

    fn obs(
        method: &str,
        category: Category,
        instance: u32,
        successes: usize,
    ) -> ObservationOutcomes {
        let mode = Mode {
            dof: 0,
            direction: Direction::Increase,
        };
        let mut outcomes = vec![Some(mode); successes];
        outcomes.resize(10, None);
        ObservationOutcomes {
            method: method.into(),
            key: ObservationKey {
                split: Split::UnseenInstances,
                category: category.into(),
                object: format!("{}_{instance}", category.name()),
                instance,
                state: 0,
                view: 2,
            },
            gt_modes: vec![mode],
            object_modes: all_modes(1),
            outcomes,
        }
    }

    fn sample() -> Vec<ObservationOutcomes> {
        let mut out = Vec::new();
        for (c, base) in [
            (Category::Door, 2),
            (Category::Faucet, 4),
            (Category::Box, 1),
        ] {
            for i in 0..4u32 {
                out.push(obs("random", c, i, base / 2 + i as usize % 2));
                out.push(obs("actaim", c, i, base + i as usize));
            }
        }
        out
    }

    #[test]
    fn the_point_values_are_the_tables_and_the_intervals_hold_them() {
        let t1 = sample();
        let s = summarize(&t1, &[], &BootstrapConfig::default());
        let table = metrics::table1(&t1);
        for method in ["random", "actaim"] {
            let ours = &s.table1["feasible_modes"][method]["unseen_instances"]["ssr"];
            for (column, m) in &table[method]["unseen_instances"] {
                let e = ours[column];
                assert!((e.value - m.ssr).abs() < 1e-12, "{method} {column}");
                assert!(e.lo <= e.value && e.value <= e.hi, "{e:?}");
            }
            // Door and faucet are among the paper's six; box is not.
            let six = ours[AVG_PAPER].value;
            let want = (table[method]["unseen_instances"]["door"].ssr
                + table[method]["unseen_instances"]["faucet"].ssr)
                / 2.0;
            assert!((six - want).abs() < 1e-12);
        }
        let r = s.ratios["actaim/random ssr"]["unseen_instances"][AVG];
        let a = table["actaim"]["unseen_instances"][AVG].ssr;
        let b = table["random"]["unseen_instances"][AVG].ssr;
        assert!((r.value - a / b).abs() < 1e-12);
        assert!(r.lo < r.value && r.value < r.hi, "{r:?}");
        // With one GT mode of two in total, eta by the paper's count halves.
        let total = s.table1["total_modes"]["actaim"]["unseen_instances"]["eta"][AVG].value;
        let feasible = s.table1["feasible_modes"]["actaim"]["unseen_instances"]["eta"][AVG].value;
        assert!((total - feasible / 2.0).abs() < 1e-12);
    }

    #[test]
    fn the_same_seed_gives_the_same_intervals_and_another_seed_others() {
        let t1 = sample();
        let a = summarize(&t1, &[], &BootstrapConfig::default());
        let b = summarize(&t1, &[], &BootstrapConfig::default());
        assert_eq!(a, b);
        let c = summarize(
            &t1,
            &[],
            &BootstrapConfig {
                seed: 7,
                ..BootstrapConfig::default()
            },
        );
        assert_ne!(a.ratios, c.ratios);
    }

    #[test]
    fn a_round_that_spreads_over_the_modes_scores_higher() {
        use crate::outcome::{CollectionStats, TaskRound};
        let feasible = vec!["dof0+".to_string(), "dof1+".to_string()];
        let mut stats = CollectionStats::default();
        for task in ["a", "b", "c"] {
            let rounds = stats.task_rounds.entry(task.into()).or_default();
            rounds.insert(
                0,
                TaskRound {
                    tried: 10,
                    modes: [("dof0+".to_string(), 4)].into(),
                    feasible: feasible.clone(),
                },
            );
            rounds.insert(
                1,
                TaskRound {
                    tried: 10,
                    modes: [("dof0+".to_string(), 3), ("dof1+".to_string(), 3)].into(),
                    feasible: feasible.clone(),
                },
            );
        }
        let r = rounds(&stats, &BootstrapConfig::default());
        assert_eq!(r.len(), 2);
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
        assert!(close(r[0].success_rate.value, 0.4) && close(r[1].success_rate.value, 0.6));
        assert_eq!(
            (r[0].distinct_modes.value, r[1].distinct_modes.value),
            (1.0, 2.0)
        );
        assert_eq!(r[0].normalized_entropy.value, 0.0);
        assert!((r[1].normalized_entropy.value - 1.0).abs() < 1e-12);
        assert_eq!(r[1].other_dof_share, 0.5);
    }

    #[test]
    fn a_strict_goal_needs_half_the_change_and_nothing_else_moving() {
        use crate::outcome::GoalMotion;
        let g = GoalOutcomes {
            method: "actaim".into(),
            task: GoalTask::IncDof,
            key: sample()[0].key.clone(),
            goal: Mode {
                dof: 0,
                direction: Direction::Increase,
            },
            goal_change: 0.3,
            reached: vec![true, true, true, false],
            motions: vec![
                Some(GoalMotion {
                    toward: 0.2,
                    other: 0.0,
                }),
                Some(GoalMotion {
                    toward: 0.12,
                    other: 0.0,
                }),
                Some(GoalMotion {
                    toward: 0.3,
                    other: 0.15,
                }),
                None,
            ],
        };
        assert_eq!(g.reached_strict(), vec![true, false, false, false]);
    }
}
