//! The MCAP schema records: the Foxglove protobuf schemas as the `foxglove`
//! crate ships them (name `foxglove.X`, encoding `protobuf`, data a
//! serialized `FileDescriptorSet`) and this crate's JSON schemas.

use foxglove::Encode;
use foxglove::messages::{FrameTransform, PointCloud, RawImage, VoxelGrid};

use crate::topic::SchemaKind;

/// A schema record's name, encoding and data.
pub(crate) struct SchemaRecord {
    /// e.g. `foxglove.RawImage`.
    pub name: String,
    /// `protobuf` or `jsonschema`.
    pub encoding: String,
    /// A `FileDescriptorSet` or a JSON schema document.
    pub data: Vec<u8>,
}

/// The schema record of `kind`.
pub(crate) fn schema_record(kind: SchemaKind) -> SchemaRecord {
    let foxglove = match kind {
        SchemaKind::RawImage => RawImage::get_schema(),
        SchemaKind::PointCloud => PointCloud::get_schema(),
        SchemaKind::VoxelGrid => VoxelGrid::get_schema(),
        SchemaKind::FrameTransform => FrameTransform::get_schema(),
        SchemaKind::TaskMeta => return json("actaim.TaskMeta", TASK_META_SCHEMA),
        SchemaKind::InteractionMeta => {
            return json("actaim.InteractionMeta", INTERACTION_META_SCHEMA);
        }
        SchemaKind::GroundTruth => return json("actaim.GroundTruth", GROUND_TRUTH_SCHEMA),
    };
    match foxglove {
        Some(s) => SchemaRecord {
            name: s.name,
            encoding: s.encoding,
            data: s.data.into_owned(),
        },
        // The foxglove crate returns a schema for every built-in message;
        // an empty schema is still a valid MCAP channel, just unrendered.
        None => SchemaRecord {
            name: String::new(),
            encoding: String::new(),
            data: Vec::new(),
        },
    }
}

fn json(name: &str, schema: &str) -> SchemaRecord {
    SchemaRecord {
        name: name.to_owned(),
        encoding: "jsonschema".to_owned(),
        data: schema.as_bytes().to_vec(),
    }
}

/// JSON schema of `/task/meta`. Floats are f32 values widened to f64 so
/// that they parse back bit-exactly.
const TASK_META_SCHEMA: &str = r##"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "actaim.TaskMeta",
  "description": "One task observation of an actaim shard; the depth, labels, cloud and TSDF messages with the same MCAP sequence number belong to it.",
  "type": "object",
  "properties": {
    "task_id": {"type": "string", "description": "object/s{state}/v{view}"},
    "ordinal": {"type": "integer", "description": "The task's ordinal in this shard = the MCAP sequence of its messages"},
    "task": {"type": "object", "properties": {
      "object": {"type": "string"}, "category": {"type": "string"},
      "instance": {"type": "integer"}, "state": {"type": "integer"}, "view": {"type": "integer"}}},
    "camera": {"type": "object", "properties": {
      "world_from_camera_translation": {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3},
      "world_from_camera_rotation_xyzw": {"type": "array", "items": {"type": "number"}, "minItems": 4, "maxItems": 4},
      "fov_y_rad": {"type": "number"}, "width": {"type": "integer"}, "height": {"type": "integer"}}},
    "cloud_points": {"type": "integer"},
    "tsdf_resolution": {"type": "integer"},
    "tsdf_voxel_m": {"type": "number"},
    "tsdf_trunc_voxels": {"type": "number"},
    "tsdf_origin_world": {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3}
  },
  "required": ["task_id", "ordinal", "task", "camera", "cloud_points", "tsdf_resolution", "tsdf_voxel_m", "tsdf_trunc_voxels", "tsdf_origin_world"]
}"##;

/// JSON schema of `/interaction/meta`.
const INTERACTION_META_SCHEMA: &str = r##"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "actaim.InteractionMeta",
  "description": "One interaction of an actaim shard, written after its other messages (same MCAP sequence number).",
  "type": "object",
  "properties": {
    "task_id": {"type": "string"},
    "index_in_shard": {"type": "integer"},
    "action_index": {"type": "integer", "description": "The coordinator's global action id"},
    "lease_id": {"type": "integer"},
    "round": {"type": "integer"},
    "action": {"type": "array", "items": {"type": "number"}, "minItems": 10, "maxItems": 10,
      "description": "quaternion xyzw, point xyz (world, m), force direction xyz"},
    "label": {"type": "boolean"},
    "embedding_change": {"type": "number"},
    "encoder_version": {"type": "integer"},
    "gripper_poses": {"type": "integer", "description": "How many /interaction/gripper transforms belong to this interaction"},
    "gripper_t_s": {"type": "array", "items": {"type": "number"}},
    "gripper_opening_m": {"type": "array", "items": {"type": "number"}}
  },
  "required": ["task_id", "index_in_shard", "action_index", "lease_id", "round", "action", "label", "embedding_change", "encoder_version", "gripper_poses", "gripper_t_s", "gripper_opening_m"]
}"##;

/// JSON schema of `/eval_only/ground_truth`.
const GROUND_TRUTH_SCHEMA: &str = r##"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "actaim.GroundTruth",
  "description": "EVALUATION ONLY: the simulator's joint states and interaction mode. Training must never read this channel.",
  "type": "object",
  "properties": {
    "task_id": {"type": "string"},
    "index_in_shard": {"type": "integer"},
    "action_index": {"type": "integer"},
    "positions_before": {"type": "array", "items": {"type": "number"}},
    "positions_after": {"type": "array", "items": {"type": "number"}},
    "fractions_before": {"type": "array", "items": {"type": "number"}},
    "fractions_after": {"type": "array", "items": {"type": "number"}},
    "mode": {"oneOf": [{"type": "null"}, {"type": "object", "properties": {
      "dof": {"type": "integer"}, "increase": {"type": "boolean"}}, "required": ["dof", "increase"]}]}
  },
  "required": ["task_id", "index_in_shard", "action_index", "positions_before", "positions_after", "fractions_before", "fractions_after", "mode"]
}"##;
