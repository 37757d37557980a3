//! [`ShardReader`]: the trainer's reader of one committed shard, memory
//! mapped, streaming interactions in file order with their task resolved.

use std::collections::HashMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use mcap::Summary;
use memmap2::Mmap;
use serde::Serialize;

use crate::decode;
use crate::error::{Error, Result};
use crate::group::{Event, GroupMeta};
use crate::index::{self, TaskCounts, TaskSummary};
use crate::record::{GroundTruth, Interaction, TaskObservation};
use crate::stream::{Groups, Messages, keep_all, keep_meta};
use crate::topic::Topic;
use crate::writer::ShardPosition;

/// The MCAP magic bytes every shard starts (and ends) with.
pub(crate) const MCAP_MAGIC: &[u8] = b"\x89MCAP0\r\n";

/// One interaction read back, with its task's observation.
#[derive(Clone, Debug)]
pub struct ShardRecord {
    /// Where it was read from.
    pub position: ShardPosition,
    /// Its task's observation (shared by all interactions of the task in
    /// the shard).
    pub task: Arc<TaskObservation>,
    /// The interaction.
    pub interaction: Interaction,
}

/// One interaction's ground truth: EVALUATION ONLY.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GroundTruthRecord {
    /// Where the interaction was read from.
    pub position: ShardPosition,
    /// The interaction's round (for comparing random and adaptive rounds).
    pub round: u32,
    /// The interaction's label.
    pub label: bool,
    /// The simulator's ground truth.
    pub ground_truth: GroundTruth,
}

/// A committed shard: memory-mapped from a file, or held in memory (fetched
/// from an object store).
pub struct ShardReader {
    path: PathBuf,
    mmap: ShardBytes,
    summary: Summary,
}

/// A shard's bytes, wherever they came from.
enum ShardBytes {
    Mapped(Mmap),
    Owned(bytes::Bytes),
}

impl std::ops::Deref for ShardBytes {
    type Target = [u8];

    fn deref(&self) -> &[u8] {
        match self {
            Self::Mapped(m) => m,
            Self::Owned(b) => b,
        }
    }
}

/// Memory-maps `path` after checking it is a non-empty regular file that
/// starts with the MCAP magic.
pub(crate) fn map_shard(path: &Path) -> Result<Mmap> {
    let file = File::open(path).map_err(|e| Error::io(path, e))?;
    let meta = file.metadata().map_err(|e| Error::io(path, e))?;
    let not_a_shard = |reason: &str| Error::NotAShard {
        path: path.to_owned(),
        reason: reason.to_owned(),
    };
    if !meta.is_file() {
        return Err(not_a_shard("not a regular file"));
    }
    if meta.len() == 0 {
        return Err(not_a_shard("empty file"));
    }
    // SAFETY: shards are immutable once committed (written under a `.tmp`
    // name and renamed); a file truncated under the map would fault, which
    // the commit protocol rules out for committed shards and which recovery
    // of a live `.tmp` must accept.
    #[allow(unsafe_code)]
    let mmap = unsafe { Mmap::map(&file) }.map_err(|e| Error::io(path, e))?;
    if !mmap.starts_with(MCAP_MAGIC) {
        return Err(not_a_shard("wrong magic (not an MCAP file)"));
    }
    Ok(mmap)
}

