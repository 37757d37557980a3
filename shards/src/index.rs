//! The shard index: per task, how many interactions and positives a shard
//! holds, written as an MCAP metadata record at finish so that `tasks()`
//! and `inspect` need not decompress the shard.

use std::collections::BTreeMap;

use mcap::records::Metadata;
use serde::{Deserialize, Serialize};

/// The name of the metadata record that holds the index.
pub(crate) const INDEX_NAME: &str = "actaim.shard_index";

/// The format version written into the index.
pub(crate) const FORMAT_VERSION: &str = "1";

/// The interactions of one task in one shard (or a set of shards).
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TaskSummary {
    /// The task's id, e.g. `"door_3/s1/v2"`.
    pub task_id: String,
    /// How many interactions of the task.
    pub interactions: u64,
    /// How many of them are labelled positive.
    pub positives: u64,
}

/// Counts interactions per task, as the writer, recovery and scans do.
#[derive(Clone, Debug, Default)]
pub(crate) struct TaskCounts {
    pub tasks: BTreeMap<String, TaskSummary>,
}

impl TaskCounts {
    /// Registers a task (possibly without interactions yet).
    pub(crate) fn add_task(&mut self, task_id: &str) {
        self.tasks
            .entry(task_id.to_owned())
            .or_insert_with(|| TaskSummary {
                task_id: task_id.to_owned(),
                ..TaskSummary::default()
            });
    }

    /// Counts one interaction.
    pub(crate) fn add_interaction(&mut self, task_id: &str, label: bool) {
        self.add_task(task_id);
        if let Some(t) = self.tasks.get_mut(task_id) {
            t.interactions += 1;
            t.positives += u64::from(label);
        }
    }

    /// The total number of interactions.
    pub(crate) fn interactions(&self) -> u64 {
        self.tasks.values().map(|t| t.interactions).sum()
    }

    /// The summaries sorted by task id.
    pub(crate) fn summaries(&self) -> Vec<TaskSummary> {
        self.tasks.values().cloned().collect()
    }

    /// The metadata record of this index.
    pub(crate) fn to_metadata(&self) -> Metadata {
        let mut metadata = BTreeMap::new();
        metadata.insert("format_version".to_owned(), FORMAT_VERSION.to_owned());
        metadata.insert("interactions".to_owned(), self.interactions().to_string());
        metadata.insert(
            "tasks".to_owned(),
            serde_json::to_string(&self.summaries()).unwrap_or_else(|_| "[]".to_owned()),
        );
        Metadata {
            name: INDEX_NAME.to_owned(),
            metadata,
        }
    }
}

/// The task summaries of an index record, `None` if it is not one this
/// crate can read (a reader then scans instead).
pub(crate) fn parse(metadata: &Metadata) -> Option<Vec<TaskSummary>> {
    if metadata.name != INDEX_NAME
        || metadata.metadata.get("format_version").map(String::as_str) != Some(FORMAT_VERSION)
    {
        return None;
    }
    serde_json::from_str(metadata.metadata.get("tasks")?).ok()
}
