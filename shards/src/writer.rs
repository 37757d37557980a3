//! [`ShardWriter`]: the worker's writer, which rotates shard files by size
//! and commits each one atomically.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use serde::{Deserialize, Serialize};

use crate::codec::image;
use crate::error::{Error, Result};
use crate::record::{
    GroundTruth, Interaction, MAX_GRIPPER_POSES, TaskObservation, subsample_trajectory,
};
use crate::shard_file::{FileOptions, ShardFile, ShardInfo};

/// Where an interaction was written: what the worker reports to the
/// coordinator.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct ShardPosition {
    /// The shard's committed file name, e.g. `"w3-000002.mcap"`.
    pub shard_file_name: String,
    /// The interaction's index within the shard, from 0 in file order.
    pub index_in_shard: u32,
}

/// How a [`ShardWriter`] writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ShardWriterOptions {
    /// Start a new shard before the next interaction once a shard's written
    /// size reaches this. A shard can exceed it by about one compressed
    /// chunk plus the summary.
    pub max_bytes: u64,
    /// The MCAP chunk size before compression: the unit lost when a writer
    /// crashes, and the unit a reader decompresses.
    pub chunk_bytes: u64,
    /// The zstd level (0 = zstd's default, 3).
    pub compression_level: u32,
    /// The log time of the first message, ns since the epoch; `None` = now.
    pub start_time_ns: Option<u64>,
}

impl Default for ShardWriterOptions {
    /// 256 MiB shards of 1 MiB zstd chunks starting now.
    fn default() -> Self {
        Self {
            max_bytes: 256 << 20,
            chunk_bytes: 1 << 20,
            compression_level: 0,
            start_time_ns: None,
        }
    }
}

/// A task the writer can (re)write: kept while it was used in the current
/// or the previous shard.
struct CachedTask {
    observation: TaskObservation,
    /// The number of the last shard that wrote or registered the task.
    last_shard: u32,
}

/// Writes interactions into size-rotated shards `{prefix}-{n:06}.mcap` in one
/// directory.
///
/// Each shard is written as `….mcap.tmp` and only renamed to `….mcap`
/// (after flush and fsync, then an fsync of the directory) when it is
/// complete: by rotation or by [`ShardWriter::finish`]. A writer dropped
/// without `finish` leaves its open shard as `.tmp`, which no reader of
/// committed shards looks at (`recover` can salvage it). Prefixes must be
/// unique per writer: an existing file is never overwritten.
pub struct ShardWriter {
    dir: PathBuf,
    prefix: String,
    options: ShardWriterOptions,
    current: Option<ShardFile>,
    /// The number of the current (or next) shard.
    shard_number: u32,
    tasks: HashMap<String, CachedTask>,
    /// Shards committed by rotation and not yet handed out.
    committed: Vec<ShardInfo>,
    /// The log time of the next message, carried across rotation so that a
    /// writer's shards follow each other in time.
    clock_ns: u64,
}

impl ShardWriter {
    /// A writer of shards of about `max_bytes` into `dir` (created if
    /// missing), with the other options at their defaults. No file is
    /// created before the first interaction.
    ///
    /// # Errors
    /// [`Error::InvalidRecord`] for an empty prefix or one with a path
    /// separator; [`Error::Io`] if `dir` cannot be created.
    pub fn create(dir: impl AsRef<Path>, prefix: &str, max_bytes: u64) -> Result<Self> {
        Self::with_options(
            dir,
            prefix,
            ShardWriterOptions {
                max_bytes,
                ..ShardWriterOptions::default()
            },
        )
    }

    /// A writer with explicit options (see [`ShardWriter::create`]).
    ///
    /// # Errors
    /// As [`ShardWriter::create`].
    pub fn with_options(
        dir: impl AsRef<Path>,
        prefix: &str,
        options: ShardWriterOptions,
    ) -> Result<Self> {
        if prefix.is_empty() || prefix.contains(['/', '\\']) {
            return Err(Error::InvalidRecord(format!(
                "shard prefix {prefix:?} must be a non-empty file name"
            )));
        }
        let dir = dir.as_ref().to_owned();
        std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
        let clock_ns = options.start_time_ns.unwrap_or_else(|| {
            SystemTime::now()
                .duration_since(UNIX_EPOCH)
                .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
        });
        Ok(Self {
            dir,
            prefix: prefix.to_owned(),
            options,
            current: None,
            shard_number: 0,
            tasks: HashMap::new(),
            committed: Vec::new(),
            clock_ns,
        })
    }

    /// Registers a task's observation. It is written into a shard right
    /// before that shard's first interaction of the task, once per shard,
    /// and again into the next shard after a rotation. Registering a known
    /// task id again is cheap and keeps the first observation, so a worker
    /// may call this before every batch.
    ///
    /// # Errors
    /// [`Error::InvalidRecord`] if the observation's buffers are
    /// inconsistent (image sizes, TSDF size) or its scalars not finite.
    pub fn write_task(&mut self, observation: &TaskObservation) -> Result<()> {
        let task_id = observation.task.task_id();
        if let Some(cached) = self.tasks.get_mut(&task_id) {
            cached.last_shard = self.shard_number;
            return Ok(());
        }
        check_task(observation)?;
        // Fails early on non-finite scalars rather than at the first
        // interaction.
        crate::meta::TaskMeta::new(observation, 0)?;
        self.tasks.insert(
            task_id,
            CachedTask {
                observation: observation.clone(),
                last_shard: self.shard_number,
            },
        );
        Ok(())
    }

