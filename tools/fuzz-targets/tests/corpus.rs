//! Replays every input committed under `fuzz/corpus/<target>/` and every
//! crash under `fuzz/artifacts/<target>/` through its target: none may
//! panic. New inputs come from `scripts/fuzz` (cargo-fuzz, libFuzzer).

use std::path::Path;

#[test]
fn every_committed_fuzz_input_runs_without_a_panic() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz");
    let mut replayed = 0;
    for (name, target) in actaim_fuzz_targets::TARGETS {
        let mut inputs = 0;
        for folder in ["corpus", "artifacts"] {
            let dir = root.join(folder).join(name);
            let Ok(entries) = std::fs::read_dir(&dir) else {
                continue;
            };
            let mut paths: Vec<_> = entries.flatten().map(|e| e.path()).collect();
            paths.sort();
            for p in paths.iter().filter(|p| p.is_file()) {
                let data = std::fs::read(p).unwrap_or_default();
                target(&data);
                inputs += 1;
            }
        }
        assert!(inputs > 0, "no committed inputs for the {name} target");
        replayed += inputs;
    }
    eprintln!("replayed {replayed} fuzz inputs");
}

/// Writes the seed inputs that are not copies of project files (run once,
/// by hand: `cargo test -p actaim-fuzz-targets -- --ignored`): small valid
/// encoder bundles and bad campaign and request inputs. The other seeds
/// (library URDFs, real shards, the campaign files) are copied in by
/// `scripts/fuzz-seeds`.
#[test]
#[ignore = "writes fuzz/corpus; run by hand"]
fn write_seed_corpus() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/corpus");
    let encoders = root.join("encoder");
    std::fs::create_dir_all(&encoders).unwrap();
    for (i, (size, unit)) in [(16u32, None), (32, Some(0.3f32))].into_iter().enumerate() {
        let mut d = actaim_encoder::EncoderDescription::default_for(size, size).unwrap();
        d.convs.truncate(2);
        d.code_dim = 16;
        d.linear.out_features = 16;
        d.linear.in_features = d.last_feature_shape().unwrap().len();
        d.validate().unwrap();
        let bytes = actaim_encoder::DepthEncoder::random(d, i as u64)
            .unwrap()
            .with_change_unit(unit)
            .unwrap()
            .to_bytes()
            .unwrap();
        std::fs::write(encoders.join(format!("seed-{size}")), bytes).unwrap();
    }
    let requests = root.join("requests");
    std::fs::create_dir_all(&requests).unwrap();
    // Register, lease, observe, report, commit, restart: a plausible start.
    let plausible: Vec<u8> = [
        [1u8, 0, 0, 0, 0, 3, b'a', b'b', b'c', 1, 0, 0, 0],
        [1, 1, 0, 0, 1, 4, 0, 0, 0, 0, 0, 0, 0],
        [1, 1, 0, 0, 2, 40, 0, 0, 0, 0, 0, 0, 0],
        [1, 1, 0, 0, 3, 2, b's', b'1', 0, 0, 0, 0, 0],
        [1, 1, 0, 0, 4, 2, b's', b'1', 0, 0, 1, 0, 1],
        [1, 1, 0, 0, 8, 0, 0, 0, 0, 0, 0, 0, 0],
    ]
    .concat();
    std::fs::write(requests.join("seed-plausible"), plausible).unwrap();
    std::fs::write(requests.join("seed-zeros"), [0u8; 64]).unwrap();
    std::fs::write(requests.join("seed-ones"), [0xffu8; 64]).unwrap();
}
