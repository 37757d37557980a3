//! Reading a directory of committed shards: every `*.mcap` sorted by name;
//! `*.mcap.tmp` files (open or abandoned writers) are never read.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::index::{TaskCounts, TaskSummary};
use crate::reader::{GroundTruthRecord, ShardReader, ShardRecord};

/// The committed shards in `dir`, sorted by file name.
///
/// # Errors
/// [`Error::Io`] if the directory cannot be listed.
pub fn committed_shards(dir: impl AsRef<Path>) -> Result<Vec<PathBuf>> {
    let dir = dir.as_ref();
    let mut paths = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))? {
        let entry = entry.map_err(|e| Error::io(dir, e))?;
        let path = entry.path();
        let is_shard = path.extension().is_some_and(|e| e == "mcap")
            && entry
                .file_type()
                .map_err(|e| Error::io(&path, e))?
                .is_file();
        if is_shard {
            paths.push(path);
        }
    }
    paths.sort();
    Ok(paths)
}

/// All committed shards of a directory, opened.
pub struct ShardDir {
    shards: Vec<ShardReader>,
}

impl ShardDir {
    /// Opens every committed shard of `dir` (see [`committed_shards`]).
    ///
    /// # Errors
    /// The first shard that fails to open, or a listing error.
    pub fn open(dir: impl AsRef<Path>) -> Result<Self> {
        let shards = committed_shards(dir)?
            .into_iter()
            .map(ShardReader::open)
            .collect::<Result<_>>()?;
        Ok(Self { shards })
    }

    /// The shards, sorted by file name.
    #[must_use]
    pub fn shards(&self) -> &[ShardReader] {
        &self.shards
    }

    /// Every interaction of every shard, shard by shard in name order.
    pub fn interactions(&self) -> impl Iterator<Item = Result<ShardRecord>> + '_ {
        self.shards.iter().flat_map(ShardReader::interactions)
    }

    /// EVALUATION ONLY: every interaction's ground truth (see
    /// [`ShardReader::ground_truth`]).
    pub fn ground_truth(&self) -> impl Iterator<Item = Result<GroundTruthRecord>> + '_ {
        self.shards.iter().flat_map(ShardReader::ground_truth)
    }

    /// The tasks of all shards with their counts summed, sorted by id.
    ///
    /// # Errors
    /// As [`ShardReader::tasks`].
    pub fn tasks(&self) -> Result<Vec<TaskSummary>> {
        let mut counts = TaskCounts::default();
        for shard in &self.shards {
            for t in shard.tasks()? {
                counts.add_task(&t.task_id);
                if let Some(sum) = counts.tasks.get_mut(&t.task_id) {
                    sum.interactions += t.interactions;
                    sum.positives += t.positives;
                }
            }
        }
        Ok(counts.summaries())
    }
}
