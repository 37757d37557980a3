//! One shard file being written: channels, the per-shard task set and
//! index, and the commit protocol (`.tmp`, flush, fsync, rename, fsync dir).

use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use mcap::records::MessageHeader;
use mcap::{Compression, WriteOptions};
use prost::Message;

use crate::codec::{cloud, image, transform, voxel};
use crate::counting::CountingWriter;
use crate::error::{Error, Result};
use crate::group::RawMessage;
use crate::index::{TaskCounts, TaskSummary};
use crate::meta::{GroundTruthJson, InteractionMeta, TaskMeta};
use crate::record::{GripperPose, GroundTruth, Interaction, TaskObservation};
use crate::schema::schema_record;
use crate::topic::Topic;

/// The gap of log time between consecutive interactions, so that each
/// interaction's messages occupy their own time range.
pub(crate) const INTERACTION_GAP_NS: u64 = 1_000_000;

/// How a shard file is written.
#[derive(Clone, Copy, Debug)]
pub(crate) struct FileOptions {
    pub chunk_bytes: u64,
    pub compression_level: u32,
}

/// A committed shard, as the writer and recovery report it.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct ShardInfo {
    /// The committed file (`*.mcap`).
    pub path: PathBuf,
    /// Its file name, what [`crate::ShardPosition`]s name.
    pub file_name: String,
    /// How many interactions it holds.
    pub interactions: u32,
    /// Its size in bytes.
    pub bytes: u64,
    /// Its tasks, sorted by id, with their interaction counts.
    pub tasks: Vec<TaskSummary>,
}

/// The `.tmp` path that `final_path` is written under until committed.
pub(crate) fn tmp_path(final_path: &Path) -> PathBuf {
    let mut s = final_path.as_os_str().to_owned();
    s.push(".tmp");
    PathBuf::from(s)
}

/// An open shard file.
pub(crate) struct ShardFile {
    writer: mcap::Writer<CountingWriter>,
    channels: BTreeMap<Topic, u16>,
    tmp_path: PathBuf,
    final_path: PathBuf,
    counts: TaskCounts,
    next_task_ordinal: u32,
    interactions: u32,
    /// The log time of the next message, ns; see [`crate`]'s `# Layout`.
    pub clock_ns: u64,
    scratch: Vec<u8>,
    len: Arc<AtomicU64>,
}

