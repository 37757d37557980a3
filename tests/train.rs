//! The learner in the loop, with real processes: a bootstrap campaign
//! waits for an encoder, `actaim train autoencoder --publish` trains one on
//! the bootstrap shards and hands it to the coordinator, the same worker
//! goes on into the labeled adaptive rounds, and `actaim train actaim` and
//! `train goal` learn from the result.

#![allow(clippy::unwrap_used)]

mod common;

use std::process::Command;
use std::time::{Duration, Instant};

use common::{BIN, campaign, start_coordinator_with, start_worker, wait};

const BOOTSTRAP: &str = r#"
name = "bootstrap"
rounds = 1
bootstrap_actions_per_task = 8
max_batch = 8
[tasks]
categories = ["storage_furniture", "door"]
instances = [0]
states = [1]
views = [2]
[sampler]
actions_per_round = 8
"#;

fn actaim(args: &[&str]) -> std::process::Output {
    let out = Command::new(BIN)
        .args(args)
        .env("ACTAIM_TOKEN", "secret")
        .env("RUST_LOG", "warn")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "actaim {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn count_files(dir: &std::path::Path) -> usize {
    std::fs::read_dir(dir).map_or(0, |d| {
        d.filter(|e| {
            e.as_ref()
                .is_ok_and(|e| e.path().extension().is_some_and(|x| x == "mcap"))
        })
        .count()
    })
}

#[test]
fn a_published_autoencoder_unblocks_the_adaptive_rounds_and_the_model_trains() {
    let dir = tempfile::tempdir().unwrap();
    let c = campaign(dir.path(), BOOTSTRAP);
    let (_coord, port) = start_coordinator_with(&c, &dir.path().join("data"), None, 0);
    let shards = dir.path().join("shards");
    let mut worker = start_worker(port, &shards, "w");
    // Bootstrap: 2 tasks x 8 unlabeled interactions, one shard per batch.
    let start = Instant::now();
    while count_files(&shards) < 2 {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "no bootstrap shards"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let ae = dir.path().join("ae");
    let url = format!("http://127.0.0.1:{port}");
    let out = actaim(&[
        "train",
        "autoencoder",
        "--shards",
        shards.to_str().unwrap(),
        "--out",
        ae.to_str().unwrap(),
        "--epochs",
        "1",
        "--publish",
        &url,
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("as encoder version 1"), "{stdout}");
    assert!(ae.join("encoder.safetensors").exists() && ae.join("losses.png").exists());
    // The worker fetches version 1 and finishes the labeled round.
    assert!(wait(&mut worker, Duration::from_secs(300)).success());
    let model = dir.path().join("model");
    actaim(&[
        "train",
        "actaim",
        "--shards",
        shards.to_str().unwrap(),
        "--encoder",
        ae.join("encoder.safetensors").to_str().unwrap(),
        "--out",
        model.to_str().unwrap(),
        "--epochs",
        "1",
    ]);
    assert!(model.join("actaim.safetensors").exists());
    assert!(model.join("actaim_losses.png").exists());
    let goal = dir.path().join("goal");
    actaim(&[
        "train",
        "goal",
        "--checkpoint",
        model.join("actaim.safetensors").to_str().unwrap(),
        "--shards",
        shards.to_str().unwrap(),
        "--out",
        goal.to_str().unwrap(),
        "--epochs",
        "1",
    ]);
    assert!(goal.join("goal.safetensors").exists());
    // A checkpoint of other settings in the same folder is refused, clearly.
    let again = Command::new(BIN)
        .args([
            "train",
            "actaim",
            "--shards",
            shards.to_str().unwrap(),
            "--encoder",
            ae.join("encoder.safetensors").to_str().unwrap(),
            "--out",
            model.to_str().unwrap(),
            "--epochs",
            "2",
            "--lr",
            "0.1",
        ])
        .output()
        .unwrap();
    assert!(!again.status.success());
    assert!(
        String::from_utf8_lossy(&again.stderr).contains("other settings"),
        "{}",
        String::from_utf8_lossy(&again.stderr)
    );
}
