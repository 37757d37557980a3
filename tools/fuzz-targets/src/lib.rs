//! The fuzz targets' bodies: each takes one input, must never panic, hang
//! or allocate without bound, whatever the bytes. `fuzz/` (cargo-fuzz,
//! libFuzzer) runs them coverage-guided; `tests/corpus.rs` replays every
//! committed input and crash as an ordinary test.
//!
//! Errors are the expected outcome for most inputs: only panics count.

use std::path::Path;

/// A target: runs one input.
pub type Target = fn(&[u8]);

/// The targets, by name (the folder names under `fuzz/corpus/`).
pub const TARGETS: [(&str, Target); 5] = [
    ("urdf", urdf),
    ("shard", shard),
    ("campaign", campaign),
    ("encoder", encoder),
    ("requests", requests),
];

/// URDF import: parse, check, build the object (meshes resolve under a
/// folder that does not exist, so mesh references are errors).
pub fn urdf(data: &[u8]) {
    let Ok(xml) = std::str::from_utf8(data) else {
        return;
    };
    let _ = actaim_objects::urdf_import::parse_urdf(
        xml,
        Path::new("fuzz/mobility.urdf"),
        Path::new("/nonexistent-fuzz-meshes"),
    );
}

/// A scratch folder for targets that need files, in memory when it can.
fn scratch() -> Option<tempfile::TempDir> {
    tempfile::tempdir_in("/dev/shm")
        .or_else(|_| tempfile::tempdir())
        .ok()
}

/// Shard reading (every record of every channel) and recovery of a cut or
/// corrupt file.
pub fn shard(data: &[u8]) {
    if let Ok(r) =
        actaim_shards::ShardReader::from_bytes("fuzz.mcap", bytes::Bytes::copy_from_slice(data))
    {
        let _ = r.tasks();
        for i in r.interactions() {
            let _ = i;
        }
        for g in r.ground_truth() {
            let _ = g;
        }
    }
    let Some(dir) = scratch() else {
        return;
    };
    let input = dir.path().join("in.mcap.tmp");
    if std::fs::write(&input, data).is_ok() {
        let _ = actaim_shards::recover(&input, dir.path().join("out.mcap"));
    }
}

/// A campaign file: parse, validate, and list its tasks (a folder
/// campaign's folder does not exist: an error).
pub fn campaign(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(c) = actaim_coordinator::CampaignConfig::from_toml_str(text)
        && c.validate().is_ok()
    {
        let _ = c.task_keys();
    }
}

/// An encoder bundle (safetensors with its description), as a worker
/// fetches it; a bundle that loads encodes an image.
pub fn encoder(data: &[u8]) {
    if let Ok(e) = actaim_encoder::DepthEncoder::from_bytes(data) {
        let d = e.description();
        let n = d.input.width as usize * d.input.height as usize;
        if n <= 1 << 16 {
            let _ = e.encode_normalized(&vec![0.5; n], 1);
        }
    }
}

mod requests;
pub use requests::requests;