    /// Writes one interaction and its ground truth (on the evaluation-only
    /// channel), rotating first if the current shard is full. Trajectories
    /// longer than [`MAX_GRIPPER_POSES`] are subsampled.
    ///
    /// # Errors
    /// [`Error::UnknownTask`] if the task was not registered (or was
    /// evicted: not used in this shard or the previous one);
    /// [`Error::InvalidRecord`] for inconsistent images, non-finite values,
    /// or ground truth of another action; I/O and MCAP errors. A rejected
    /// record writes nothing.
    pub fn write_interaction(
        &mut self,
        interaction: &Interaction,
        ground_truth: &GroundTruth,
    ) -> Result<ShardPosition> {
        if ground_truth.task_id != interaction.task_id
            || ground_truth.action_index != interaction.action_index
        {
            return Err(Error::InvalidRecord(format!(
                "ground truth of {}#{} given for interaction {}#{}",
                ground_truth.task_id,
                ground_truth.action_index,
                interaction.task_id,
                interaction.action_index
            )));
        }
        match self.tasks.get_mut(&interaction.task_id) {
            // Marked before a rotation, so that rotation carries it on.
            Some(cached) => cached.last_shard = self.shard_number,
            None => return Err(Error::UnknownTask(interaction.task_id.clone())),
        }
        image::check(&interaction.depth_after, "depth_after")?;
        if interaction
            .gripper_trajectory
            .iter()
            .any(|p| !p.t_s.is_finite() || p.t_s < 0.0)
        {
            return Err(Error::InvalidRecord(
                "gripper pose times must be finite and >= 0".to_owned(),
            ));
        }
        if let Some(file) = &self.current
            && file.bytes() >= self.options.max_bytes
            && file.interactions() > 0
        {
            self.rotate()?;
        }
        let number = self.shard_number;
        let file = match &mut self.current {
            Some(file) => file,
            None => {
                let path = self.dir.join(format!("{}-{number:06}.mcap", self.prefix));
                let options = FileOptions {
                    chunk_bytes: self.options.chunk_bytes,
                    compression_level: self.options.compression_level,
                };
                self.current
                    .insert(ShardFile::create(path, options, self.clock_ns)?)
            }
        };
        let Some(cached) = self.tasks.get_mut(&interaction.task_id) else {
            return Err(Error::UnknownTask(interaction.task_id.clone()));
        };
        cached.last_shard = number;
        if !file.has_task(&interaction.task_id) {
            file.write_task(&cached.observation)?;
        }
        let poses = subsample_trajectory(&interaction.gripper_trajectory, MAX_GRIPPER_POSES);
        let index_in_shard = file.write_interaction(interaction, &poses, ground_truth)?;
        self.clock_ns = file.clock_ns;
        Ok(ShardPosition {
            shard_file_name: file.file_name(),
            index_in_shard,
        })
    }

    /// The file name the next interaction would most likely be written to
    /// (the open shard's, or the next one's).
    #[must_use]
    pub fn current_file_name(&self) -> String {
        self.current.as_ref().map_or_else(
            || format!("{}-{:06}.mcap", self.prefix, self.shard_number),
            ShardFile::file_name,
        )
    }

    /// The shards committed by rotation since the last call: the worker can
    /// commit them with the coordinator while it goes on writing.
    pub fn take_committed(&mut self) -> Vec<ShardInfo> {
        std::mem::take(&mut self.committed)
    }

    /// Commits the open shard (if it holds any interaction; an empty one is
    /// deleted) and returns every committed shard not yet handed out by
    /// [`ShardWriter::take_committed`], in order.
    ///
    /// # Errors
    /// I/O and MCAP errors of the commit.
    pub fn finish(mut self) -> Result<Vec<ShardInfo>> {
        self.close_current()?;
        Ok(std::mem::take(&mut self.committed))
    }

    fn close_current(&mut self) -> Result<()> {
        if let Some(file) = self.current.take() {
            self.shard_number += 1;
            self.committed.push(file.commit()?);
        }
        Ok(())
    }

    fn rotate(&mut self) -> Result<()> {
        self.close_current()?;
        let keep_from = self.shard_number.saturating_sub(1);
        // Tasks not used in the shard just committed are not carried on.
        self.tasks.retain(|_, t| t.last_shard >= keep_from);
        Ok(())
    }
}

/// Checks the buffers of a task observation.
fn check_task(obs: &TaskObservation) -> Result<()> {
    image::check(&obs.depth_before, "depth_before")?;
    let c = &obs.camera;
    if (c.width, c.height) != (obs.depth_before.width, obs.depth_before.height) {
        return Err(Error::InvalidRecord(format!(
            "camera {}x{} but depth_before {}x{}",
            c.width, c.height, obs.depth_before.width, obs.depth_before.height
        )));
    }
    let t = &obs.tsdf;
    let cells = t.resolution.pow(3);
    if t.resolution == 0
        || t.resolution > actaim_camera::tsdf::MAX_RESOLUTION
        || t.values.len() != cells
        || t.weights.len() != cells
    {
        return Err(Error::InvalidRecord(format!(
            "tsdf of resolution {} with {} values and {} weights",
            t.resolution,
            t.values.len(),
            t.weights.len()
        )));
    }
    Ok(())
}
