//! The channels of a shard: topic names, which group of messages each
//! belongs to, and its schema.

use crate::topics;

/// Which group a message belongs to: the messages of one task observation
/// or of one interaction share the group's MCAP `sequence` number.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum GroupKind {
    /// A task observation; `sequence` = the task's ordinal in the shard.
    Task,
    /// An interaction; `sequence` = its index in the shard.
    Interaction,
}

/// Every channel a shard holds. The `meta` channel of a group is always
/// written last, so a group is complete exactly when its meta message
/// arrives after all the others.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub(crate) enum Topic {
    /// `foxglove.RawImage`, 16UC1 millimetres: depth before any action.
    TaskDepth,
    /// `foxglove.RawImage`, 16UC1: pixel labels of the depth before.
    TaskLabels,
    /// `foxglove.PointCloud`: the object's cloud, world frame.
    TaskCloud,
    /// `foxglove.VoxelGrid`: the TSDF, fields `tsdf` and `weight` (f32).
    TaskTsdf,
    /// JSON: the task key, camera and the TSDF's truncation.
    TaskMeta,
    /// `foxglove.RawImage`, 16UC1 millimetres: depth after the action.
    InteractionDepth,
    /// `foxglove.RawImage`, 16UC1: pixel labels of the depth after.
    InteractionLabels,
    /// `foxglove.FrameTransform` `world -> gripper`, one per pose.
    Gripper,
    /// JSON, evaluation only: the simulator's joint states and mode.
    GroundTruth,
    /// JSON: action, label, embedding change, ids.
    InteractionMeta,
}

/// The schema of a channel, as named in the MCAP schema record.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum SchemaKind {
    /// `foxglove.RawImage` (protobuf).
    RawImage,
    /// `foxglove.PointCloud` (protobuf).
    PointCloud,
    /// `foxglove.VoxelGrid` (protobuf).
    VoxelGrid,
    /// `foxglove.FrameTransform` (protobuf).
    FrameTransform,
    /// `actaim.TaskMeta` (jsonschema).
    TaskMeta,
    /// `actaim.InteractionMeta` (jsonschema).
    InteractionMeta,
    /// `actaim.GroundTruth` (jsonschema).
    GroundTruth,
}

impl Topic {
    /// All topics, in the order their channels are declared.
    pub(crate) const ALL: [Topic; 10] = [
        Topic::TaskDepth,
        Topic::TaskLabels,
        Topic::TaskCloud,
        Topic::TaskTsdf,
        Topic::TaskMeta,
        Topic::InteractionDepth,
        Topic::InteractionLabels,
        Topic::Gripper,
        Topic::GroundTruth,
        Topic::InteractionMeta,
    ];

    /// The MCAP topic name.
    pub(crate) const fn name(self) -> &'static str {
        match self {
            Topic::TaskDepth => topics::TASK_DEPTH_BEFORE,
            Topic::TaskLabels => topics::TASK_LABELS_BEFORE,
            Topic::TaskCloud => topics::TASK_CLOUD,
            Topic::TaskTsdf => topics::TASK_TSDF,
            Topic::TaskMeta => topics::TASK_META,
            Topic::InteractionDepth => topics::INTERACTION_DEPTH_AFTER,
            Topic::InteractionLabels => topics::INTERACTION_LABELS_AFTER,
            Topic::Gripper => topics::INTERACTION_GRIPPER,
            Topic::GroundTruth => topics::EVAL_ONLY_GROUND_TRUTH,
            Topic::InteractionMeta => topics::INTERACTION_META,
        }
    }

    /// The topic with this MCAP name, `None` for a channel this format does
    /// not define (readers skip those, so tools may add channels).
    pub(crate) fn from_name(name: &str) -> Option<Topic> {
        Topic::ALL.into_iter().find(|t| t.name() == name)
    }

    /// The group this topic's messages belong to.
    pub(crate) const fn group(self) -> GroupKind {
        match self {
            Topic::TaskDepth
            | Topic::TaskLabels
            | Topic::TaskCloud
            | Topic::TaskTsdf
            | Topic::TaskMeta => GroupKind::Task,
            _ => GroupKind::Interaction,
        }
    }

    /// The schema of this topic's channel.
    pub(crate) const fn schema(self) -> SchemaKind {
        match self {
            Topic::TaskDepth
            | Topic::TaskLabels
            | Topic::InteractionDepth
            | Topic::InteractionLabels => SchemaKind::RawImage,
            Topic::TaskCloud => SchemaKind::PointCloud,
            Topic::TaskTsdf => SchemaKind::VoxelGrid,
            Topic::Gripper => SchemaKind::FrameTransform,
            Topic::TaskMeta => SchemaKind::TaskMeta,
            Topic::InteractionMeta => SchemaKind::InteractionMeta,
            Topic::GroundTruth => SchemaKind::GroundTruth,
        }
    }

    /// The MCAP message encoding of this topic's channel.
    pub(crate) const fn message_encoding(self) -> &'static str {
        match self.schema() {
            SchemaKind::TaskMeta | SchemaKind::InteractionMeta | SchemaKind::GroundTruth => "json",
            _ => "protobuf",
        }
    }

    /// Whether this is the closing (meta) message of its group.
    pub(crate) const fn is_meta(self) -> bool {
        matches!(self, Topic::TaskMeta | Topic::InteractionMeta)
    }
}