impl ShardReader {
    /// Opens a committed shard.
    ///
    /// # Errors
    /// [`Error::NotAShard`] for an empty file or one that is not MCAP;
    /// [`Error::Truncated`] for a file without a valid summary and footer
    /// (an unfinished `.tmp` or a copy cut short: use [`crate::recover()`]).
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref().to_owned();
        let mmap = map_shard(&path)?;
        Self::new(path, ShardBytes::Mapped(mmap))
    }

    /// A committed shard held in memory; `name` (a path or URL) is what
    /// errors and [`ShardReader::file_name`] name.
    ///
    /// # Errors
    /// As [`ShardReader::open`].
    pub fn from_bytes(name: impl Into<PathBuf>, data: bytes::Bytes) -> Result<Self> {
        let path = name.into();
        if data.is_empty() {
            return Err(Error::NotAShard {
                path,
                reason: "empty object".to_owned(),
            });
        }
        if !data.starts_with(MCAP_MAGIC) {
            return Err(Error::NotAShard {
                path,
                reason: "wrong magic (not an MCAP file)".to_owned(),
            });
        }
        Self::new(path, ShardBytes::Owned(data))
    }

    fn new(path: PathBuf, mmap: ShardBytes) -> Result<Self> {
        let truncated = |reason: String| Error::Truncated {
            path: path.clone(),
            reason,
        };
        if !crate::guard::summary_fits(&mmap) {
            return Err(truncated(
                "a record of the summary section claims more bytes than it holds".to_owned(),
            ));
        }
        let summary = match Summary::read(&mmap) {
            Ok(Some(summary)) => summary,
            Ok(None) => return Err(truncated("no summary section".to_owned())),
            Err(e) => return Err(truncated(e.to_string())),
        };
        Ok(Self {
            path,
            mmap,
            summary,
        })
    }

    /// The shard's path.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The shard's file name, as [`ShardPosition`]s name it.
    #[must_use]
    pub fn file_name(&self) -> String {
        self.path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    }

    /// The file size in bytes.
    #[must_use]
    pub fn bytes(&self) -> u64 {
        self.mmap.len() as u64
    }

    /// The shard's bytes, as stored (for checksums).
    #[must_use]
    pub fn raw(&self) -> &[u8] {
        &self.mmap
    }

    /// The first and last message log times, ns, from the summary.
    #[must_use]
    pub fn time_range_ns(&self) -> Option<(u64, u64)> {
        self.summary
            .stats
            .as_ref()
            .filter(|s| s.message_count > 0)
            .map(|s| (s.message_start_time, s.message_end_time))
    }

    /// The number of interactions (from the summary's message counts).
    #[must_use]
    pub fn interaction_count(&self) -> u64 {
        let Some(stats) = &self.summary.stats else {
            return 0;
        };
        self.summary
            .channels
            .iter()
            .filter(|(_, c)| c.topic == Topic::InteractionMeta.name())
            .map(|(id, _)| stats.channel_message_counts.get(id).copied().unwrap_or(0))
            .sum()
    }

    /// The shard's tasks with their interaction and positive counts, sorted
    /// by task id: from the index the writer stores, or by a scan of the
    /// meta messages when there is none.
    ///
    /// # Errors
    /// MCAP or message errors of the scan.
    pub fn tasks(&self) -> Result<Vec<TaskSummary>> {
        for idx in &self.summary.metadata_indexes {
            if idx.name == index::INDEX_NAME
                && crate::guard::record_at_fits(&self.mmap, idx.offset, idx.length)
                && let Some(tasks) = mcap::read::metadata(&self.mmap, idx)
                    .ok()
                    .as_ref()
                    .and_then(index::parse)
            {
                return Ok(tasks);
            }
        }
        self.scan_tasks()
    }

    /// [`ShardReader::tasks`] by reading every meta message.
    ///
    /// # Errors
    /// MCAP or message errors.
    pub fn scan_tasks(&self) -> Result<Vec<TaskSummary>> {
        let mut counts = TaskCounts::default();
        for event in self.groups(keep_meta)? {
            match self.check(event?)? {
                Some(GroupMeta::Task(m)) => counts.add_task(&m.task_id),
                Some(GroupMeta::Interaction(m)) => counts.add_interaction(&m.task_id, m.label),
                None => {}
            }
        }
        Ok(counts.summaries())
    }

    fn groups(&self, keep: fn(Topic) -> bool) -> Result<Groups<'_>> {
        Ok(Groups::new(
            &self.path,
            Messages::new(&self.mmap, false),
            keep,
        ))
    }

    /// The meta of a complete group, `None` for an incomplete one (dropped:
    /// a committed shard has none, but a reader never returns half an
    /// interaction), an error for a malformed one.
    fn check(&self, event: Event) -> Result<Option<GroupMeta>> {
        match event {
            Event::Complete(g) => Ok(Some(g.meta)),
            Event::Incomplete { .. } => Ok(None),
            Event::Malformed { topic, reason } => Err(self.bad(topic, reason)),
        }
    }

    fn bad(&self, topic: Topic, reason: String) -> Error {
        Error::BadMessage {
            path: self.path.clone(),
            topic: topic.name().to_owned(),
            reason,
        }
    }

    /// The complete groups of the topics `keep` accepts, in file order:
    /// incomplete ones are dropped (a reader never returns half an
    /// interaction), malformed ones and read errors come as errors.
    fn complete_groups(
        &self,
        keep: fn(Topic) -> bool,
    ) -> Box<dyn Iterator<Item = Result<Box<crate::group::RawGroup>>> + '_> {
        let groups = match self.groups(keep) {
            Ok(g) => g,
            Err(e) => return Box::new(std::iter::once(Err(e))),
        };
        Box::new(groups.filter_map(move |event| match event {
            Ok(Event::Complete(group)) => Some(Ok(group)),
            Ok(Event::Incomplete { .. }) => None,
            Ok(Event::Malformed { topic, reason }) => Some(Err(self.bad(topic, reason))),
            Err(e) => Some(Err(e)),
        }))
    }

    /// Streams the interactions in file order, each with its task's
    /// observation. Incomplete interactions are skipped (see the crate
    /// docs); ground truth is not decoded.
    ///
    /// # Errors
    /// Each item is an error if the stream or a message is corrupt; the
    /// iterator ends after a stream error.
    pub fn interactions(&self) -> impl Iterator<Item = Result<ShardRecord>> + '_ {
        let mut tasks: HashMap<String, Arc<TaskObservation>> = HashMap::new();
        let file_name = self.file_name();
        Box::new(self.complete_groups(keep_all).filter_map(move |group| {
            let group = match group {
                Ok(g) => g,
                Err(e) => return Some(Err(e)),
            };
            match &group.meta {
                GroupMeta::Task(meta) => match decode::task(&group, meta) {
                    Ok(obs) => {
                        tasks.insert(meta.task_id.clone(), Arc::new(obs));
                        None
                    }
                    Err((topic, reason)) => Some(Err(self.bad(topic, reason))),
                },
                GroupMeta::Interaction(meta) => {
                    let Some(task) = tasks.get(&meta.task_id) else {
                        return Some(Err(self.bad(
                            Topic::InteractionMeta,
                            format!("task {:?} has no observation before it", meta.task_id),
                        )));
                    };
                    Some(
                        decode::interaction(&group, meta)
                            .map(|interaction| ShardRecord {
                                position: ShardPosition {
                                    shard_file_name: file_name.clone(),
                                    index_in_shard: meta.index_in_shard,
                                },
                                task: Arc::clone(task),
                                interaction,
                            })
                            .map_err(|(topic, reason)| self.bad(topic, reason)),
                    )
                }
            }
        }))
    }

    /// EVALUATION ONLY: the simulator's ground truth of each complete
    /// interaction, in file order. Training code must not call this; the
    /// channel is `/eval_only/ground_truth` so that a mistake shows.
    ///
    /// # Errors
    /// As [`ShardReader::interactions`].
    pub fn ground_truth(&self) -> impl Iterator<Item = Result<GroundTruthRecord>> + '_ {
        let file_name = self.file_name();
        Box::new(
            self.complete_groups(|t| t.is_meta() || t == Topic::GroundTruth)
                .filter_map(move |group| {
                    let group = match group {
                        Ok(g) => g,
                        Err(e) => return Some(Err(e)),
                    };
                    let GroupMeta::Interaction(meta) = &group.meta else {
                        return None;
                    };
                    Some(
                        decode::ground_truth(&group)
                            .map(|ground_truth| GroundTruthRecord {
                                position: ShardPosition {
                                    shard_file_name: file_name.clone(),
                                    index_in_shard: meta.index_in_shard,
                                },
                                round: meta.round,
                                label: meta.label,
                                ground_truth,
                            })
                            .map_err(|(topic, reason)| self.bad(topic, reason)),
                    )
                }),
        )
    }
}
