//! The project's data and API through other people's tools, installed by
//! `scripts/python-env` (pinned in python/requirements.lock): a Python gRPC
//! client generated from proto/ with grpcio-tools, the official MCAP reader
//! with its protobuf decoder (what Foxglove reads), and rerun's converter.

#![allow(clippy::unwrap_used)]

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Duration;

use common::{campaign, encoder_file, start_coordinator, start_worker, wait};

const ONE_ROUND: &str = r#"
name = "python-tools"
lambda = 0.001
rounds = 1
bootstrap_actions_per_task = 0
max_batch = 8
[tasks]
categories = ["storage_furniture", "door"]
instances = [0]
states = [0]
views = [2]
[sampler]
actions_per_round = 8
"#;

const REPO: &str = env!("CARGO_MANIFEST_DIR");

/// The venv's `bin/`, installed on first use (asked once per test binary).
fn python_bin() -> &'static Path {
    static BIN: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    BIN.get_or_init(|| {
        let o = Command::new(Path::new(REPO).join("scripts/python-env"))
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "scripts/python-env failed:\n{}",
            String::from_utf8_lossy(&o.stderr)
        );
        PathBuf::from(String::from_utf8(o.stdout).unwrap().trim()).join("bin")
    })
}

fn python(args: &[&str]) -> Output {
    Command::new(python_bin().join("python"))
        .args(args)
        .output()
        .unwrap()
}

fn stdout_of(o: &Output, what: &str) -> String {
    assert!(
        o.status.success(),
        "{what} failed ({}):\n{}\n{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout.clone()).unwrap()
}

fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    format!("{:x}", sha2::Sha256::digest(bytes))
}

#[test]
fn the_python_example_watches_a_campaign_and_fetches_its_encoder() {
    let dir = tempfile::tempdir().unwrap();
    let c = campaign(dir.path(), ONE_ROUND);
    let encoder = encoder_file(dir.path());
    let (_coordinator, port) = start_coordinator(&c, &dir.path().join("data"), &encoder);
    let mut worker = start_worker(port, &dir.path().join("shards"), "a");
    let script = Path::new(REPO).join("examples/python_client/watch_campaign.py");
    let fetched = dir.path().join("fetched.safetensors");
    let target = format!("127.0.0.1:{port}");
    let o = python(&[
        script.to_str().unwrap(),
        "--coordinator",
        &target,
        "--token",
        "secret",
        "--interval",
        "0.5",
        "--encoder-out",
        fetched.to_str().unwrap(),
    ]);
    let out = stdout_of(&o, "watch_campaign.py");
    assert!(wait(&mut worker, Duration::from_secs(120)).success());
    assert!(out.contains("health: SERVING"), "{out}");
    // Python's reflection client speaks v1alpha.
    assert!(
        out.contains("services: actaim.v1.Coordinator, grpc.health.v1.Health"),
        "{out}"
    );
    assert!(out.contains("phase done: 16/16 actions"), "{out}");
    let published = std::fs::read(&encoder).unwrap();
    assert_eq!(std::fs::read(&fetched).unwrap(), published);
    assert!(
        out.contains(&format!(
            "encoder v1: {} bytes, sha256 {}",
            published.len(),
            sha256_hex(&published)
        )),
        "{out}"
    );

    // A wrong token gets the coordinator's own words, not a traceback.
    let o = python(&[
        script.to_str().unwrap(),
        "--coordinator",
        &target,
        "--token",
        "wrong",
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("CampaignStatus: UNAUTHENTICATED"), "{err}");
    assert!(!err.contains("Traceback"), "{err}");
}

/// What our own reader says a shard holds, message by message and by value.
struct Ours {
    /// (topic, schema name, log time) of every message, in file order.
    messages: Vec<(String, String, u64)>,
    /// Per task in file order: image size, cloud points, TSDF side.
    tasks: Vec<([u32; 2], usize, usize)>,
    /// Per interaction: image size after, gripper poses.
    interactions: Vec<([u32; 2], usize)>,
}

fn ours(shard: &Path) -> Ours {
    let bytes = std::fs::read(shard).unwrap();
    let messages = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            let schema = m
                .channel
                .schema
                .as_ref()
                .map(|s| s.name.clone())
                .unwrap_or_default();
            (m.channel.topic.clone(), schema, m.log_time)
        })
        .collect();
    let reader = actaim_shards::ShardReader::open(shard).unwrap();
    let mut tasks = Vec::new();
    let mut seen = std::collections::HashSet::new();
    let mut interactions = Vec::new();
    for r in reader.interactions() {
        let r = r.unwrap();
        let t = &r.task;
        if seen.insert(r.interaction.task_id.clone()) {
            let d = &t.depth_before;
            tasks.push((
                [d.width, d.height],
                t.cloud.points_world.len(),
                t.tsdf.resolution,
            ));
        }
        let d = &r.interaction.depth_after;
        interactions.push(([d.width, d.height], r.interaction.gripper_trajectory.len()));
    }
    Ours {
        messages,
        tasks,
        interactions,
    }
}

