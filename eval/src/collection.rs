//! The campaign's collection statistics, for the report: how many
//! interactions of each kind, and which ground-truth modes the successful
//! ones reached under random (round 0) versus adaptive (GMM) collection,
//! the paper's Fig. 2. Reads the shards' evaluation-only channel.

use actaim_objects::modes::{Direction, feasible_modes};
use actaim_store::ShardSet;

use crate::error::Result;
use crate::outcome::CollectionStats;

/// The round number the coordinator gives bootstrap actions.
const BOOTSTRAP_ROUND: u32 = u32::MAX;

/// A mode's name in the statistics, e.g. `dof0+`.
fn mode_name(dof: u32, increase: bool) -> String {
    format!("dof{dof}{}", if increase { '+' } else { '-' })
}

/// Statistics over every shard of `shards` (a folder's, a store's or a
/// coordinator's committed shards). A shard that cannot be read is skipped
/// with a warning that names it.
///
/// # Errors
/// None so far; kept for readers that may fail as a whole.
pub fn collection_stats(shards: &ShardSet, campaign: &str) -> Result<CollectionStats> {
    let mut stats = CollectionStats {
        campaign: campaign.to_string(),
        ..CollectionStats::default()
    };
    let mut tasks = std::collections::BTreeSet::new();
    for entry in shards.entries() {
        let path = &entry.url;
        let reader = match shards.open(entry) {
            Ok(r) => r,
            Err(e) => {
                tracing::warn!(shard = %path, "skipping an unreadable shard: {e}");
                continue;
            }
        };
        stats.shards += 1;
        for record in reader.ground_truth() {
            let r = match record {
                Ok(r) => r,
                Err(e) => {
                    tracing::warn!(shard = %path, "shard is corrupt; skipping the rest: {e}");
                    break;
                }
            };
            tasks.insert(r.ground_truth.task_id.clone());
            let mode = r
                .ground_truth
                .mode
                .map(|(dof, increase)| mode_name(dof, increase));
            if r.round == BOOTSTRAP_ROUND {
                stats.bootstrap += 1;
                continue;
            }
            let round = stats
                .task_rounds
                .entry(r.ground_truth.task_id.clone())
                .or_default()
                .entry(r.round)
                .or_default();
            round.tried += 1;
            if round.feasible.is_empty() {
                round.feasible = feasible_modes(&r.ground_truth.fractions_before)
                    .into_iter()
                    .map(|m| mode_name(m.dof as u32, m.direction == Direction::Increase))
                    .collect();
            }
            if let Some(m) = &mode {
                *round.modes.entry(m.clone()).or_default() += 1;
            }
            stats.labeled += 1;
            stats.labeled_positive += u64::from(r.label);
            stats.label_agreement.add(r.label, mode.is_some());
            let (tried, successes, modes) = if r.round == 0 {
                (
                    &mut stats.random_tried,
                    &mut stats.random_successes,
                    &mut stats.random_modes,
                )
            } else {
                (
                    &mut stats.adaptive_tried,
                    &mut stats.adaptive_successes,
                    &mut stats.adaptive_modes,
                )
            };
            *tried += 1;
            if let Some(m) = mode {
                *successes += 1;
                *modes.entry(m).or_default() += 1;
            }
        }
    }
    stats.tasks = tasks.len() as u64;
    Ok(stats)
}
