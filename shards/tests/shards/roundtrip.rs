//! Write 2 tasks x 50 interactions and read them back exactly.

use std::collections::HashMap;

use actaim_shards::{ShardReader, ShardWriter, ShardWriterOptions};

use crate::common::{assert_interaction_eq, depth_close, task, write_all};

#[test]
fn two_tasks_of_fifty_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let mut writer = ShardWriter::create(dir.path(), "w0", 1 << 30).unwrap();
    let written = write_all(&mut writer, 2, 50);
    let infos = writer.finish().unwrap();
    assert_eq!(infos.len(), 1);
    let info = &infos[0];
    assert_eq!(info.file_name, "w0-000000.mcap");
    assert_eq!(info.interactions, 100);
    assert_eq!(info.tasks.len(), 2);
    assert_eq!(info.bytes, std::fs::metadata(&info.path).unwrap().len());

    let reader = ShardReader::open(&info.path).unwrap();
    assert_eq!(reader.interaction_count(), 100);
    let records: Vec<_> = reader.interactions().collect::<Result<_, _>>().unwrap();
    assert_eq!(records.len(), written.len());
    for (record, (original, _, position)) in records.iter().zip(&written) {
        assert_eq!(&record.position, position);
        assert_interaction_eq(&record.interaction, original);
        assert_eq!(record.task.task.task_id(), original.task_id);
    }
    // Task observations: cloud and TSDF exact, depth within 0.5 mm.
    for t in 0..2 {
        let original = task(t);
        let read = records
            .iter()
            .find(|r| r.task.task == original.task)
            .unwrap()
            .task
            .clone();
        assert_eq!(read.cloud, original.cloud);
        assert_eq!(read.tsdf, original.tsdf);
        assert_eq!(read.camera, original.camera);
        assert!(depth_close(&read.depth_before, &original.depth_before));
        // The camera converts back to a camera crate camera.
        let camera = read.camera.to_camera().unwrap();
        assert_eq!(
            camera.world_from_camera.translation,
            original.camera.world_from_camera_translation
        );
    }
    // Index.
    let tasks = reader.tasks().unwrap();
    assert_eq!(tasks, reader.scan_tasks().unwrap());
    assert_eq!(tasks.iter().map(|t| t.interactions).sum::<u64>(), 100);
    let positives = written.iter().filter(|(i, _, _)| i.label).count() as u64;
    assert_eq!(tasks.iter().map(|t| t.positives).sum::<u64>(), positives);
}

#[test]
fn ground_truth_only_through_its_method() {
    let dir = tempfile::tempdir().unwrap();
    let mut writer = ShardWriter::create(dir.path(), "gt", 1 << 30).unwrap();
    let written = write_all(&mut writer, 2, 20);
    let info = writer.finish().unwrap().remove(0);
    let reader = ShardReader::open(&info.path).unwrap();
    let by_index: HashMap<u32, _> = written
        .iter()
        .map(|(i, gt, p)| (p.index_in_shard, (i, gt)))
        .collect();
    let mut n = 0;
    for record in reader.ground_truth() {
        let record = record.unwrap();
        let (interaction, gt) = by_index[&record.position.index_in_shard];
        assert_eq!(&record.ground_truth, gt);
        assert_eq!(record.label, interaction.label);
        assert_eq!(record.round, interaction.round);
        n += 1;
    }
    assert_eq!(n, written.len());
}

#[test]
fn long_trajectories_are_subsampled_to_32_keeping_the_ends() {
    let dir = tempfile::tempdir().unwrap();
    let mut writer = ShardWriter::create(dir.path(), "long", 1 << 30).unwrap();
    writer.write_task(&task(0)).unwrap();
    let (mut interaction, gt) = crate::common::interaction(0, 3);
    let first = interaction.gripper_trajectory[0];
    let mut long = Vec::new();
    for k in 0..100 {
        let mut p = first;
        p.t_s = k as f32 * 0.01;
        long.push(p);
    }
    interaction.gripper_trajectory = long.clone();
    writer.write_interaction(&interaction, &gt).unwrap();
    let info = writer.finish().unwrap().remove(0);
    let reader = ShardReader::open(&info.path).unwrap();
    let read = reader.interactions().next().unwrap().unwrap().interaction;
    assert_eq!(read.gripper_trajectory.len(), 32);
    assert_eq!(read.gripper_trajectory[0], long[0]);
    assert_eq!(read.gripper_trajectory[31], long[99]);
    assert!(
        read.gripper_trajectory
            .windows(2)
            .all(|w| w[0].t_s < w[1].t_s)
    );
}

#[test]
fn log_times_never_decrease() {
    let dir = tempfile::tempdir().unwrap();
    let options = ShardWriterOptions {
        start_time_ns: Some(1_700_000_000_000_000_000),
        ..ShardWriterOptions::default()
    };
    let mut writer = ShardWriter::with_options(dir.path(), "t", options).unwrap();
    write_all(&mut writer, 2, 10);
    let info = writer.finish().unwrap().remove(0);
    let data = std::fs::read(&info.path).unwrap();
    let mut last = 0;
    for msg in mcap::MessageStream::new(&data).unwrap() {
        let msg = msg.unwrap();
        assert!(msg.log_time >= last, "{} after {last}", msg.log_time);
        last = msg.log_time;
    }
    let reader = ShardReader::open(&info.path).unwrap();
    let (start, end) = reader.time_range_ns().unwrap();
    assert_eq!(start, 1_700_000_000_000_000_000);
    // 20 interactions of ~1.15 s of poses plus 1 ms each.
    let span = end - start;
    // (f32 times in ns round to within a microsecond of 1.15 s.)
    let nominal: u64 = 19 * 1_151_000_000 + 1_150_000_000;
    assert!(span.abs_diff(nominal) < 20_000, "{span}");
}
