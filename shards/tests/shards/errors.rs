//! Bad input gives errors that name the file, never a panic.

use actaim_shards::{Error, ShardReader, ShardWriter, ShardWriterOptions, inspect};

use crate::common::write_all;

#[test]
fn empty_garbage_and_wrong_magic_files_are_not_shards() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&str, &[u8]); 3] = [
        ("empty.mcap", b""),
        ("garbage.mcap", &[0xAB; 4096]),
        ("short.mcap", b"\x89MCA"),
    ];
    for (name, bytes) in cases {
        let path = dir.path().join(name);
        std::fs::write(&path, bytes).unwrap();
        match ShardReader::open(&path) {
            Err(e @ Error::NotAShard { .. }) => assert!(e.to_string().contains(name), "{e}"),
            Err(e) => panic!("{name}: unexpected error {e}"),
            Ok(_) => panic!("{name}: opened"),
        }
        assert!(inspect(&path).is_err());
    }
    assert!(matches!(
        ShardReader::open(dir.path().join("missing.mcap")),
        Err(Error::Io { .. })
    ));
}

#[test]
fn corrupt_bytes_inside_a_shard_give_errors_not_panics() {
    let dir = tempfile::tempdir().unwrap();
    // A fixed start time makes the file, and so the corruption, the same
    // on every run.
    let options = ShardWriterOptions {
        start_time_ns: Some(1),
        ..ShardWriterOptions::default()
    };
    let mut writer = ShardWriter::with_options(dir.path(), "c", options).unwrap();
    write_all(&mut writer, 1, 10);
    let info = writer.finish().unwrap().remove(0);
    let good = std::fs::read(&info.path).unwrap();
    let mut rng = crate::common::Rng(7);
    for k in 0..60 {
        let mut bad = good.clone();
        for _ in 0..8 {
            let at = 8 + rng.below(bad.len() as u64 - 16) as usize;
            bad[at] ^= 0x5A;
        }
        let path = dir.path().join(format!("bad{k}.mcap"));
        std::fs::write(&path, &bad).unwrap();
        // Any outcome but a panic: open may fail, items may be errors.
        if let Ok(reader) = ShardReader::open(&path) {
            let _ = reader.interactions().count();
            let _ = reader.ground_truth().count();
            let _ = reader.tasks();
        }
        let _ = actaim_shards::recover(&path, dir.path().join(format!("bad{k}-fixed.mcap")));
    }
}