/// The messages of `topic` in a shard_check.py or rerun_check.py answer.
fn on<'a>(messages: &'a [serde_json::Value], topic: &str) -> Vec<&'a serde_json::Value> {
    messages.iter().filter(|m| m["topic"] == topic).collect()
}

fn size(v: &serde_json::Value) -> [u32; 2] {
    [
        v["width"].as_u64().unwrap() as u32,
        v["height"].as_u64().unwrap() as u32,
    ]
}

#[test]
fn shards_read_the_same_through_the_official_mcap_reader_and_rerun() {
    let dir = tempfile::tempdir().unwrap();
    let c = campaign(dir.path(), ONE_ROUND);
    let encoder = encoder_file(dir.path());
    let (_coordinator, port) = start_coordinator(&c, &dir.path().join("data"), &encoder);
    let shards = dir.path().join("shards");
    let mut worker = start_worker(port, &shards, "a");
    assert!(wait(&mut worker, Duration::from_secs(120)).success());
    let files = actaim_shards::committed_shards(&shards).unwrap();
    assert!(!files.is_empty());
    for shard in &files {
        let ours = ours(shard);
        let name = shard.display().to_string();

        // The official MCAP reader, decoding through each channel's schema.
        let o = python(&[&format!("{REPO}/python/shard_check.py"), &name]);
        let answer: serde_json::Value =
            serde_json::from_str(&stdout_of(&o, "shard_check.py")).unwrap();
        let answer = &answer[0];
        let messages = answer["messages"].as_array().unwrap();
        let theirs: Vec<(String, String, u64)> = messages
            .iter()
            .map(|m| {
                let topic = m["topic"].as_str().unwrap().to_string();
                let schema = answer["channels"][&topic]["schema"]
                    .as_str()
                    .unwrap()
                    .to_string();
                (topic, schema, m["log_time_ns"].as_u64().unwrap())
            })
            .collect();
        assert_eq!(
            theirs, ours.messages,
            "{name}: messages, schemas or times differ"
        );
        for (topic, schema) in [
            ("/task/depth_before", "foxglove.RawImage"),
            ("/task/labels_before", "foxglove.RawImage"),
            ("/task/cloud", "foxglove.PointCloud"),
            ("/task/tsdf", "foxglove.VoxelGrid"),
            ("/interaction/gripper", "foxglove.FrameTransform"),
            ("/interaction/depth_after", "foxglove.RawImage"),
            ("/interaction/labels_after", "foxglove.RawImage"),
            ("/eval_only/ground_truth", "actaim.GroundTruth"),
        ] {
            assert_eq!(
                answer["channels"][topic]["schema"], schema,
                "{name}: {topic}"
            );
        }
        for m in messages.iter().filter(|m| m.get("timestamp_ns").is_some()) {
            assert_eq!(m["timestamp_ns"], m["log_time_ns"], "{name}: {m}");
        }
        let before = on(messages, "/task/depth_before");
        let labels = on(messages, "/task/labels_before");
        let clouds = on(messages, "/task/cloud");
        let tsdfs = on(messages, "/task/tsdf");
        assert_eq!(before.len(), ours.tasks.len());
        for (i, (image, points, side)) in ours.tasks.iter().enumerate() {
            for m in [before[i], labels[i]] {
                assert_eq!(size(m), *image);
                assert_eq!(m["encoding"], "16UC1");
                assert_eq!(m["frame_id"], "camera");
                assert_eq!(m["data_bytes"], image[0] * image[1] * 2);
            }
            assert_eq!(clouds[i]["points"], *points);
            assert_eq!(clouds[i]["frame_id"], "world");
            assert_eq!(tsdfs[i]["size"], serde_json::json!([side, side, side]));
        }
        let after = on(messages, "/interaction/depth_after");
        assert_eq!(after.len(), ours.interactions.len());
        for (m, (image, _)) in after.iter().zip(&ours.interactions) {
            assert_eq!(size(m), *image);
        }
        let poses: usize = ours.interactions.iter().map(|i| i.1).sum();
        let gripper = on(messages, "/interaction/gripper");
        assert_eq!(gripper.len(), poses);
        assert!(
            gripper
                .iter()
                .all(|m| m["parent_frame_id"] == "world" && m["child_frame_id"] == "gripper")
        );
        assert_eq!(
            on(messages, "/eval_only/ground_truth").len(),
            ours.interactions.len()
        );

        // rerun's converter and check, and what it made of each channel.
        let rrd = dir.path().join("shard.rrd");
        let o = python(&[
            &format!("{REPO}/python/rerun_check.py"),
            &name,
            rrd.to_str().unwrap(),
        ]);
        let rerun: serde_json::Value =
            serde_json::from_str(&stdout_of(&o, "rerun_check.py")).unwrap();
        let has = |path: &str, archetype: &str| {
            let a = rerun[path]["archetypes"]
                .as_array()
                .unwrap_or_else(|| panic!("rerun has no {path}: {rerun}"));
            assert!(a.iter().any(|x| x == archetype), "{path}: {a:?}");
            &rerun[path]
        };
        for topic in ["/task/depth_before", "/task/labels_before"] {
            let e = has(topic, "rerun.archetypes.Image");
            let sizes: Vec<[u32; 2]> = serde_json::from_value(e["image_sizes"].clone()).unwrap();
            assert_eq!(
                sizes,
                ours.tasks.iter().map(|t| t.0).collect::<Vec<_>>(),
                "{topic}"
            );
        }
        for topic in ["/interaction/depth_after", "/interaction/labels_after"] {
            let e = has(topic, "rerun.archetypes.Image");
            let sizes: Vec<[u32; 2]> = serde_json::from_value(e["image_sizes"].clone()).unwrap();
            assert_eq!(
                sizes,
                ours.interactions.iter().map(|i| i.0).collect::<Vec<_>>(),
                "{topic}"
            );
        }
        let cloud = has("/task/cloud", "rerun.archetypes.Points3D");
        let points: Vec<usize> = serde_json::from_value(cloud["points"].clone()).unwrap();
        assert_eq!(points, ours.tasks.iter().map(|t| t.1).collect::<Vec<_>>());
        has("/task/tsdf", "rerun.archetypes.VoxelGridMap");
        assert_eq!(
            has("/interaction/gripper", "rerun.archetypes.Transform3D")["transforms"],
            poses
        );
        // Every message keeps its log time on rerun's timeline.
        for topic in [
            "/task/depth_before",
            "/interaction/gripper",
            "/eval_only/ground_truth",
        ] {
            let times: Vec<u64> =
                serde_json::from_value(rerun[topic]["log_time_ns"].clone()).unwrap();
            let ours: Vec<u64> = ours
                .messages
                .iter()
                .filter(|m| m.0 == topic)
                .map(|m| m.2)
                .collect();
            assert_eq!(times, ours, "{topic}");
        }
    }
}
