//! A tiny real dataset, made once per test binary by the collection
//! pipeline itself: an in-process coordinator on loopback and one worker,
//! labeling with a fixed random-weights encoder.

#![allow(clippy::unwrap_used, dead_code)]

use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::sync::atomic::AtomicBool;

use actaim_coordinator::{Campaign, CampaignConfig, Shared, serve};
use actaim_objects::Category;

/// Shards of 4 tasks x 2 rounds x 16 actions (128 labeled interactions).
pub fn tiny_shards() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap().keep();
        collect(&dir);
        dir.join("shards")
    })
}

/// The random-weights encoder bundle the shards were labeled with.
pub fn random_encoder_bundle() -> Vec<u8> {
    let d = actaim_encoder::EncoderDescription::default_for(128, 128).unwrap();
    actaim_encoder::DepthEncoder::random(d, 0)
        .unwrap()
        .to_bytes()
        .unwrap()
}

fn collect(dir: &Path) {
    let mut config = CampaignConfig::embedded_default().unwrap();
    config.name = "trainer-tests".into();
    config.tasks.categories = vec![Category::StorageFurniture, Category::Door];
    config.tasks.instances = vec![0, 1];
    config.tasks.states = vec![1];
    config.tasks.views = vec![2];
    config.rounds = 2;
    config.bootstrap_actions_per_task = 0;
    config.lambda = Some(1e-3);
    config.max_batch = 16;
    config.sampler.actions_per_round = 16;
    let shared = Shared::new(Campaign::open(config, &dir.join("coordinator")).unwrap());
    shared
        .lock()
        .publish_encoder(random_encoder_bundle())
        .unwrap();
    let rt = tokio::runtime::Runtime::new().unwrap();
    rt.block_on(async {
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let url = format!("http://{}", listener.local_addr().unwrap());
        let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
        tokio::spawn(serve(listener, shared.clone(), None, async {
            let _ = stop_rx.await;
        }));
        let mut options =
            actaim_worker::WorkerOptions::new(&url, dir.join("shards").display().to_string());
        options.threads = 2;
        actaim_worker::run(options, std::sync::Arc::new(AtomicBool::new(false)))
            .await
            .unwrap();
        let _ = stop_tx.send(());
    });
}

/// The tiny dataset's shards, as the trainer reads them.
pub fn tiny_set() -> actaim_trainer::data::Shards {
    std::sync::Arc::new(
        actaim_store::ShardSet::from_store(
            &tiny_shards().display().to_string(),
            &actaim_store::S3Options::default(),
        )
        .unwrap(),
    )
}
