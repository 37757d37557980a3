//! Every request is bounded: oversized messages, encoders, shards and
//! batches get a clear status, never a crash or an unbounded allocation;
//! a client registering workers without end or polling LeaseBatch in a
//! tight loop neither exhausts the coordinator nor starves a real worker.

#![allow(clippy::unwrap_used)]

use std::time::{Duration, Instant};

use actaim_coordinator::campaign::MAX_WORKERS;
use actaim_coordinator::config::TaskSelection;
mod common;

use actaim_coordinator::{Campaign, CampaignConfig};
use actaim_objects::Category;
use actaim_proto::v1 as pb;
use actaim_proto::v1::coordinator_client::CoordinatorClient;
use common::authed;
use tonic::Code;
use tonic::transport::Channel;

fn config() -> CampaignConfig {
    let mut config = CampaignConfig {
        tasks: TaskSelection {
            categories: vec![Category::Door, Category::StorageFurniture],
            instances: vec![0],
            states: vec![0],
            views: vec![2],
            train_split_only: true,
            ..TaskSelection::default()
        },
        bootstrap_actions_per_task: 0,
        max_batch: 4,
        rounds: 1,
        ..CampaignConfig::default()
    };
    config.sampler.actions_per_round = 4000;
    config
}

fn scratch() -> tempfile::TempDir {
    // Registrations are durable: fsyncs in memory when it can.
    tempfile::tempdir_in("/dev/shm").unwrap_or_else(|_| tempfile::tempdir().unwrap())
}

async fn server(dir: &std::path::Path) -> (String, tokio::sync::oneshot::Sender<()>) {
    let mut campaign = Campaign::open(config(), dir).unwrap();
    campaign.publish_encoder(vec![1, 2, 3]).unwrap();
    common::serve_on_loopback(campaign).await
}

async fn client(url: &str) -> CoordinatorClient<Channel> {
    // Bigger than the server's bound, so that the server is what refuses.
    CoordinatorClient::connect(url.to_string())
        .await
        .unwrap()
        .max_encoding_message_size(64 << 20)
}

