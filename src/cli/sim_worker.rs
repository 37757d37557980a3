//! A simulated worker for the coordinator's benchmarks (`bench collect`'s
//! lease latency, `bench scale`): it runs the worker's protocol (register,
//! lease, observation, report, commit) without simulating, spending between
//! lease and report the time one worker core takes on the batch.

use std::time::{Duration, Instant};

use actaim_proto::v1 as pb;
use actaim_proto::v1::coordinator_client::CoordinatorClient;
use rand::{Rng, SeedableRng};

/// When a simulated worker measures and when it stops.
#[derive(Clone, Copy, Debug)]
pub struct Window {
    /// Grants from here on are measured (earlier ones warm up).
    pub start: Instant,
    /// No lease is asked for from here on.
    pub end: Instant,
    /// Stop after this many lease requests, if given.
    pub max_leases: Option<usize>,
}

/// What one simulated worker saw in its window.
#[derive(Default)]
pub struct Seen {
    /// Latency of each granted lease, ms (retry replies apart).
    pub grant_ms: Vec<f64>,
    /// Replies "no work now, retry".
    pub retries: u64,
}

/// Simulated worker `w` against the coordinator at `url` (plaintext, no
/// token): batches of `batch` actions, each taking `batch / per_core_rate`
/// s, +-30 %.
pub async fn run(
    url: String,
    w: usize,
    window: Window,
    per_core_rate: f64,
    batch: u32,
) -> anyhow::Result<Seen> {
    let channel = tonic::transport::Endpoint::from_shared(url)?
        .tcp_nodelay(true)
        .connect()
        .await?;
    let mut c = CoordinatorClient::new(channel);
    let id = c
        .register_worker(pb::RegisterWorkerRequest {
            name: format!("sim-{w}"),
            threads: 1,
        })
        .await?
        .into_inner()
        .worker_id;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(w as u64);
    let batch_s = f64::from(batch) / per_core_rate;
    // Workers come up spread over one batch time, as real ones drift apart;
    // in lockstep they would all ask in the same millisecond, every batch.
    tokio::time::sleep(Duration::from_secs_f64(rng.random_range(0.0..batch_s))).await;
    let mut seen = Seen::default();
    let mut asked = 0usize;
    while Instant::now() < window.end && window.max_leases.is_none_or(|m| asked < m) {
        asked += 1;
        let t0 = Instant::now();
        let r = c
            .lease_batch(pb::LeaseBatchRequest {
                worker_id: id.clone(),
                max_actions: batch,
            })
            .await?
            .into_inner();
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        let in_window = t0 >= window.start && t0 < window.end;
        let l = match r.outcome {
            Some(pb::lease_batch_response::Outcome::Lease(l)) => l,
            Some(pb::lease_batch_response::Outcome::RetryAfterMs(wait)) => {
                seen.retries += u64::from(in_window);
                tokio::time::sleep(Duration::from_millis(u64::from(wait.clamp(10, 1000)))).await;
                continue;
            }
            _ => break,
        };
        if in_window {
            seen.grant_ms.push(ms);
        }
        if l.needs_observation {
            let points: Vec<f32> = (0..300)
                .flat_map(|k| [0.3, k as f32 * 0.002, 0.5])
                .collect();
            c.report_observation(pb::ReportObservationRequest {
                worker_id: id.clone(),
                lease_id: l.lease_id,
                points,
                eye: vec![2.0, 0.0, 1.0],
            })
            .await?;
            continue;
        }
        let busy = l.actions.len() as f64 / per_core_rate * rng.random_range(0.7..1.3);
        tokio::time::sleep(Duration::from_secs_f64(busy)).await;
        let shard = format!("{id}-{asked}.mcap");
        let results: Vec<pb::ActionResult> = l
            .actions
            .iter()
            .enumerate()
            .map(|(k, a)| pb::ActionResult {
                action_id: a.action_id,
                label: k % 3 == 0,
                embedding_change: 0.01,
                labeled: true,
                shard: shard.clone(),
                index_in_shard: k as u64,
            })
            .collect();
        let n = results.len() as u64;
        c.report_batch(pb::ReportBatchRequest {
            worker_id: id.clone(),
            lease_id: l.lease_id,
            results,
        })
        .await?;
        c.commit_shard(pb::CommitShardRequest {
            worker_id: id.clone(),
            location: format!("s3://bench/{shard}"),
            shard,
            bytes: 1,
            interactions: n,
            sha256: "0".repeat(64),
        })
        .await?;
    }
    Ok(seen)
}
