//! The paper's metrics (Sec. "Evaluation metrics") and the two tables.
//!
//! Per observation and method, from the outcome of each proposal alone:
//! - sample success rate `ssr` = successful proposals / proposals;
//! - weighted modes ratio `eta` = ssr x (distinct ground-truth modes reached)
//!   / (ground-truth modes);
//! - weighted normalized entropy `H` = ssr x H(M) / H_max.
//!
//! Table I averages these over a category's observations, and its "avg"
//! column averages the categories of a split (each category weighs the same,
//! like the paper's average column). Table II does the same with the share of
//! proposals that reached the given goal.
//!
//! All values are fractions in [0, 1] (the paper prints percent).

use crate::outcome::{GoalOutcomes, ObservationOutcomes};
use actaim_objects::modes::Mode;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};

/// The key of a split's average column in [`Table1`] and [`Table2`].
pub const AVG: &str = "avg";

/// The metric names, as in metrics.json, in the paper's order.
pub const METRIC_NAMES: [&str; 3] = ["ssr", "eta", "entropy"];

/// The three metrics of Table I for one observation (or a mean of them).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Sample success rate.
    pub ssr: f64,
    /// Weighted modes ratio.
    pub eta: f64,
    /// Weighted normalized entropy.
    pub entropy: f64,
}

impl Metrics {
    /// The metric called `name` (one of [`METRIC_NAMES`]).
    pub fn get(&self, name: &str) -> Option<f64> {
        match name {
            "ssr" => Some(self.ssr),
            "eta" => Some(self.eta),
            "entropy" => Some(self.entropy),
            _ => None,
        }
    }

    /// The component-wise mean; all zeros for an empty slice.
    pub fn mean(all: &[Metrics]) -> Metrics {
        if all.is_empty() {
            return Metrics::default();
        }
        let n = all.len() as f64;
        Metrics {
            ssr: all.iter().map(|m| m.ssr).sum::<f64>() / n,
            eta: all.iter().map(|m| m.eta).sum::<f64>() / n,
            entropy: all.iter().map(|m| m.entropy).sum::<f64>() / n,
        }
    }
}

/// Sample success rate: successful proposals (`Some` mode) / proposals;
/// 0 without proposals.
///
/// A success is any DoF moving by 10 % of its range, whether or not the mode
/// is among the ground-truth modes.
pub fn ssr(outcomes: &[Option<Mode>]) -> f64 {
    if outcomes.is_empty() {
        return 0.0;
    }
    let successes = outcomes.iter().filter(|o| o.is_some()).count();
    successes as f64 / outcomes.len() as f64
}

/// Weighted modes ratio: `ssr x (#distinct GT modes reached) / (#GT modes)`.
///
/// Modes reached that are not in `gt_modes` do not count as discovered (they
/// still count in the ssr factor); 0 when `gt_modes` is empty.
pub fn weighted_modes_ratio(outcomes: &[Option<Mode>], gt_modes: &[Mode]) -> f64 {
    let gt: BTreeSet<Mode> = gt_modes.iter().copied().collect();
    if gt.is_empty() {
        return 0.0;
    }
    let reached: BTreeSet<Mode> = outcomes
        .iter()
        .flatten()
        .filter(|m| gt.contains(m))
        .copied()
        .collect();
    ssr(outcomes) * reached.len() as f64 / gt.len() as f64
}

/// Weighted normalized entropy: `ssr x H(M) / H_max`.
///
/// Reading of the paper's definition used here:
/// - `p(m)` is the share of the *successful* proposals that led to mode `m`,
///   so the `p(m)` sum to 1 (failed proposals are already paid for by the
///   ssr factor);
/// - `H(M) = -sum_m p(m) ln p(m)` (natural log), `H_max = ln(#GT modes)`:
///   the entropy of successes spread equally over the ground-truth modes.
///
/// Edge cases:
/// - no proposals, no success, or no GT mode: 0;
/// - exactly one GT mode: `H_max = 0`, and spreading over one mode is
///   maximal, so the normalized entropy is 1 when any success reached that
///   mode (the metric is then the ssr) and 0 when none did;
/// - successes on modes outside `gt_modes` count in `p` (they are
///   interactions the prior proposes), but `H / H_max` is clamped to at most
///   1 (more spread than over the GT modes is not rewarded).
pub fn weighted_normalized_entropy(outcomes: &[Option<Mode>], gt_modes: &[Mode]) -> f64 {
    let gt: BTreeSet<Mode> = gt_modes.iter().copied().collect();
    let mut counts: BTreeMap<Mode, usize> = BTreeMap::new();
    for m in outcomes.iter().flatten() {
        *counts.entry(*m).or_default() += 1;
    }
    let successes: usize = counts.values().sum();
    if gt.is_empty() || successes == 0 {
        return 0.0;
    }
    let normalized = if gt.len() == 1 {
        if counts.keys().any(|m| gt.contains(m)) {
            1.0
        } else {
            0.0
        }
    } else {
        let total = successes as f64;
        let h: f64 = counts
            .values()
            .map(|&c| {
                let p = c as f64 / total;
                -p * p.ln()
            })
            .sum();
        let h_max = (gt.len() as f64).ln();
        (h / h_max).clamp(0.0, 1.0)
    };
    // `+ 0.0` turns the -0.0 of a single mode (-1 x ln 1) into 0.0.
    ssr(outcomes) * normalized + 0.0
}

