//! `inspect` counts.

use actaim_shards::{ShardWriter, ShardWriterOptions, inspect};

use crate::common::write_all;

#[test]
fn inspect_counts_a_file_and_a_directory() {
    let dir = tempfile::tempdir().unwrap();
    let options = ShardWriterOptions {
        max_bytes: 300_000,
        chunk_bytes: 64 << 10,
        start_time_ns: Some(5_000_000_000),
        ..ShardWriterOptions::default()
    };
    let mut writer = ShardWriter::with_options(dir.path(), "i", options).unwrap();
    let written = write_all(&mut writer, 2, 30);
    let infos = writer.finish().unwrap();
    // A stray .tmp is ignored.
    std::fs::write(dir.path().join("x-000000.mcap.tmp"), b"partial").unwrap();

    let positives = written.iter().filter(|(i, _, _)| i.label).count() as u64;
    let report = inspect(dir.path()).unwrap();
    assert_eq!(report.interactions, 60);
    assert_eq!(report.positives, positives);
    assert_eq!(report.negatives, 60 - positives);
    assert_eq!(report.task_count, 2);
    assert_eq!(report.tasks.len(), 2);
    assert!(report.tasks.iter().all(|t| t.interactions == 30));
    assert_eq!(report.shard_count, infos.len());
    assert_eq!(report.bytes, infos.iter().map(|i| i.bytes).sum::<u64>());
    assert_eq!(report.start_time_ns, Some(5_000_000_000));
    assert!(report.end_time_ns.unwrap() > 5_000_000_000 + 59 * 1_000_000_000);

    let json = serde_json::to_value(&report).unwrap();
    assert_eq!(json["interactions"], 60);
    assert_eq!(json["positives"], positives);
    assert_eq!(json["tasks"].as_array().unwrap().len(), 2);
    let text = report.to_string();
    assert!(text.contains("60 interactions"), "{text}");
    assert!(text.contains("door_0/s1/v2"), "{text}");

    let one = inspect(&infos[0].path).unwrap();
    assert_eq!(one.shard_count, 1);
    assert_eq!(one.interactions, u64::from(infos[0].interactions));
}
