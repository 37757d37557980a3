//! `inspect`: what a shard or a directory of shards holds, for people
//! (`Display`) and scripts (serde, with `interactions`, `tasks` and
//! `positives` at the top level).

use std::fmt;
use std::path::Path;

use serde::Serialize;

use crate::dir::committed_shards;
use crate::error::Result;
use crate::index::{TaskCounts, TaskSummary};
use crate::reader::ShardReader;

/// One shard's line of an [`InspectReport`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ShardInspect {
    /// The shard's file name.
    pub file_name: String,
    /// Its size in bytes.
    pub bytes: u64,
    /// Its interactions.
    pub interactions: u64,
    /// Its positive interactions.
    pub positives: u64,
    /// Its number of tasks.
    pub tasks: usize,
    /// First message log time, ns since the epoch.
    pub start_time_ns: Option<u64>,
    /// Last message log time, ns since the epoch.
    pub end_time_ns: Option<u64>,
}

/// What a set of shards holds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct InspectReport {
    /// Interactions in all shards.
    pub interactions: u64,
    /// Of which labelled positive.
    pub positives: u64,
    /// Of which labelled negative.
    pub negatives: u64,
    /// `positives / interactions` (0 without interactions).
    pub positive_fraction: f64,
    /// The number of distinct tasks.
    pub task_count: usize,
    /// Per task, sorted by id.
    pub tasks: Vec<TaskSummary>,
    /// The number of shards.
    pub shard_count: usize,
    /// Total size in bytes.
    pub bytes: u64,
    /// Bytes per interaction (0 without interactions).
    pub bytes_per_interaction: f64,
    /// The earliest log time, ns since the epoch.
    pub start_time_ns: Option<u64>,
    /// The latest log time, ns since the epoch.
    pub end_time_ns: Option<u64>,
    /// Per shard, sorted by name.
    pub shards: Vec<ShardInspect>,
}

/// Inspects one committed shard, or every committed shard of a directory.
///
/// # Errors
/// A shard that fails to open or to index (a truncated one says to run
/// recovery); a listing error.
pub fn inspect(path_or_dir: impl AsRef<Path>) -> Result<InspectReport> {
    let path = path_or_dir.as_ref();
    let paths = if path.is_dir() {
        committed_shards(path)?
    } else {
        vec![path.to_owned()]
    };
    let mut counts = TaskCounts::default();
    let mut shards = Vec::with_capacity(paths.len());
    for p in &paths {
        let reader = ShardReader::open(p)?;
        let tasks = reader.tasks()?;
        for t in &tasks {
            counts.add_task(&t.task_id);
            if let Some(sum) = counts.tasks.get_mut(&t.task_id) {
                sum.interactions += t.interactions;
                sum.positives += t.positives;
            }
        }
        let range = reader.time_range_ns();
        shards.push(ShardInspect {
            file_name: reader.file_name(),
            bytes: reader.bytes(),
            interactions: tasks.iter().map(|t| t.interactions).sum(),
            positives: tasks.iter().map(|t| t.positives).sum(),
            tasks: tasks.len(),
            start_time_ns: range.map(|r| r.0),
            end_time_ns: range.map(|r| r.1),
        });
    }
    let tasks = counts.summaries();
    let interactions: u64 = tasks.iter().map(|t| t.interactions).sum();
    let positives: u64 = tasks.iter().map(|t| t.positives).sum();
    let bytes: u64 = shards.iter().map(|s| s.bytes).sum();
    #[allow(clippy::cast_precision_loss)] // a ratio for people
    let per = |a: u64| {
        if interactions == 0 {
            0.0
        } else {
            a as f64 / interactions as f64
        }
    };
    Ok(InspectReport {
        interactions,
        positives,
        negatives: interactions - positives,
        positive_fraction: per(positives),
        task_count: tasks.len(),
        tasks,
        shard_count: shards.len(),
        bytes,
        bytes_per_interaction: per(bytes),
        start_time_ns: shards.iter().filter_map(|s| s.start_time_ns).min(),
        end_time_ns: shards.iter().filter_map(|s| s.end_time_ns).max(),
        shards,
    })
}

/// Bytes for people.
fn human_bytes(bytes: u64) -> String {
    #[allow(clippy::cast_precision_loss)]
    let b = bytes as f64;
    if b >= f64::from(1 << 30) {
        format!("{:.2} GiB", b / f64::from(1 << 30))
    } else if b >= f64::from(1 << 20) {
        format!("{:.2} MiB", b / f64::from(1 << 20))
    } else if b >= 1024.0 {
        format!("{:.1} KiB", b / 1024.0)
    } else {
        format!("{bytes} B")
    }
}

impl fmt::Display for InspectReport {
    /// A summary, a table of tasks and a table of shards.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{} interactions in {} shard(s), {} task(s); {} positive / {} negative ({:.1} % positive); {} ({:.1} KiB per interaction)",
            self.interactions,
            self.shard_count,
            self.task_count,
            self.positives,
            self.negatives,
            100.0 * self.positive_fraction,
            human_bytes(self.bytes),
            self.bytes_per_interaction / 1024.0,
        )?;
        if let (Some(start), Some(end)) = (self.start_time_ns, self.end_time_ns) {
            #[allow(clippy::cast_precision_loss)]
            let span_s = end.saturating_sub(start) as f64 * 1e-9;
            writeln!(f, "log time {start} .. {end} ns ({span_s:.3} s)")?;
        }
        let width = self
            .tasks
            .iter()
            .map(|t| t.task_id.len())
            .max()
            .unwrap_or(4)
            .max(4);
        writeln!(
            f,
            "\n{:<width$}  {:>12}  {:>9}  {:>8}",
            "task", "interactions", "positives", "positive"
        )?;
        for t in &self.tasks {
            #[allow(clippy::cast_precision_loss)]
            let frac = if t.interactions == 0 {
                0.0
            } else {
                t.positives as f64 / t.interactions as f64
            };
            writeln!(
                f,
                "{:<width$}  {:>12}  {:>9}  {:>7.1}%",
                t.task_id,
                t.interactions,
                t.positives,
                100.0 * frac
            )?;
        }
        let width = self
            .shards
            .iter()
            .map(|s| s.file_name.len())
            .max()
            .unwrap_or(5)
            .max(5);
        writeln!(
            f,
            "\n{:<width$}  {:>12}  {:>9}  {:>5}  {:>10}",
            "shard", "interactions", "positives", "tasks", "size"
        )?;
        for s in &self.shards {
            writeln!(
                f,
                "{:<width$}  {:>12}  {:>9}  {:>5}  {:>10}",
                s.file_name,
                s.interactions,
                s.positives,
                s.tasks,
                human_bytes(s.bytes)
            )?;
        }
        Ok(())
    }
}