/// Which modes eta and H count as the ground truth.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum ModesDefinition {
    /// The modes feasible from the observation's state (a closed drawer
    /// cannot close further): ours, the default tables.
    Feasible,
    /// Every mode of the object, both directions of each DoF, as the
    /// paper's "total GT modes" reads.
    Total,
}

impl ModesDefinition {
    /// Both, ours first.
    pub const ALL: [ModesDefinition; 2] = [ModesDefinition::Feasible, ModesDefinition::Total];

    /// The metrics.json name.
    pub fn name(self) -> &'static str {
        match self {
            ModesDefinition::Feasible => "feasible_modes",
            ModesDefinition::Total => "total_modes",
        }
    }
}

/// The three metrics of one method on one observation (feasible modes).
pub fn observation_metrics(o: &ObservationOutcomes) -> Metrics {
    observation_metrics_with(o, ModesDefinition::Feasible)
}

/// The three metrics of one method on one observation under `definition`.
/// Outcomes recorded before the object's modes were (empty
/// `object_modes`) fall back to the feasible ones.
pub fn observation_metrics_with(o: &ObservationOutcomes, definition: ModesDefinition) -> Metrics {
    let modes = match definition {
        ModesDefinition::Total if !o.object_modes.is_empty() => &o.object_modes,
        _ => &o.gt_modes,
    };
    Metrics {
        ssr: ssr(&o.outcomes),
        eta: weighted_modes_ratio(&o.outcomes, modes),
        entropy: weighted_normalized_entropy(&o.outcomes, modes),
    }
}

/// Table I: method -> split name -> category name or [`AVG`] -> metrics.
pub type Table1 = BTreeMap<String, BTreeMap<String, BTreeMap<String, Metrics>>>;

/// Table II: method -> task name (`dec_dof` | `inc_dof`) -> split name ->
/// category name or [`AVG`] -> goal success rate.
pub type Table2 = BTreeMap<String, BTreeMap<String, BTreeMap<String, BTreeMap<String, f64>>>>;

/// Table I from per-observation outcomes: per (method, split, category) the
/// mean over that category's observations of [`observation_metrics`]; the
/// [`AVG`] entry of a split is the mean over its categories (each category
/// weighted equally, not each observation). Only categories with at least
/// one observation appear.
pub fn table1(results: &[ObservationOutcomes]) -> Table1 {
    let mut groups: BTreeMap<(String, String, String), Vec<Metrics>> = BTreeMap::new();
    for o in results {
        let key = (
            o.method.clone(),
            o.key.split.name().to_string(),
            o.key.category.to_string(),
        );
        groups.entry(key).or_default().push(observation_metrics(o));
    }
    let mut table = Table1::new();
    for ((method, split, category), ms) in groups {
        table
            .entry(method)
            .or_default()
            .entry(split)
            .or_default()
            .insert(category, Metrics::mean(&ms));
    }
    for splits in table.values_mut() {
        for categories in splits.values_mut() {
            let per_category: Vec<Metrics> = categories.values().copied().collect();
            categories.insert(AVG.to_string(), Metrics::mean(&per_category));
        }
    }
    table
}

/// The share of proposals that reached the goal; 0 without proposals.
pub fn goal_success_rate(reached: &[bool]) -> f64 {
    if reached.is_empty() {
        return 0.0;
    }
    reached.iter().filter(|&&r| r).count() as f64 / reached.len() as f64
}

/// Table II from per-goal outcomes: per (method, task, split, category) the
/// mean over the category's goals of [`goal_success_rate`]; [`AVG`] is the
/// mean over the split's categories.
pub fn table2(results: &[GoalOutcomes]) -> Table2 {
    let mut groups: BTreeMap<(String, String, String, String), Vec<f64>> = BTreeMap::new();
    for g in results {
        let key = (
            g.method.clone(),
            g.task.name().to_string(),
            g.key.split.name().to_string(),
            g.key.category.to_string(),
        );
        groups
            .entry(key)
            .or_default()
            .push(goal_success_rate(&g.reached));
    }
    let mut table = Table2::new();
    for ((method, task, split, category), rates) in groups {
        table
            .entry(method)
            .or_default()
            .entry(task)
            .or_default()
            .entry(split)
            .or_default()
            .insert(category, mean(&rates));
    }
    for tasks in table.values_mut() {
        for splits in tasks.values_mut() {
            for categories in splits.values_mut() {
                let per_category: Vec<f64> = categories.values().copied().collect();
                categories.insert(AVG.to_string(), mean(&per_category));
            }
        }
    }
    table
}

fn mean(xs: &[f64]) -> f64 {
    if xs.is_empty() {
        0.0
    } else {
        xs.iter().sum::<f64>() / xs.len() as f64
    }
}