async fn register(c: &mut CoordinatorClient<Channel>, name: &str) -> Result<String, tonic::Status> {
    c.register_worker(authed(pb::RegisterWorkerRequest {
        name: name.into(),
        threads: 1,
    }))
    .await
    .map(|r| r.into_inner().worker_id)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn oversized_requests_get_a_clear_status() {
    let dir = scratch();
    let (url, _stop) = server(dir.path()).await;
    let mut c = client(&url).await;
    let w = register(&mut c, "real").await.unwrap();
    let lease = c
        .lease_batch(authed(pb::LeaseBatchRequest {
            worker_id: w.clone(),
            max_actions: 4,
        }))
        .await
        .unwrap()
        .into_inner();
    let Some(pb::lease_batch_response::Outcome::Lease(lease)) = lease.outcome else {
        panic!("no lease: {lease:?}");
    };
    assert!(lease.needs_observation);

    // A message over the bound: refused before it is decoded.
    let points = vec![0.5f32; (actaim_proto::MAX_MESSAGE_BYTES / 4) + 1024];
    let e = c
        .report_observation(authed(pb::ReportObservationRequest {
            worker_id: w.clone(),
            lease_id: lease.lease_id,
            points,
            eye: vec![2.0, 0.0, 1.0],
        }))
        .await
        .unwrap_err();
    assert_eq!(e.code(), Code::OutOfRange, "{e}");
    assert!(e.message().contains("too large"), "{e}");

    // Under the message bound but over the points bound.
    let points = vec![0.5f32; 3 * 200_001];
    let e = c
        .report_observation(authed(pb::ReportObservationRequest {
            worker_id: w.clone(),
            lease_id: lease.lease_id,
            points,
            eye: vec![2.0, 0.0, 1.0],
        }))
        .await
        .unwrap_err();
    assert_eq!(e.code(), Code::InvalidArgument, "{e}");
    assert!(e.message().contains("more than 200000 points"), "{e}");

    // More actions than a batch holds.
    let e = c
        .lease_batch(authed(pb::LeaseBatchRequest {
            worker_id: w.clone(),
            max_actions: 100_000,
        }))
        .await
        .unwrap_err();
    assert_eq!(e.code(), Code::InvalidArgument, "{e}");
    assert!(e.message().contains("max_batch"), "{e}");

    // A shard larger than any worker writes.
    let e = c
        .commit_shard(authed(pb::CommitShardRequest {
            worker_id: w.clone(),
            shard: "s.mcap".into(),
            bytes: 5 << 30,
            interactions: 1,
            location: "/shards/s.mcap".into(),
            sha256: "0".repeat(64),
        }))
        .await
        .unwrap_err();
    assert_eq!(e.code(), Code::InvalidArgument, "{e}");
    assert!(e.message().contains("at most"), "{e}");

    // An encoder over its bound, streamed in chunks under the message
    // bound: refused once the bound is passed, not buffered to the end.
    let chunk = vec![7u8; 1 << 20];
    let n = actaim_proto::MAX_ENCODER_BYTES / chunk.len() + 2;
    let chunks = (0..n).map(move |_| pb::EncoderChunk {
        version: 0,
        data: chunk.clone(),
    });
    let e = c
        .publish_encoder(authed(tokio_stream::iter(chunks)))
        .await
        .unwrap_err();
    assert_eq!(e.code(), Code::InvalidArgument, "{e}");
    assert!(e.message().contains("encoder larger than"), "{e}");

    // And the server still serves.
    c.campaign_status(authed(pb::CampaignStatusRequest {}))
        .await
        .unwrap();
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

/// Lease latencies (ms) of a real worker over `n` calls, its leases left
/// to expire (work never runs out: 8,000 actions).
async fn real_worker_latencies(c: &mut CoordinatorClient<Channel>, w: &str, n: usize) -> Vec<f64> {
    let mut ms = Vec::with_capacity(n);
    for _ in 0..n {
        let t0 = Instant::now();
        let r = c
            .lease_batch(authed(pb::LeaseBatchRequest {
                worker_id: w.to_string(),
                max_actions: 4,
            }))
            .await
            .unwrap()
            .into_inner();
        ms.push(t0.elapsed().as_secs_f64() * 1000.0);
        if let Some(pb::lease_batch_response::Outcome::Lease(l)) = r.outcome
            && l.needs_observation
        {
            c.report_observation(authed(pb::ReportObservationRequest {
                worker_id: w.to_string(),
                lease_id: l.lease_id,
                points: (0..60)
                    .flat_map(|i| [0.3, -0.2 + i as f32 * 0.007, 0.5])
                    .collect(),
                eye: vec![2.0, 0.0, 1.0],
            }))
            .await
            .unwrap();
        }
        tokio::time::sleep(Duration::from_millis(2)).await;
    }
    ms.sort_by(f64::total_cmp);
    ms
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_registration_flood_and_a_lease_poll_loop_neither_exhaust_nor_starve() {
    let dir = scratch();
    let (url, _stop) = server(dir.path()).await;
    let mut real = client(&url).await;
    let w = register(&mut real, "real").await.unwrap();
    let before = real_worker_latencies(&mut real, &w, 200).await;

    // Twice the bound's registrations (ACTAIM_FLOOD_REGISTRATIONS, 20,000
    // by default: README's figure is 100,000) from 16 connections, and 8
    // connections polling LeaseBatch as fast as they can under a
    // registered id.
    let registrations: usize = std::env::var("ACTAIM_FLOOD_REGISTRATIONS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2 * MAX_WORKERS);
    let mut poller = client(&url).await;
    let polled_id = register(&mut poller, "poller").await.unwrap();
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let mut flood = Vec::new();
    for k in 0..16 {
        let url = url.clone();
        flood.push(tokio::spawn(async move {
            let mut c = client(&url).await;
            let (mut ok, mut refused) = (0u32, 0u32);
            for i in 0..(registrations / 16) {
                match register(&mut c, &format!("flood-{k}-{i}")).await {
                    Ok(_) => ok += 1,
                    Err(e) => {
                        assert_eq!(e.code(), Code::ResourceExhausted, "{e}");
                        assert!(e.message().contains("expire"), "{e}");
                        refused += 1;
                    }
                }
            }
            (ok, refused)
        }));
    }
    let mut polls = Vec::new();
    for _ in 0..8 {
        let (url, id, stop) = (url.clone(), polled_id.clone(), stop.clone());
        polls.push(tokio::spawn(async move {
            let mut c = client(&url).await;
            let mut n = 0u64;
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                let _ = c
                    .lease_batch(authed(pb::LeaseBatchRequest {
                        worker_id: id.clone(),
                        max_actions: 1,
                    }))
                    .await;
                n += 1;
            }
            n
        }));
    }
    let during = real_worker_latencies(&mut real, &w, 200).await;
    let (mut ok, mut refused) = (0, 0);
    for f in flood {
        let (o, r) = f.await.unwrap();
        ok += o;
        refused += r;
    }
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let mut polled = 0;
    for p in polls {
        polled += p.await.unwrap();
    }
    let status = real
        .campaign_status(authed(pb::CampaignStatusRequest {}))
        .await
        .unwrap()
        .into_inner();
    eprintln!(
        "flood: {ok} registered, {refused} refused, {polled} polls; real worker's lease p50 / p99: {:.2} / {:.2} ms before, {:.2} / {:.2} ms during",
        percentile(&before, 0.5),
        percentile(&before, 0.99),
        percentile(&during, 0.5),
        percentile(&during, 0.99),
    );
    assert_eq!(ok as usize + refused as usize, registrations / 16 * 16);
    assert!(status.workers as usize <= MAX_WORKERS, "{}", status.workers);
    assert!(refused > 0, "the bound was never reached");
    // Not starved: every call answered, the slowest within a second (on
    // two cores shared with the flood and 8 pollers).
    assert!(percentile(&during, 0.99) < 1000.0, "{during:?}");
}
