//! Truncate a shard at deterministic random bytes and recover it.

use std::collections::HashMap;

use actaim_shards::{Error, ShardReader, ShardWriter, ShardWriterOptions, recover};

use crate::common::{Rng, assert_interaction_eq, write_all};

#[test]
fn truncated_shards_recover_their_complete_interactions() {
    let dir = tempfile::tempdir().unwrap();
    let options = ShardWriterOptions {
        max_bytes: 1 << 30,
        chunk_bytes: 128 << 10,
        // Fixed, so that the file and its cuts are the same on every run.
        start_time_ns: Some(1_000_000_000),
        ..ShardWriterOptions::default()
    };
    let mut writer = ShardWriter::with_options(dir.path(), "r", options).unwrap();
    let written = write_all(&mut writer, 2, 50);
    let info = writer.finish().unwrap().remove(0);
    let full = std::fs::read(&info.path).unwrap();
    let by_index: HashMap<u32, _> = written
        .iter()
        .map(|(i, _, p)| (p.index_in_shard, i))
        .collect();

    // The untruncated file recovers whole.
    let out = dir.path().join("whole.mcap");
    let report = recover(&info.path, &out).unwrap();
    assert_eq!(report.interactions, 100);
    assert!(!report.truncated);

    let mut rng = Rng(42);
    let mut offsets: Vec<usize> = (0..6)
        .map(|_| 100 + rng.below(full.len() as u64 - 200) as usize)
        .collect();
    // Also cut just inside the summary: every chunk survives.
    offsets.push(full.len() - 40);
    for (k, &cut) in offsets.iter().enumerate() {
        let cut_path = dir.path().join(format!("cut{k}.mcap.tmp"));
        std::fs::write(&cut_path, &full[..cut]).unwrap();
        // The plain reader refuses it with a clear error.
        match ShardReader::open(&cut_path) {
            Err(Error::Truncated { path, .. }) => assert_eq!(path, cut_path),
            Err(e) => panic!("cut at {cut}: unexpected error {e}"),
            Ok(_) => panic!("cut at {cut}: opened a truncated shard"),
        }
        let out = dir.path().join(format!("fixed{k}.mcap"));
        let report = recover(&cut_path, &out).unwrap();
        assert!(report.bytes_in == cut as u64);
        assert_eq!(report.bytes_out, std::fs::metadata(&out).unwrap().len());
        let reader = ShardReader::open(&out).unwrap();
        let records: Vec<_> = reader.interactions().collect::<Result<_, _>>().unwrap();
        assert_eq!(records.len() as u64, report.interactions);
        for r in &records {
            assert_interaction_eq(&r.interaction, by_index[&r.position.index_in_shard]);
        }
        // Recovered interactions are a prefix of what was written: exactly
        // those whose meta lies in a chunk that ends before the cut (only
        // the cut chunk and what follows are lost).
        let indices: Vec<u32> = records.iter().map(|r| r.position.index_in_shard).collect();
        assert_eq!(indices, (0..records.len() as u32).collect::<Vec<_>>());
        assert_eq!(
            report.interactions,
            metas_in_chunks_before(&full, cut),
            "cut at {cut}/{}",
            full.len()
        );
        if cut == full.len() - 40 {
            assert_eq!(report.interactions, 100);
        }
        // Ground truth of recovered interactions is complete too.
        assert_eq!(reader.ground_truth().count() as u64, report.interactions);
        assert_eq!(reader.tasks().unwrap(), reader.scan_tasks().unwrap());
    }
}

/// The number of `/interaction/meta` messages in chunks that end at or
/// before byte `cut` of the shard `data`.
fn metas_in_chunks_before(data: &[u8], cut: usize) -> u64 {
    let summary = mcap::Summary::read(data).unwrap().unwrap();
    let mut n = 0;
    for index in &summary.chunk_indexes {
        if index.chunk_start_offset + index.chunk_length > cut as u64 {
            continue;
        }
        for msg in summary.stream_chunk(data, index).unwrap() {
            n += u64::from(msg.unwrap().channel.topic == "/interaction/meta");
        }
    }
    n
}

#[test]
fn recover_refuses_garbage_and_existing_output() {
    let dir = tempfile::tempdir().unwrap();
    let garbage = dir.path().join("garbage.mcap");
    std::fs::write(&garbage, b"this is not an mcap file at all").unwrap();
    assert!(matches!(
        recover(&garbage, dir.path().join("out.mcap")),
        Err(Error::NotAShard { .. })
    ));
    let existing = dir.path().join("existing.mcap");
    std::fs::write(&existing, b"x").unwrap();
    // Magic only: nothing to copy, but a valid (empty) output.
    let magic_only = dir.path().join("magic.mcap");
    std::fs::write(&magic_only, b"\x89MCAP0\r\n").unwrap();
    assert!(matches!(
        recover(&magic_only, &existing),
        Err(Error::AlreadyExists(_))
    ));
    let report = recover(&magic_only, dir.path().join("empty.mcap")).unwrap();
    assert_eq!(report.interactions, 0);
    assert!(report.truncated);
}
