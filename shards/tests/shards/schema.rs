//! The channels use exactly the Foxglove schema names and encodings, whose
//! data decodes as a FileDescriptorSet defining the message.

use std::collections::BTreeMap;

use actaim_shards::ShardWriter;
use prost::Message;

use crate::common::write_all;

#[test]
fn schemas_are_the_foxglove_ones() {
    let dir = tempfile::tempdir().unwrap();
    let mut writer = ShardWriter::create(dir.path(), "s", 1 << 30).unwrap();
    write_all(&mut writer, 1, 2);
    let info = writer.finish().unwrap().remove(0);
    let data = std::fs::read(&info.path).unwrap();
    let summary = mcap::Summary::read(&data).unwrap().unwrap();
    let by_topic: BTreeMap<_, _> = summary
        .channels
        .values()
        .map(|c| (c.topic.clone(), c.clone()))
        .collect();
    let expected = [
        ("/task/depth_before", "foxglove.RawImage", "protobuf"),
        ("/task/labels_before", "foxglove.RawImage", "protobuf"),
        ("/task/cloud", "foxglove.PointCloud", "protobuf"),
        ("/task/tsdf", "foxglove.VoxelGrid", "protobuf"),
        ("/interaction/depth_after", "foxglove.RawImage", "protobuf"),
        ("/interaction/labels_after", "foxglove.RawImage", "protobuf"),
        (
            "/interaction/gripper",
            "foxglove.FrameTransform",
            "protobuf",
        ),
        ("/task/meta", "actaim.TaskMeta", "json"),
        ("/interaction/meta", "actaim.InteractionMeta", "json"),
        ("/eval_only/ground_truth", "actaim.GroundTruth", "json"),
    ];
    assert_eq!(by_topic.len(), expected.len());
    for (topic, schema_name, message_encoding) in expected {
        let channel = &by_topic[topic];
        assert_eq!(channel.message_encoding, message_encoding, "{topic}");
        let schema = channel.schema.as_ref().unwrap();
        assert_eq!(schema.name, schema_name, "{topic}");
        if message_encoding == "protobuf" {
            assert_eq!(schema.encoding, "protobuf");
            let fds = prost_types::FileDescriptorSet::decode(&schema.data[..]).unwrap();
            let short = schema_name.trim_start_matches("foxglove.");
            assert!(
                fds.file.iter().any(|f| f.package() == "foxglove"
                    && f.message_type.iter().any(|m| m.name() == short)),
                "{topic}: descriptor set lacks {schema_name}"
            );
        } else {
            assert_eq!(schema.encoding, "jsonschema");
            let doc: serde_json::Value = serde_json::from_slice(&schema.data).unwrap();
            assert_eq!(doc["title"], schema_name);
        }
    }
    assert_eq!(
        by_topic["/eval_only/ground_truth"]
            .metadata
            .get("evaluation_only")
            .map(String::as_str),
        Some("true")
    );
    // Every JSON message parses as JSON; every depth image is 16UC1.
    for msg in mcap::MessageStream::new(&data).unwrap() {
        let msg = msg.unwrap();
        if msg.channel.message_encoding == "json" {
            serde_json::from_slice::<serde_json::Value>(&msg.data).unwrap();
        }
        if msg.channel.topic.ends_with("depth_before") || msg.channel.topic.ends_with("depth_after")
        {
            let img = foxglove::messages::RawImage::decode(&msg.data[..]).unwrap();
            assert_eq!(img.encoding, "16UC1");
            assert_eq!((img.width, img.height, img.step), (128, 128, 256));
        }
    }
}