impl ShardFile {
    /// Creates `final_path` + `.tmp` (which must not exist, nor the final
    /// file) and declares every schema and channel.
    pub(crate) fn create(final_path: PathBuf, options: FileOptions, clock_ns: u64) -> Result<Self> {
        if final_path.exists() {
            return Err(Error::AlreadyExists(final_path));
        }
        let tmp_path = tmp_path(&final_path);
        let file = OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp_path)
            .map_err(|e| {
                if e.kind() == std::io::ErrorKind::AlreadyExists {
                    Error::AlreadyExists(tmp_path.clone())
                } else {
                    Error::io(&tmp_path, e)
                }
            })?;
        let mcap_err = |e| Error::mcap(&tmp_path, e);
        let counting = CountingWriter::new(file);
        let len = counting.len_handle();
        let mut writer = WriteOptions::new()
            .compression(Some(Compression::Zstd))
            .compression_level(options.compression_level)
            .chunk_size(Some(options.chunk_bytes))
            .library(concat!("actaim-shards ", env!("CARGO_PKG_VERSION")))
            .create(counting)
            .map_err(mcap_err)?;
        let mut channels = BTreeMap::new();
        for topic in Topic::ALL {
            let schema = schema_record(topic.schema());
            let schema_id = writer
                .add_schema(&schema.name, &schema.encoding, &schema.data)
                .map_err(mcap_err)?;
            let mut metadata = BTreeMap::new();
            if topic == Topic::GroundTruth {
                metadata.insert("evaluation_only".to_owned(), "true".to_owned());
            }
            let id = writer
                .add_channel(schema_id, topic.name(), topic.message_encoding(), &metadata)
                .map_err(mcap_err)?;
            channels.insert(topic, id);
        }
        Ok(Self {
            writer,
            channels,
            tmp_path,
            final_path,
            counts: TaskCounts::default(),
            next_task_ordinal: 0,
            interactions: 0,
            clock_ns,
            scratch: Vec::new(),
            len,
        })
    }

    /// The committed file's name.
    pub(crate) fn file_name(&self) -> String {
        self.final_path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    }

    /// Bytes written so far (finished chunks; the open chunk is not counted).
    pub(crate) fn bytes(&self) -> u64 {
        self.len.load(Ordering::Relaxed)
    }

    /// How many interactions so far.
    pub(crate) fn interactions(&self) -> u32 {
        self.interactions
    }

    /// Whether the task has been written to this file.
    pub(crate) fn has_task(&self, task_id: &str) -> bool {
        self.counts.tasks.contains_key(task_id)
    }

    /// Writes one message.
    pub(crate) fn write_raw(
        &mut self,
        topic: Topic,
        sequence: u32,
        log_time: u64,
        data: &[u8],
    ) -> Result<()> {
        self.write_raw_at(topic, sequence, log_time, log_time, data)
    }

    fn write_raw_at(
        &mut self,
        topic: Topic,
        sequence: u32,
        log_time: u64,
        publish_time: u64,
        data: &[u8],
    ) -> Result<()> {
        let channel_id = self.channels[&topic];
        self.writer
            .write_to_known_channel(
                &MessageHeader {
                    channel_id,
                    sequence,
                    log_time,
                    publish_time,
                },
                data,
            )
            .map_err(|e| Error::mcap(&self.tmp_path, e))
    }

    fn write_proto(
        &mut self,
        topic: Topic,
        sequence: u32,
        log_time: u64,
        msg: &impl Message,
    ) -> Result<()> {
        let mut buf = std::mem::take(&mut self.scratch);
        buf.clear();
        // Encoding into a Vec cannot run out of space.
        let _ = msg.encode(&mut buf);
        let result = self.write_raw(topic, sequence, log_time, &buf);
        self.scratch = buf;
        result
    }

    fn write_json(
        &mut self,
        topic: Topic,
        sequence: u32,
        log_time: u64,
        value: &impl serde::Serialize,
    ) -> Result<()> {
        let data = serde_json::to_vec(value).map_err(|e| Error::InvalidRecord(e.to_string()))?;
        self.write_raw(topic, sequence, log_time, &data)
    }

    /// Writes a task's group (the caller has validated `obs`).
    pub(crate) fn write_task(&mut self, obs: &TaskObservation) -> Result<()> {
        let ordinal = self.next_task_ordinal;
        let meta = TaskMeta::new(obs, ordinal)?;
        let t = self.clock_ns;
        self.write_proto(
            Topic::TaskDepth,
            ordinal,
            t,
            &image::depth_message(&obs.depth_before, t),
        )?;
        self.write_proto(
            Topic::TaskLabels,
            ordinal,
            t,
            &image::label_message(&obs.depth_before, t),
        )?;
        self.write_proto(Topic::TaskCloud, ordinal, t, &cloud::message(&obs.cloud, t))?;
        self.write_proto(Topic::TaskTsdf, ordinal, t, &voxel::message(&obs.tsdf, t))?;
        self.write_json(Topic::TaskMeta, ordinal, t, &meta)?;
        self.next_task_ordinal += 1;
        self.counts.add_task(&meta.task_id);
        Ok(())
    }

    /// Writes an interaction's group with its (subsampled) poses; returns
    /// its index in the shard.
    pub(crate) fn write_interaction(
        &mut self,
        interaction: &Interaction,
        poses: &[GripperPose],
        gt: &GroundTruth,
    ) -> Result<u32> {
        let index = self.interactions;
        // Everything that can fail on bad values is built before the first
        // message, so a rejected record leaves no half group behind.
        let meta = InteractionMeta::new(interaction, index, poses)?;
        let gt_json = GroundTruthJson::new(gt, index)?;
        let t0 = self.clock_ns;
        let offset_ns = |t_s: f32| -> u64 {
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)] // finite, clamped
            let ns = (f64::from(t_s.max(0.0)) * 1e9).round().min(1e15) as u64;
            ns
        };
        let end = t0 + poses.iter().map(|p| offset_ns(p.t_s)).max().unwrap_or(0);
        for pose in poses {
            let t = t0 + offset_ns(pose.t_s);
            self.write_proto(Topic::Gripper, index, t, &transform::message(pose, t))?;
        }
        let depth = &interaction.depth_after;
        self.write_proto(
            Topic::InteractionDepth,
            index,
            end,
            &image::depth_message(depth, end),
        )?;
        self.write_proto(
            Topic::InteractionLabels,
            index,
            end,
            &image::label_message(depth, end),
        )?;
        self.write_json(Topic::GroundTruth, index, end, &gt_json)?;
        self.write_json(Topic::InteractionMeta, index, end, &meta)?;
        self.clock_ns = end + INTERACTION_GAP_NS;
        self.interactions += 1;
        self.counts
            .add_interaction(&interaction.task_id, interaction.label);
        Ok(index)
    }

    /// Copies a complete group's messages as they are (recovery).
    pub(crate) fn write_group(&mut self, messages: &[RawMessage]) -> Result<()> {
        for m in messages {
            self.write_raw_at(m.topic, m.sequence, m.log_time, m.publish_time, &m.data)?;
        }
        Ok(())
    }

    /// Counts a copied group in the index (recovery).
    pub(crate) fn count_task(&mut self, task_id: &str) {
        self.counts.add_task(task_id);
        self.next_task_ordinal += 1;
    }

    /// Counts a copied interaction in the index (recovery).
    pub(crate) fn count_interaction(&mut self, task_id: &str, label: bool) {
        self.counts.add_interaction(task_id, label);
        self.interactions += 1;
    }

    /// Writes the index and summary, flushes, fsyncs, renames the `.tmp`
    /// to its final name and fsyncs the directory.
    pub(crate) fn commit(mut self) -> Result<ShardInfo> {
        let tmp = self.tmp_path.clone();
        let mcap_err = |e| Error::mcap(&tmp, e);
        self.writer
            .write_metadata(&self.counts.to_metadata())
            .map_err(mcap_err)?;
        self.writer.finish().map_err(mcap_err)?;
        let counting = self.writer.into_inner();
        let bytes = counting.len();
        let file = counting.into_file().map_err(|e| Error::io(&tmp, e))?;
        file.sync_all().map_err(|e| Error::io(&tmp, e))?;
        drop(file);
        if self.final_path.exists() {
            return Err(Error::AlreadyExists(self.final_path));
        }
        std::fs::rename(&tmp, &self.final_path).map_err(|e| Error::io(&tmp, e))?;
        sync_parent(&self.final_path)?;
        Ok(ShardInfo {
            file_name: self
                .final_path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
            path: self.final_path,
            interactions: self.interactions,
            bytes,
            tasks: self.counts.summaries(),
        })
    }
}

/// Fsyncs the directory holding `path`, so that a rename survives a crash.
fn sync_parent(path: &Path) -> Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    File::open(dir)
        .and_then(|d| d.sync_all())
        .map_err(|e| Error::io(dir, e))
}
