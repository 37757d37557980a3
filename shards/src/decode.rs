//! Decoding complete groups into the record model.

use actaim_camera::DepthImage;
use foxglove::messages::{FrameTransform, PointCloud, RawImage, VoxelGrid};
use prost::Message;

use crate::codec::{cloud, image, transform, voxel};
use crate::group::RawGroup;
use crate::meta::{GroundTruthJson, InteractionMeta, TaskMeta};
use crate::record::{GroundTruth, Interaction, TaskKey, TaskObservation};
use crate::topic::Topic;

/// What failed: the topic and why.
pub(crate) type DecodeError = (Topic, String);

fn part(group: &RawGroup, topic: Topic) -> Result<&[u8], DecodeError> {
    group
        .one(topic)
        .ok_or_else(|| (topic, "missing from a complete group".to_owned()))
}

fn proto<M: Message + Default>(group: &RawGroup, topic: Topic) -> Result<M, DecodeError> {
    M::decode(part(group, topic)?).map_err(|e| (topic, e.to_string()))
}

fn depth_image(group: &RawGroup, depth: Topic, labels: Topic) -> Result<DepthImage, DecodeError> {
    let d: RawImage = proto(group, depth)?;
    let l: RawImage = proto(group, labels)?;
    image::decode(&d, &l).map_err(|e| (depth, e))
}

/// The task observation of a complete task group.
pub(crate) fn task(group: &RawGroup, meta: &TaskMeta) -> Result<TaskObservation, DecodeError> {
    let depth_before = depth_image(group, Topic::TaskDepth, Topic::TaskLabels)?;
    let cloud = cloud::decode(&proto::<PointCloud>(group, Topic::TaskCloud)?)
        .map_err(|e| (Topic::TaskCloud, e))?;
    let tsdf = voxel::decode(
        &proto::<VoxelGrid>(group, Topic::TaskTsdf)?,
        meta.tsdf_shell(),
    )
    .map_err(|e| (Topic::TaskTsdf, e))?;
    let task: TaskKey = meta.task.clone();
    Ok(TaskObservation {
        task,
        camera: meta.camera(),
        depth_before,
        cloud,
        tsdf,
    })
}

/// The interaction of a complete interaction group.
pub(crate) fn interaction(
    group: &RawGroup,
    meta: &InteractionMeta,
) -> Result<Interaction, DecodeError> {
    let depth_after = depth_image(group, Topic::InteractionDepth, Topic::InteractionLabels)?;
    let gripper_trajectory = group
        .all(Topic::Gripper)
        .enumerate()
        .map(|(i, m)| {
            let msg = FrameTransform::decode(m.data.as_slice())
                .map_err(|e| (Topic::Gripper, e.to_string()))?;
            let (t_s, opening_m) = meta.pose_scalars(i).ok_or_else(|| {
                (
                    Topic::InteractionMeta,
                    format!("no time for gripper pose {i}"),
                )
            })?;
            Ok(transform::decode(&msg, t_s, opening_m))
        })
        .collect::<Result<Vec<_>, DecodeError>>()?;
    Ok(Interaction {
        task_id: meta.task_id.clone(),
        action_index: meta.action_index,
        lease_id: meta.lease_id,
        round: meta.round,
        action: meta.action(),
        label: meta.label,
        embedding_change: meta.embedding_change(),
        encoder_version: meta.encoder_version,
        depth_after,
        gripper_trajectory,
    })
}

/// The ground truth of a complete interaction group.
pub(crate) fn ground_truth(group: &RawGroup) -> Result<GroundTruth, DecodeError> {
    let json: GroundTruthJson = serde_json::from_slice(part(group, Topic::GroundTruth)?)
        .map_err(|e| (Topic::GroundTruth, e.to_string()))?;
    Ok(json.into_ground_truth())
}
