//! The MCAP shard format of collected interactions: schemas, writer, reader,
//! recovery.
//!
//! A worker hands each executed action to a [`ShardWriter`] as an
//! [`Interaction`] plus its [`GroundTruth`], after registering the task's
//! [`TaskObservation`]; the writer rotates MCAP files by size and commits
//! each atomically. The trainer streams them back with [`ShardReader`] or
//! [`ShardDir`]; [`recover()`] salvages a shard cut short and [`inspect()`]
//! counts what shards hold. This crate never touches the network nor the
//! simulator: it knows only records and files.
//!
//! # Layout
//! One shard is one MCAP file, zstd chunks of ~1 MiB, named
//! `{prefix}-{n:06}.mcap` once committed (`….mcap.tmp` while written).
//! Channels (Foxglove shows the images, cloud, TSDF and gripper without
//! plugins; every other tool sees plain JSON):
//!
//! | topic | schema (encoding) | per | content |
//! |---|---|---|---|
//! | `/task/depth_before` | `foxglove.RawImage` (protobuf) | task | depth before any action, `16UC1` millimetres |
//! | `/task/labels_before` | `foxglove.RawImage` (protobuf) | task | pixel labels of that image, `16UC1` |
//! | `/task/cloud` | `foxglove.PointCloud` (protobuf) | task | object cloud, world frame: `x y z` f32, `label` u16, stride 16 |
//! | `/task/tsdf` | `foxglove.VoxelGrid` (protobuf) | task | TSDF: `tsdf`, `weight` f32 per cell, x fastest |
//! | `/task/meta` | `actaim.TaskMeta` (jsonschema, json) | task | task key, camera, TSDF truncation |
//! | `/interaction/gripper` | `foxglove.FrameTransform` (protobuf) | pose | `world` -> `gripper`, <= 32 per interaction |
//! | `/interaction/depth_after` | `foxglove.RawImage` (protobuf) | interaction | depth after, `16UC1` millimetres |
//! | `/interaction/labels_after` | `foxglove.RawImage` (protobuf) | interaction | pixel labels after, `16UC1` |
//! | `/eval_only/ground_truth` | `actaim.GroundTruth` (jsonschema, json) | interaction | EVALUATION ONLY: joint states, mode |
//! | `/interaction/meta` | `actaim.InteractionMeta` (jsonschema, json) | interaction | ids, action, label, embedding change, pose times |
//!
//! The depth before is stored once per task per shard (every interaction of
//! a task starts from the same state), so an interaction's "depth before"
//! is its task's `/task/depth_before`; a task is re-written into each shard
//! that holds one of its interactions, so every shard stands alone.
//!
//! **Groups.** The messages of one task observation share the MCAP
//! `sequence` number = the task's ordinal in the shard; those of one
//! interaction share `sequence` = its index in the shard. Each group is
//! written contiguously with its meta message last, and the meta says how
//! many gripper poses belong to it. A group is complete when its meta
//! arrives after exactly the parts it announces; readers and recovery
//! **drop incomplete groups** and never return half an interaction.
//!
//! **Time.** Log times are ns since the epoch on a synthetic clock that
//! starts at the writer's creation and advances by each interaction's
//! simulated duration plus 1 ms: a task's messages at the clock, gripper
//! poses at `t0 + t_s`, the interaction's other messages at its end. Log
//! times thus never decrease within a shard, nor from one shard of a writer
//! to the next.
//!
//! **Precision.** Depth round-trips within 0.5 mm (rounded millimetres;
//! 0 = no hit); labels, the cloud, the TSDF, gripper poses, the action and
//! the embedding change round-trip exactly (JSON floats are f32 widened to
//! f64, which parse back to the same f32).
//!
//! **Index.** At commit the writer adds an MCAP metadata record
//! `actaim.shard_index` (per task: interactions and positives), so that
//! [`ShardReader::tasks`] and [`inspect()`] do not decompress; without it they
//! scan.
//!
//! # Modules
//! - [`record`]: the record model ([`TaskKey`], [`TaskObservation`],
//!   [`Interaction`], [`GroundTruth`]).
//! - [`writer`]: [`ShardWriter`], rotation and the commit protocol.
//! - [`reader`] and [`dir`]: [`ShardReader`], [`ShardDir`].
//! - [`recover`](mod@recover), [`inspect`](mod@inspect): the CLI's library side.
//! - Internal: `topic` and `schema` (channels), `codec` (Foxglove
//!   messages), `meta` (JSON messages), `group` and `stream` (grouping a
//!   message stream), `shard_file` (one file being written), `index`.
#![warn(missing_docs)]

mod codec;
mod counting;
mod decode;
pub mod dir;
pub mod error;
mod group;
mod guard;
mod index;
pub mod inspect;
mod meta;
pub mod reader;
pub mod record;
pub mod recover;
mod schema;
mod shard_file;
mod stream;
mod topic;
pub mod writer;

pub use dir::{ShardDir, committed_shards};
pub use error::{Error, Result};
pub use index::TaskSummary;
pub use inspect::{InspectReport, ShardInspect, inspect};
pub use reader::{GroundTruthRecord, ShardReader, ShardRecord};
pub use record::{
    CameraParams, GripperPose, GroundTruth, Interaction, MAX_GRIPPER_POSES, TaskKey,
    TaskObservation, subsample_trajectory,
};
pub use recover::{RecoveryReport, recover};
pub use shard_file::ShardInfo;
pub use writer::{ShardPosition, ShardWriter, ShardWriterOptions};

/// The topic names of the format, for tools that filter channels.
pub mod topics {
    /// Depth before any action, per task.
    pub const TASK_DEPTH_BEFORE: &str = "/task/depth_before";
    /// Pixel labels before any action, per task.
    pub const TASK_LABELS_BEFORE: &str = "/task/labels_before";
    /// The object cloud, per task.
    pub const TASK_CLOUD: &str = "/task/cloud";
    /// The TSDF, per task.
    pub const TASK_TSDF: &str = "/task/tsdf";
    /// Task meta (JSON).
    pub const TASK_META: &str = "/task/meta";
    /// Gripper transforms, per pose.
    pub const INTERACTION_GRIPPER: &str = "/interaction/gripper";
    /// Depth after, per interaction.
    pub const INTERACTION_DEPTH_AFTER: &str = "/interaction/depth_after";
    /// Pixel labels after, per interaction.
    pub const INTERACTION_LABELS_AFTER: &str = "/interaction/labels_after";
    /// Interaction meta (JSON).
    pub const INTERACTION_META: &str = "/interaction/meta";
    /// Ground truth (JSON), evaluation only.
    pub const EVAL_ONLY_GROUND_TRUTH: &str = "/eval_only/ground_truth";
}
