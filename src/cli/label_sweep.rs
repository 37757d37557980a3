//! `actaim shards labels`: how the self-supervised labels of a collection
//! would agree with the ground truth at other label thresholds. It reads
//! the embedding change each interaction stored and the shards'
//! evaluation-only channel, so nothing is simulated again; only actions
//! that did not depend on the labels count (round 0, eps-random), and the
//! encoder's change unit converts each relative threshold.

use std::path::Path;

use actaim_encoder::{DepthEncoder, label_threshold};
use actaim_shards::ShardDir;
use anyhow::Context;
use comfy_table::{Table, presets::UTF8_FULL_CONDENSED};
use serde::Serialize;

/// One relative threshold's agreement on round 0.
#[derive(Debug, Serialize)]
pub struct SweepRow {
    /// `relative_lambda`: the threshold per DoF in change units.
    pub relative_lambda: f32,
    /// Labeled a success; a DoF moved >= 10 % of its range.
    pub true_positive: u64,
    /// Labeled a success; nothing moved enough.
    pub false_positive: u64,
    /// Labeled a failure; a DoF moved.
    pub false_negative: u64,
    /// Labeled a failure; nothing moved enough.
    pub true_negative: u64,
    /// tp / (tp + fp).
    pub precision: f64,
    /// tp / (tp + fn).
    pub recall: f64,
    /// Their harmonic mean.
    pub f1: f64,
}

/// The sweep over `relatives` for the round-0 interactions of the shards
/// in `dir`, with the change unit of the encoder bundle at `encoder`.
pub fn sweep(
    dir: &Path,
    encoder: &Path,
    relatives: &[f32],
) -> anyhow::Result<(f32, Vec<SweepRow>)> {
    let bytes = std::fs::read(encoder).with_context(|| format!("reading {}", encoder.display()))?;
    let unit = DepthEncoder::from_bytes(&bytes)?
        .description()
        .change_unit
        .with_context(|| {
            format!(
                "{} has no change unit (a trained, calibrated encoder has)",
                encoder.display()
            )
        })?;
    let shards = ShardDir::open(dir)?;
    // (embedding change, DoFs, moved): the DoF count from the ground truth,
    // which this evaluation-only tool may read.
    let mut round0 = Vec::new();
    for (record, truth) in shards.interactions().zip(shards.ground_truth()) {
        let (i, g) = (record?.interaction, truth?.ground_truth);
        anyhow::ensure!(
            i.action_index == g.action_index,
            "the shards' interactions and ground truth are out of step at action {}",
            i.action_index
        );
        if i.round == 0 {
            round0.push((
                i.embedding_change,
                g.positions_before.len().max(1),
                g.mode.is_some(),
            ));
        }
    }
    anyhow::ensure!(
        !round0.is_empty(),
        "{} holds no round-0 interaction",
        dir.display()
    );
    let rows = relatives
        .iter()
        .map(|&relative| {
            let mut c = [0u64; 4];
            for &(change, dof, moved) in &round0 {
                let label = change >= label_threshold(None, Some(relative), dof, Some(unit));
                c[usize::from(label) * 2 + usize::from(moved)] += 1;
            }
            let [tn, fneg, fp, tp] = c;
            let share = |a: u64, b: u64| {
                if a + b == 0 {
                    0.0
                } else {
                    a as f64 / (a + b) as f64
                }
            };
            let (precision, recall) = (share(tp, fp), share(tp, fneg));
            let f1 = if precision + recall > 0.0 {
                2.0 * precision * recall / (precision + recall)
            } else {
                0.0
            };
            SweepRow {
                relative_lambda: relative,
                true_positive: tp,
                false_positive: fp,
                false_negative: fneg,
                true_negative: tn,
                precision,
                recall,
                f1,
            }
        })
        .collect();
    Ok((unit, rows))
}

/// Prints the sweep as a table.
pub fn print(unit: f32, rows: &[SweepRow]) {
    let mut t = Table::new();
    t.load_preset(UTF8_FULL_CONDENSED);
    t.set_header([
        "relative lambda",
        "tp / fp / fn / tn",
        "precision %",
        "recall %",
        "F1 %",
    ]);
    for r in rows {
        t.add_row([
            format!("{:.2}", r.relative_lambda),
            format!(
                "{} / {} / {} / {}",
                r.true_positive, r.false_positive, r.false_negative, r.true_negative
            ),
            format!("{:.1}", 100.0 * r.precision),
            format!("{:.1}", 100.0 * r.recall),
            format!("{:.1}", 100.0 * r.f1),
        ]);
    }
    println!("{t}");
    println!(
        "round 0 only; the encoder's change unit is {unit:.4}, so a relative lambda r labels at r / DoF x {unit:.4}"
    );
}
