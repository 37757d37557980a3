//! Rotation by size and the `.tmp` / rename protocol.

use std::collections::HashSet;

use actaim_shards::{Error, ShardDir, ShardWriter, ShardWriterOptions, committed_shards};

use crate::common::{assert_interaction_eq, interaction, task, write_all};

fn small_shards() -> ShardWriterOptions {
    ShardWriterOptions {
        max_bytes: 300_000,
        chunk_bytes: 64 << 10,
        ..ShardWriterOptions::default()
    }
}

#[test]
fn rotation_keeps_every_interaction_exactly_once() {
    let dir = tempfile::tempdir().unwrap();
    let mut writer = ShardWriter::with_options(dir.path(), "w1", small_shards()).unwrap();
    let written = write_all(&mut writer, 2, 50);
    let mut infos = writer.take_committed();
    infos.extend(writer.finish().unwrap());
    assert!(infos.len() >= 3, "only {} shards", infos.len());
    assert_eq!(
        infos.iter().map(|i| u64::from(i.interactions)).sum::<u64>(),
        100
    );
    let names: Vec<_> = infos.iter().map(|i| i.file_name.clone()).collect();
    let expected: Vec<_> = (0..infos.len())
        .map(|n| format!("w1-{n:06}.mcap"))
        .collect();
    assert_eq!(names, expected);
    for (k, info) in infos.iter().enumerate() {
        // Rotation is never early, and a shard overshoots by at most its
        // last chunk: here up to two task observations (their 40^3 test
        // TSDFs of noise compress badly) plus an interaction.
        if k + 1 < infos.len() {
            assert!(info.bytes >= 300_000, "{} bytes", info.bytes);
        }
        assert!(info.bytes < 300_000 + 800_000, "{} bytes", info.bytes);
    }

    let shards = ShardDir::open(dir.path()).unwrap();
    assert_eq!(shards.shards().len(), infos.len());
    let records: Vec<_> = shards.interactions().collect::<Result<_, _>>().unwrap();
    assert_eq!(records.len(), 100);
    let mut seen = HashSet::new();
    for (record, (original, _, position)) in records.iter().zip(&written) {
        assert_eq!(&record.position, position);
        assert!(seen.insert(record.interaction.action_index));
        assert_interaction_eq(&record.interaction, original);
        // Every shard carries the observation of its tasks.
        assert_eq!(record.task.task.task_id(), original.task_id);
    }
    let tasks = shards.tasks().unwrap();
    assert_eq!(tasks.len(), 2);
    assert!(tasks.iter().all(|t| t.interactions == 50));
}

#[test]
fn tmp_until_finished_then_renamed() {
    let dir = tempfile::tempdir().unwrap();
    let mut writer = ShardWriter::create(dir.path(), "p", 1 << 30).unwrap();
    // Nothing is created before the first interaction.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    writer.write_task(&task(0)).unwrap();
    let (i, gt) = interaction(0, 0);
    let pos = writer.write_interaction(&i, &gt).unwrap();
    assert_eq!(pos.shard_file_name, "p-000000.mcap");
    assert!(dir.path().join("p-000000.mcap.tmp").exists());
    assert!(!dir.path().join("p-000000.mcap").exists());
    assert!(committed_shards(dir.path()).unwrap().is_empty());
    let infos = writer.finish().unwrap();
    assert_eq!(infos[0].path, dir.path().join("p-000000.mcap"));
    assert!(!dir.path().join("p-000000.mcap.tmp").exists());
    assert_eq!(
        committed_shards(dir.path()).unwrap(),
        vec![infos[0].path.clone()]
    );
}

#[test]
fn dropped_writer_leaves_only_a_tmp_that_readers_skip() {
    let dir = tempfile::tempdir().unwrap();
    {
        let mut writer = ShardWriter::create(dir.path(), "crash", 1 << 30).unwrap();
        writer.write_task(&task(0)).unwrap();
        for n in 0..5 {
            let (i, gt) = interaction(0, n);
            writer.write_interaction(&i, &gt).unwrap();
        }
    }
    assert!(dir.path().join("crash-000000.mcap.tmp").exists());
    assert!(committed_shards(dir.path()).unwrap().is_empty());
    assert_eq!(
        ShardDir::open(dir.path()).unwrap().interactions().count(),
        0
    );
    // A second writer with the same prefix refuses to overwrite it.
    let mut again = ShardWriter::create(dir.path(), "crash", 1 << 30).unwrap();
    again.write_task(&task(0)).unwrap();
    let (i, gt) = interaction(0, 0);
    assert!(matches!(
        again.write_interaction(&i, &gt),
        Err(Error::AlreadyExists(_))
    ));
}

#[test]
fn empty_writer_commits_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let mut writer = ShardWriter::create(dir.path(), "e", 1 << 30).unwrap();
    writer.write_task(&task(0)).unwrap();
    assert!(writer.finish().unwrap().is_empty());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn unknown_task_and_bad_records_are_rejected_without_writing() {
    let dir = tempfile::tempdir().unwrap();
    let mut writer = ShardWriter::create(dir.path(), "bad", 1 << 30).unwrap();
    let (i, gt) = interaction(0, 0);
    assert!(matches!(
        writer.write_interaction(&i, &gt),
        Err(Error::UnknownTask(_))
    ));
    writer.write_task(&task(0)).unwrap();
    let (mut nan, gt_nan) = interaction(0, 1);
    nan.action[3] = f32::NAN;
    assert!(matches!(
        writer.write_interaction(&nan, &gt_nan),
        Err(Error::InvalidRecord(_))
    ));
    let (other, _) = interaction(0, 2);
    assert!(matches!(
        writer.write_interaction(&other, &gt),
        Err(Error::InvalidRecord(_))
    ));
    let mut bad_task = task(1);
    bad_task.tsdf.values.pop();
    assert!(matches!(
        writer.write_task(&bad_task),
        Err(Error::InvalidRecord(_))
    ));
    writer.write_interaction(&i, &gt).unwrap();
    let infos = writer.finish().unwrap();
    let reader = actaim_shards::ShardReader::open(&infos[0].path).unwrap();
    let records: Vec<_> = reader.interactions().collect::<Result<_, _>>().unwrap();
    assert_eq!(records.len(), 1);
    assert_eq!(records[0].position.index_in_shard, 0);
}
